"""The nodes' background work: a :class:`Worker` per node, on its own thread or on a shared
:class:`Lane`.

A node's worker runs the node's queued jobs in order, so that a slow computation (a fit, a
large block) never blocks the executor: DDS readers keep draining, services and timers keep
answering.  A node process has one worker thread per worker.  A formation host runs the nodes of
many formations in one process, and there a thread per node (100 at 50 formations) buys
nothing: the GIL lets one thread compute at a time, so concurrent fits share it and each takes
as long as all of them (processor sharing), while a thread waiting for the GIL behind many others
takes a round of them to get it back (the executor thread too: at 100 formations on 2 hosts a
parameter call through the host took more than 5 s).  :func:`share_worker_threads` makes the
workers created afterwards in the process share one :class:`Lane` per kind of node (its worker
name), of a few threads: each worker's jobs still run in order and one batch at a time, and the
workers take turns in the order their jobs came (first come, first served: the fit of a window
that was ready first is done first, instead of all of them being done last).
"""

from __future__ import annotations

import ctypes
import threading
from collections import deque
from collections.abc import Callable

__all__ = ["Lane", "Worker", "WORKER_PREFIX", "LANE_PREFIX", "share_worker_threads",
           "shared_lane", "stop_shared_lanes"]

WORKER_PREFIX = "worker:"
"""Name prefix of :class:`Worker` threads."""
LANE_PREFIX = "lane:"
"""Name prefix of :class:`Lane` threads."""


class _Cancelled(BaseException):
    """Raised in a worker's thread to cancel its running job (:meth:`Worker.stop`)."""


def _raise_in(ident: int, exc: type[BaseException] | None) -> None:
    """Raise ``exc`` in thread ``ident`` at its next Python bytecode
    (``PyThreadState_SetAsyncExc``, CPython's way to interrupt another thread); None clears
    one still pending."""
    ctypes.pythonapi.PyThreadState_SetAsyncExc(
        ctypes.c_ulong(ident), None if exc is None else ctypes.py_object(exc))


class Worker:
    """Queued jobs of one node, run in order on a background thread of its own, or on
    ``lane``'s threads (default: :func:`shared_lane` of ``name``, none unless
    :func:`share_worker_threads` was called).

    The queue is bounded by ``capacity`` *droppable* jobs (e.g. one per received data block):
    beyond it the oldest droppable job is discarded and ``on_drop`` is called with it (the
    node counts and reports it: a consumer that cannot even take its input in must say so,
    not queue without end).  Other jobs (plans, parameter changes) are never dropped.  After
    each batch of jobs taken from the queue ``after_batch`` runs, e.g. the expensive step of a
    pipeline whose cheap step the jobs are (the identifier: ingest every block, then estimate
    the newest window once).  :meth:`stop` drops the queued jobs and cancels a job still running
    (a fit, a huge block): it is interrupted at its next Python bytecode, unreported; an own
    thread (a daemon) then ends, a lane's thread goes on with the other workers.  The process
    does not wait for either (:func:`~fracmon_ros.nodes._common.run_node`).
    """

    def __init__(self, name: str, on_error: Callable[[BaseException], None],
                 capacity: int | None = None,
                 on_drop: Callable[[Callable[[], None]], None] | None = None,
                 after_batch: Callable[[], None] | None = None,
                 lane: Lane | None = None) -> None:
        self._jobs: deque[tuple[Callable[[], None], bool]] = deque()
        self._droppable = 0
        self._capacity = capacity
        self._on_error = on_error
        self._on_drop = on_drop
        self._after_batch = after_batch
        self._lane = lane if lane is not None else shared_lane(name)
        self._cond = self._lane.cond if self._lane is not None else threading.Condition()
        self._busy = False
        self._queued = False
        """On the lane's queue of workers with jobs (lane mode only)."""
        self.stopping = False
        self._thread: threading.Thread | None = None
        if self._lane is None:
            self._thread = threading.Thread(target=self._run, name=WORKER_PREFIX + name,
                                            daemon=True)
            self._thread.start()

    def submit(self, job: Callable[[], None], droppable: bool = False) -> None:
        dropped = None
        with self._cond:
            if self.stopping:
                return
            self._jobs.append((job, droppable))
            if droppable:
                self._droppable += 1
                if self._capacity is not None and self._droppable > self._capacity:
                    dropped = self._drop_oldest()
            if self._lane is None:
                self._cond.notify()
            else:
                self._lane.wake(self)
        if dropped is not None and self._on_drop is not None:
            self._on_drop(dropped)

    def _drop_oldest(self) -> Callable[[], None]:
        for i, (job, droppable) in enumerate(self._jobs):
            if droppable:
                del self._jobs[i]
                self._droppable -= 1
                return job
        raise AssertionError("no droppable job although the count says so")

    @property
    def pending(self) -> int:
        """Jobs queued or running."""
        return len(self._jobs) + int(self._busy)

    def _take(self) -> list[Callable[[], None]]:
        """Every queued job, as the next batch (the caller holds the lock)."""
        batch = [job for job, _ in self._jobs]
        self._jobs.clear()
        self._droppable = 0
        self._busy = True
        return batch

    def _run_batch(self, batch: list[Callable[[], None]]) -> None:
        for job in batch:
            if self.stopping:
                return
            self._call(job)
        if self._after_batch is not None and not self.stopping:
            self._call(self._after_batch)

    def _run(self) -> None:
        try:
            self._serve()
        except _Cancelled:  # raised between two jobs (stop() while it was taking a batch)
            pass

    def _serve(self) -> None:
        while True:
            with self._cond:
                while not self._jobs and not self.stopping:
                    self._cond.wait()
                if self.stopping:
                    return
                batch = self._take()
            try:
                self._run_batch(batch)
            finally:
                self._busy = False

    def _call(self, job: Callable[[], None]) -> None:
        try:
            job()
        except _Cancelled:
            raise
        except BaseException as exc:  # noqa: B036 - report and keep serving
            if not self.stopping:
                self._on_error(exc)

    def stop(self, timeout: float = 0.0) -> bool:
        """Stop taking jobs and drop the queued ones; wait up to ``timeout`` s (default: not at
        all) for the running one.  True if no job is running then, False if one is cancelled
        (:meth:`_cancel`)."""
        with self._cond:
            self.stopping = True
            self._jobs.clear()
            self._droppable = 0
            self._cond.notify_all()
            busy = self._busy
        if busy and timeout > 0:
            if self._thread is not None:
                self._thread.join(timeout)
            else:
                with self._cond:
                    self._cond.wait_for(lambda: not self._busy, timeout)
        if not self._busy or (self._thread is not None and not self._thread.is_alive()):
            return True
        self._cancel()
        return False

    def _cancel(self) -> None:
        """Raise :class:`_Cancelled` at the running job's next Python bytecode: the job ends
        there, unreported; it no longer competes for the GIL and the CPU with the closing main
        thread (at load 40 on 2 cores a fit still running made the identifier's
        ``destroy_node`` take 1.2 s instead of 0.3 s).  A long C call (one large LAPACK solve)
        finishes first."""
        if self._lane is not None:
            self._lane.cancel(self)
        elif self._thread is not None and self._thread.ident is not None:
            _raise_in(self._thread.ident, _Cancelled)


