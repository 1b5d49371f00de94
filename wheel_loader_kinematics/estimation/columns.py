"""
The rules every record of estimation/ follows, written once.

:func:`checked_columns` is the one check of a record's columns (present, of
one length, finite, enough samples); :func:`smoothing_span` the one span of
a Savitzky-Golay filter over a number of seconds of a record.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ['checked_columns', 'smoothing_span']


def checked_columns(columns: Mapping[str, Any], names: Sequence[str], source: str,
                    error: type[Exception], *, least: int, what: str, purpose: str
                    ) -> dict[str, np.ndarray]:
    """
    Return ``names`` of ``columns`` as float arrays, or raise ``error`` with one line.

    The line names ``source`` and the first fault: a missing column (``what``
    needs them all), a column of another length than ``t``, a sample that is not
    a finite number, or fewer than ``least`` samples (too few ``purpose``).
    """
    missing = [c for c in names if c not in columns]
    if missing:
        raise error(f'{source}: missing column(s) {", ".join(missing)} ({what} needs '
                    f'{", ".join(names)})')
    data = {c: np.asarray(columns[c], dtype=float).reshape(-1) for c in names}
    n = len(data[names[0]])
    for c in names:
        if len(data[c]) != n:
            raise error(f'{source}: column {c} has {len(data[c])} samples, {names[0]} has {n}')
        bad = np.flatnonzero(~np.isfinite(data[c]))
        if len(bad):
            raise error(f'{source}: sample {bad[0]} of {c} is not a finite number '
                        f'({data[c][bad[0]]!r})')
    if n < least:
        raise error(f'{source}: {n} samples, too few {purpose} (at least {least})')
    return data


def smoothing_span(n: int, dt: float, seconds: float) -> int:
    """
    Return the span (samples) of a Savitzky-Golay filter over ``seconds`` of a record.

    ``seconds / dt`` (``dt`` the record's step, s) rounded to the nearest
    sample and made odd (an even count one more), then at most the longest
    odd span shorter than the record's ``n`` samples (n - 1 for an even n,
    n - 2 for an odd one) and at least 5, the shortest odd span above the
    cubic's order 3 that the filters of estimation/ fit: a record of 5 or 6
    samples gets 5, one of fewer than 5 (which the readers refuse) would
    get more than its length.
    """
    span = int(round(seconds / dt)) | 1
    return max(5, min(span, n - 1 if (n - 1) % 2 else n - 2))
