"""
The Dask cluster the package's many-run commands share (``optimize``, ``dig-sweep``, ``replay``).

:class:`DaskCluster` starts a LocalCluster of single-threaded worker
processes bound to 127.0.0.1 (no dashboard), or joins the running
scheduler at an address (a cluster with its own workers).  Its
:meth:`~DaskCluster.map_ordered` sends one task per item and gathers the results in
the items' order, so what comes back is what a loop in one process would
return.  A scheduler that cannot be reached, or an address that is not
one, is a :class:`ValueError` of one line.  ``distributed`` is imported
only when a cluster is made.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

__all__ = ['DaskCluster', 'SCHEDULER_TIMEOUT_S']

#: Seconds to wait for a scheduler at an address before giving up.
SCHEDULER_TIMEOUT_S = 15.0


class DaskCluster:
    """
    A Dask distributed client: on a LocalCluster of ``jobs`` processes, or a scheduler's.

    ``jobs`` (at least 1; None: Dask's default, one per core) starts a
    LocalCluster of that many single-threaded worker processes on
    127.0.0.1; ``scheduler`` (e.g. ``tcp://10.0.0.5:8786``) connects to a
    running scheduler instead and leaves it running on :meth:`close`.
    """

    def __init__(self, *, jobs: int | None = None, scheduler: str | None = None,
                 timeout: float = SCHEDULER_TIMEOUT_S) -> None:
        """Start or join the cluster; raise ValueError for a scheduler out of reach."""
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler is not None:
            try:
                self.client = Client(scheduler, timeout=timeout, set_as_default=False)
            except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, ValueError ...
                raise ValueError(f'cannot reach the Dask scheduler at {scheduler}: '
                                 f'{" ".join(str(exc).split())}') from None
        else:
            if jobs is not None and jobs < 1:
                raise ValueError(f'a local Dask cluster needs at least 1 worker, got {jobs}')
            self.cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                        host='127.0.0.1', dashboard_address=None)
            self.client = Client(self.cluster, set_as_default=False)
        self.workers = max(1, len(self.client.scheduler_info()['workers']))

    def scatter(self, value: Any) -> Any:
        """Send ``value`` to every worker once; return its future (an argument of the tasks)."""
        return self.client.scatter(value, broadcast=True)

    def map_ordered(self, function: Callable[..., Any], *iterables: Iterable[Any]) -> list[Any]:
        """Return ``[function(*items) ...]`` computed on the workers, in the items' order."""
        futures = self.client.map(function, *iterables, pure=False)
        return list(self.client.gather(futures))

    def close(self) -> None:
        """Close the client, and the LocalCluster if this one started it."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self) -> DaskCluster:
        """Use the cluster in a ``with`` block."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close it at the block's end (:meth:`close`)."""
        self.close()
