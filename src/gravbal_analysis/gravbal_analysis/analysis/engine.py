"""Where long work runs: chunked tasks on Dask (an embedded LocalCluster by default, or a cluster
given by its scheduler address), or in this process.

A job is a function mapped over chunks of work items: ``Engine.submit(fn, chunks, *args)``
returns a :class:`Job` whose ``done`` / ``total`` count work items (a chunk's items count when
the chunk is finished), whose ``results()`` are the chunks' results in chunk order, and whose
``cancel()`` stops what has not run (Dask cancels the futures on the cluster). ``fn`` must be a
module-level function (the workers import it by name) and its arguments picklable; the same
function runs in process and on the cluster, so the results are the same to rounding.

* ``Engine('')`` (the default): an embedded ``distributed.LocalCluster`` with one worker process
  per core, started on first use and closed with the engine;
* ``Engine('tcp://host:8786')``: the cluster of that scheduler (``dask scheduler`` and
  ``dask worker`` commands);
* ``Engine('inprocess')``: no Dask; the chunks run one after the other in a thread of this
  process (what the tests compare the cluster against).
"""
from __future__ import annotations

import os
import threading

from ..core.errors import RequestError

__all__ = ['Engine', 'Job', 'JobCancelled', 'INPROCESS', 'chunked']

INPROCESS = 'inprocess'


class JobCancelled(RequestError):
    """The job was cancelled before it finished (a RequestError: the request gets its
    message)."""


class Job:
    """Progress, results and cancellation of one submitted job."""

    def __init__(self, sizes):
        self.sizes = list(sizes)
        self.total = int(sum(self.sizes))
        self._done = [False] * len(self.sizes)
        self._results = [None] * len(self.sizes)
        self._error = None
        self._cancelled = False
        self._finished = threading.Event()
        self._lock = threading.Lock()

    @property
    def done(self) -> int:
        with self._lock:
            return int(sum(s for s, d in zip(self.sizes, self._done) if d))

    @property
    def cancelled(self) -> bool:
        return self._cancelled

    def finished(self) -> bool:
        return self._finished.is_set()

    def _chunk_done(self, k, result):
        with self._lock:
            self._results[k], self._done[k] = result, True
            if all(self._done):
                self._finished.set()

    def _fail(self, exc):
        self._error = exc
        self._finished.set()

    def cancel(self):
        self._cancelled = True
        self._finished.set()

    def release(self):
        """Drop the results and what refers back to this job (a Dask future's callback holds
        it: without this a finished job's results lived until the cyclic collector ran)."""
        with self._lock:
            self._results = [None] * len(self.sizes)

    def partial(self) -> list:
        """(chunk index, result) of the chunks finished so far, in chunk order."""
        with self._lock:
            return [(k, r) for k, (r, d) in enumerate(zip(self._results, self._done)) if d]

    def wait(self, timeout=None) -> bool:
        return self._finished.wait(timeout)

    def results(self, timeout=None) -> list:
        """The chunks' results in chunk order (waits); raises the job's error or JobCancelled."""
        if not self._finished.wait(timeout):
            raise TimeoutError(f'job not finished after {timeout} s ({self.done}/{self.total})')
        if self._cancelled:
            raise JobCancelled(f'cancelled after {self.done} of {self.total} work items')
        if self._error is not None:
            raise self._error
        return list(self._results)


class _InProcessJob(Job):
    def __init__(self, fn, chunks, args):
        super().__init__(len(c) for c in chunks)
        self._thread = threading.Thread(target=self._run, args=(fn, chunks, args), daemon=True)
        self._thread.start()

    def _run(self, fn, chunks, args):
        try:
            for k, c in enumerate(chunks):
                if self._cancelled:
                    return
                self._chunk_done(k, fn(c, *args))
            if not chunks:
                self._finished.set()
        except Exception as exc:  # noqa: BLE001 - handed to whoever waits for the results
            self._fail(exc)


class _DaskJob(Job):
    def __init__(self, client, fn, chunks, args):
        super().__init__(len(c) for c in chunks)
        self._client = client
        self.futures = [client.submit(fn, c, *args, pure=False) for c in chunks]
        self._index = {f.key: k for k, f in enumerate(self.futures)}
        if not self.futures:
            self._finished.set()
        for f in self.futures:
            f.add_done_callback(self._on_done)

    def _on_done(self, fut):
        if self._cancelled or fut.cancelled():
            return
        try:
            result = fut.result()
        except Exception as exc:  # noqa: BLE001
            self._fail(exc)
            return
        k = self._index.get(fut.key)
        if k is not None:
            self._chunk_done(k, result)

    def cancel(self):
        super().cancel()
        self._client.cancel(self.futures)

    def release(self):
        super().release()
        self.futures, self._index = [], {}


class Engine:
    """The analyser's worker pool; see the module doc for ``scheduler``."""

    def __init__(self, scheduler: str = '', n_workers: int | None = None):
        self.scheduler = scheduler or ''
        self.n_workers = n_workers or os.cpu_count() or 1
        self._client = None
        self._cluster = None
        self._lock = threading.Lock()

    @property
    def inprocess(self) -> bool:
        return self.scheduler == INPROCESS

    def describe(self) -> str:
        if self.inprocess:
            return 'in process'
        if self.scheduler:
            return f'Dask cluster at {self.scheduler}'
        return f'embedded Dask LocalCluster ({self.n_workers} worker processes)'

    def client(self):
        """The Dask client (the cluster is started or connected on first use)."""
        with self._lock:
            if self._client is None:
                from distributed import Client, LocalCluster
                if self.scheduler:
                    self._client = Client(self.scheduler, timeout='10s')
                else:
                    self._cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1,
                                                 processes=True, dashboard_address=None)
                    self._client = Client(self._cluster)
            return self._client

    def submit(self, fn, chunks, *args) -> Job:
        chunks = [c if isinstance(c, range) else list(c) for c in chunks]
        if self.inprocess:
            return _InProcessJob(fn, chunks, args)
        return _DaskJob(self.client(), fn, chunks, args)

    def close(self):
        with self._lock:
            if self._client is not None:
                self._client.close()
            if self._cluster is not None:
                self._cluster.close()
            self._client = self._cluster = None


def chunked(items, size: int) -> list:
    """``items`` cut into consecutive chunks of at most ``size``."""
    items = list(items)
    size = max(1, int(size))
    return [items[k:k + size] for k in range(0, len(items), size)]
