"""
Pareto sets of minimised objectives: the one domination rule of ``optimize`` and ``dig-sweep``.

Row j dominates row i where it is no worse in every objective and better in
one (all objectives minimised; a maximised one enters negated).
"""

from __future__ import annotations

import numpy as np

__all__ = ['non_dominated']


def non_dominated(f: np.ndarray) -> np.ndarray:
    """
    Return the mask of the rows of ``f`` (n, k; every column minimised) no other row dominates.

    Row j dominates row i where it is no worse in every column and better in
    one; equal rows do not dominate each other (both are kept).
    """
    f = np.asarray(f, dtype=float)
    mask = np.ones(len(f), dtype=bool)
    for i in range(len(f)):    # a row at a time: memory O(n), for archives of many designs
        mask[i] = not np.any(np.all(f <= f[i], axis=1) & np.any(f < f[i], axis=1))
    return mask
