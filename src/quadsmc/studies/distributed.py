"""Batches of cases on a Dask cluster (``dask.distributed``, Rocklin 2015:
"Dask: parallel computation with blocked algorithms and task scheduling").

``quadsmc sweep``, ``quadsmc tune`` and ``quadsmc compare`` take
``--scheduler ADDRESS`` (a running ``dask scheduler``, its workers started
with ``dask worker ADDRESS``) or ``--workers N`` (a
:class:`~distributed.LocalCluster` of N single-threaded worker processes
started by the command and closed when it ends); with neither they run
in-process.

What a task is: one batch of the in-process run (a sweep chunk: ``run_chunk``
of the same case indices; a block of a tune generation's candidates:
``evaluate`` of those rows; a compare entry's flights, one kernel batch per
timing, scored: ``compare.entry_flights``, and the chunks of its robustness
grid: ``run_chunk``), a pure function of the plan and its items.
A tune's or compare's plan goes to every worker once (``scatter``,
broadcast); a sweep's task carries the plan of its own chunk only
(``Plan.take``: its cases' rows, plants and disturbances), so the data sent
grows with the cases, not with cases x workers.  The results
come back as data frames / arrays and are written by the command's process
only (the sweep's parts, the tune's checkpoint, the compare's files), so
resuming is unchanged.
Every vehicle's flight is independent of the batch it runs in, so the
results are identical to an in-process run.  A task whose worker dies is run
again on another (Dask's own recovery), and ``retries`` more times if it
raises: a lost worker costs its batch only.  Each task sets numba's threads
to its worker's thread count (1 for single-threaded workers).
"""

from __future__ import annotations

import os
from contextlib import contextmanager

from ..errors import QuadsmcError

RETRIES = 2


def _task(fn, shared, item):
    """Run ``fn(shared, item)`` on a worker with numba's threads set to the
    worker's thread count (so N single-threaded workers use N cores)."""
    import numba
    try:
        from distributed import get_worker
        n = get_worker().state.nthreads
    except (ImportError, ValueError, AttributeError):
        n = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    return fn(shared, item)


class Pool:
    """A Dask client: ``map`` runs ``fn(shared, item)`` for every item and yields
    ``(position, result)`` as they finish."""

    def __init__(self, client, cluster=None):
        self.client, self.cluster = client, cluster
        self._shared = {}          # id(object) -> (object, its scattered future)

    @property
    def n_workers(self) -> int:
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    def _scattered(self, shared):
        """``shared``'s future on the workers: sent once per command (broadcast);
        ``None`` (the tasks' items carry all they need) is sent nowhere."""
        if shared is None:
            return None
        if id(shared) not in self._shared:
            self._shared[id(shared)] = (shared, self.client.scatter(shared, broadcast=True,
                                                                    hash=True))
        return self._shared[id(shared)][1]

    def map(self, fn, shared, items):
        for _, i, result in self.map_jobs([(fn, shared, items)]):
            yield i, result

    def map_jobs(self, jobs):
        """Several maps at once: ``jobs`` is a list of ``(fn, shared, items)``; every
        task is submitted first, then ``(job, position, result)`` is yielded as
        each finishes."""
        from distributed import as_completed
        futs = {}
        for j, (fn, shared, items) in enumerate(jobs):
            shared_f = self._scattered(shared)
            for i, item in enumerate(items):
                f = self.client.submit(_task, fn, shared_f, item, retries=RETRIES, pure=True)
                futs[f] = (j, i)
        try:
            for f in as_completed(futs):
                yield (*futs[f], f.result())
        finally:
            for f in futs:
                f.cancel()


def run_jobs(pool, jobs) -> list[list]:
    """``[[fn(shared, item) for item in items] for (fn, shared, items) in jobs]``:
    in-process (``pool`` None, in that order) or on the pool's cluster (all the
    tasks at once); the same results either way."""
    if pool is None:
        return [[fn(shared, item) for item in items] for fn, shared, items in jobs]
    out = [[None] * len(items) for _, _, items in jobs]
    for j, i, result in pool.map_jobs(jobs):
        out[j][i] = result
    return out


@contextmanager
def open_pool(scheduler: str | None = None, workers: int | None = None):
    """A :class:`Pool` for ``--scheduler`` / ``--workers``, or None (in-process)."""
    if scheduler and workers:
        raise QuadsmcError("--scheduler and --workers: give one of them (a running cluster, "
                           "or N local workers)")
    if workers is not None and workers < 1:
        raise QuadsmcError(f"--workers {workers}: must be >= 1")
    if not scheduler and not workers:
        yield None
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise QuadsmcError("--scheduler / --workers need dask.distributed: "
                           "pip install 'dask[distributed]'") from None
    import logging

    import dask
    # worker processes import quadsmc from where this process does
    with dask.config.set({"distributed.worker.daemon": False}):
        if scheduler:
            try:
                client = Client(scheduler, timeout=30)
            except (OSError, TimeoutError) as err:
                raise QuadsmcError(f"--scheduler {scheduler}: cannot connect ({err})") from None
            try:
                yield Pool(client)
            finally:
                client.close()
            return
        try:
            cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1,
                                   processes=True, dashboard_address=None,
                                   # the workers' own shutdown chatter (a heartbeat to a
                                   # scheduler that has just closed) is no user's concern
                                   silence_logs=logging.CRITICAL,
                                   env={"NUMBA_NUM_THREADS": "1",
                                        "PYTHONPATH": os.environ.get("PYTHONPATH", "")})
        except RuntimeError as err:
            raise QuadsmcError(f"--workers {workers}: the local Dask cluster did not start "
                               f"({err})") from None
        client = Client(cluster)
        try:
            yield Pool(client, cluster)
        finally:
            client.close()
            cluster.close()