class Lane:
    """``threads`` threads that run the batches of many :class:`Worker`\\ s: one batch of a
    worker at a time, the workers with jobs in the order they got them (a worker with jobs left
    after its batch goes to the back).  Its lock is every member worker's."""

    def __init__(self, name: str, threads: int = 1) -> None:
        if threads < 1:
            raise ValueError(f"lane {name}: threads = {threads}, expected at least 1")
        self.name = name
        self.cond = threading.Condition()
        self._ready: deque[Worker] = deque()
        self._running: dict[int, Worker] = {}
        self._cancelled: set[int] = set()
        self.stopped = False
        self.threads = [threading.Thread(target=self._serve, name=f"{LANE_PREFIX}{name}:{i}",
                                         daemon=True) for i in range(threads)]
        for thread in self.threads:
            thread.start()

    def wake(self, worker: Worker) -> None:
        """``worker`` has jobs: queue it unless it is queued or running (lock held)."""
        if not worker._queued and not worker._busy and not self.stopped:
            worker._queued = True
            self._ready.append(worker)
            self.cond.notify_all()

    def stop(self) -> None:
        """Take no more batches and cancel the running ones: a host that closes its nodes
        one after another would otherwise start the fits of those not yet closed."""
        with self.cond:
            self.stopped = True
            for worker in self._ready:
                worker._queued = False
            self._ready.clear()
            for worker in list(self._running.values()):
                self.cancel(worker)

    def cancel(self, worker: Worker) -> None:
        """Interrupt ``worker``'s running batch, if it is still running."""
        with self.cond:
            for ident, running in self._running.items():
                if running is worker and ident not in self._cancelled:
                    self._cancelled.add(ident)
                    _raise_in(ident, _Cancelled)

    def _serve(self) -> None:
        ident = threading.get_ident()
        while True:
            try:
                self._run_next(ident)
            except _Cancelled:
                pass
            while True:  # a cancel raised late (after the batch) lands here: finish again
                try:
                    self._finish(ident)
                    break
                except _Cancelled:
                    continue

    def _run_next(self, ident: int) -> None:
        """Wait for a worker with jobs and run one batch of it."""
        with self.cond:
            while True:
                while not self._ready:
                    self.cond.wait()
                worker = self._ready.popleft()
                worker._queued = False
                if worker._jobs and not worker.stopping:
                    break
            batch = worker._take()
            self._running[ident] = worker
        worker._run_batch(batch)

    def _finish(self, ident: int) -> None:
        with self.cond:
            worker = self._running.pop(ident, None)
            if ident in self._cancelled:  # none can be raised from here on: clear it
                self._cancelled.discard(ident)
                _raise_in(ident, None)
            if worker is None:
                return
            worker._busy = False
            if worker._jobs and not worker.stopping:
                self.wake(worker)
            self.cond.notify_all()  # stop() waiting for the batch to end


_LANES: dict[str, Lane] = {}
_SHARED_THREADS = 0
_LANES_LOCK = threading.Lock()


def stop_shared_lanes() -> None:
    """:meth:`Lane.stop` every lane of :func:`shared_lane`, and forget them (workers created
    afterwards, e.g. by another host in the same process, get new lanes)."""
    with _LANES_LOCK:
        lanes = list(_LANES.values())
        _LANES.clear()
    for lane in lanes:
        lane.stop()


def share_worker_threads(threads: int) -> None:
    """From now on, this process's new workers of one name share a :class:`Lane` of
    ``threads`` threads (0: each worker its own thread, the default).  A formation host calls
    it before it creates its nodes (its ``worker_threads`` parameter)."""
    global _SHARED_THREADS
    if threads < 0:
        raise ValueError(f"worker threads = {threads}: expected 0 (a thread per node) or more")
    _SHARED_THREADS = int(threads)


def shared_lane(name: str) -> Lane | None:
    """The lane the workers called ``name`` share, created on first use; None when this
    process's workers have threads of their own (:func:`share_worker_threads`)."""
    if _SHARED_THREADS <= 0:
        return None
    with _LANES_LOCK:
        lane = _LANES.get(name)
        if lane is None:
            lane = _LANES[name] = Lane(name, _SHARED_THREADS)
        return lane
