"""The nodes' workers (nodes/_worker.py): bounded queue, batches, stop; each test with a worker
on its own thread and on a lane of shared threads, as a formation host runs them."""

from __future__ import annotations

import threading
import time

import pytest

from fracmon_ros.nodes import _worker
from fracmon_ros.nodes._worker import (
    Lane,
    Worker,
    share_worker_threads,
    shared_lane,
    stop_shared_lanes,
)

MODES = ("own thread", "lane")


@pytest.fixture(params=MODES)
def make(request):
    """``make(**kwargs)``: a Worker on its own thread, or on a lane of one thread."""
    lane = Lane("test") if request.param == "lane" else None
    return lambda **kwargs: Worker("test", lane=lane, **kwargs)


def _wait(predicate, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.005)
    return True


def test_drops_oldest_droppable_jobs_beyond_capacity_and_keeps_control_jobs(make):
    gate, running = threading.Event(), threading.Event()
    done: list[str] = []
    dropped: list[str] = []
    batches: list[int] = []
    jobs: dict = {}

    def job(name: str):
        def run() -> None:
            if name == "block":  # the first job holds the worker while the others queue
                running.set()
                gate.wait(5.0)
            done.append(name)
        jobs[run] = name
        return run

    worker = make(on_error=lambda exc: None, capacity=3,
                  on_drop=lambda j: dropped.append(jobs[j]),
                  after_batch=lambda: batches.append(len(done)))
    worker.submit(job("block"), droppable=True)
    assert running.wait(5.0)
    worker.submit(job("plan"))
    for i in range(5):
        worker.submit(job(f"b{i}"), droppable=True)
    assert dropped == ["b0", "b1"]  # 5 droppable queued, capacity 3: the oldest two go
    assert worker.pending == 1 + 4
    gate.set()
    assert _wait(lambda: worker.pending == 0)
    assert done == ["block", "plan", "b2", "b3", "b4"]
    assert batches == [1, 5]  # after the first job's batch, then after the queued four
    assert worker.stop()


def test_errors_are_reported_and_the_worker_goes_on(make):
    errors: list[BaseException] = []
    done: list[int] = []
    worker = make(on_error=errors.append)
    worker.submit(lambda: 1 / 0)
    worker.submit(lambda: done.append(1))
    assert _wait(lambda: done == [1])
    assert len(errors) == 1 and isinstance(errors[0], ZeroDivisionError)
    assert worker.stop()


def test_stop_waits_for_the_running_job_and_drops_the_rest(make):
    started = threading.Event()
    done: list[str] = []

    def slow() -> None:
        started.set()
        time.sleep(0.3)
        done.append("slow")

    worker = make(on_error=lambda exc: None)
    worker.submit(slow)
    worker.submit(lambda: done.append("never"))
    assert started.wait(5.0)
    assert worker.stop(timeout=5.0)
    assert done == ["slow"]
    worker.submit(lambda: done.append("after stop"))
    time.sleep(0.05)
    assert done == ["slow"] and worker.pending == 0


def _endless(started: threading.Event, reached: list[str]):
    def run() -> None:  # a fit that would run a minute: pure Python, like the fit's loops
        started.set()
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            pass
        reached.append("end")
    return run


def test_stop_cancels_a_running_job_unreported():
    started = threading.Event()
    errors: list[BaseException] = []
    reached: list[str] = []
    worker = Worker("test", on_error=errors.append)
    worker.submit(_endless(started, reached))
    assert started.wait(5.0)
    assert worker.stop() is False  # it was running: cancelled, not awaited
    worker._thread.join(30.0)
    assert not worker._thread.is_alive(), "the cancelled job went on"
    assert reached == [] and errors == [] and worker.pending == 0


def test_a_cancelled_job_leaves_the_lane_serving_the_other_workers():
    lane = Lane("test")
    started, reached, errors, done = threading.Event(), [], [], []
    doomed = Worker("doomed", on_error=errors.append, lane=lane)
    other = Worker("other", on_error=errors.append, lane=lane)
    doomed.submit(_endless(started, reached))
    assert started.wait(5.0)
    other.submit(lambda: done.append("other"))  # waits for the lane's one thread
    assert doomed.stop() is False  # running: cancelled, not awaited
    assert _wait(lambda: done == ["other"]), "the lane stopped serving after the cancel"
    assert reached == [] and errors == [] and doomed.pending == 0
    assert lane.threads[0].is_alive()
    other.submit(lambda: done.append("again"))  # no cancel left pending for the next job
    assert _wait(lambda: done == ["other", "again"]) and errors == []
    assert other.stop()


def test_workers_of_a_lane_take_turns_in_the_order_their_jobs_came():
    lane = Lane("test")
    gate, running = threading.Event(), threading.Event()
    order: list[str] = []
    a, b, c = (Worker(name, on_error=lambda exc: None, lane=lane) for name in "abc")

    def hold() -> None:
        running.set()
        gate.wait(5.0)
        order.append("a1")

    a.submit(hold)
    assert running.wait(5.0)
    b.submit(lambda: order.append("b1"))
    a.submit(lambda: order.append("a2"))  # a is running: it queues again after its batch
    c.submit(lambda: order.append("c1"))
    b.submit(lambda: order.append("b2"))  # b is already queued: same batch as b1
    assert [a.pending, b.pending, c.pending] == [2, 2, 1]
    gate.set()
    assert _wait(lambda: len(order) == 5)
    assert order == ["a1", "b1", "b2", "c1", "a2"]
    assert lane.threads[0].is_alive() and len(lane.threads) == 1


def test_a_lane_of_two_threads_runs_two_workers_at_once_never_one_worker_twice():
    lane = Lane("test", threads=2)
    inside = {"a": 0, "b": 0}
    most = {"a": 0, "b": 0, "both": 0}
    lock = threading.Lock()

    def job(name: str):
        def run() -> None:
            with lock:
                inside[name] += 1
                most[name] = max(most[name], inside[name])
                most["both"] = max(most["both"], sum(inside.values()))
            time.sleep(0.02)
            with lock:
                inside[name] -= 1
        return run

    workers = {name: Worker(name, on_error=lambda exc: None, lane=lane) for name in inside}
    for _ in range(10):
        for name, worker in workers.items():
            worker.submit(job(name))
    assert _wait(lambda: all(w.pending == 0 for w in workers.values()))
    assert most["a"] == most["b"] == 1 and most["both"] == 2


def test_share_worker_threads_gives_the_workers_of_one_name_one_lane():
    assert shared_lane("identifier") is None  # the default: a thread per worker
    threads = threading.active_count()
    share_worker_threads(1)
    try:
        workers = [Worker("pool test", on_error=lambda exc: None) for _ in range(20)]
        lane = shared_lane("pool test")
        assert lane is not None and all(w._lane is lane for w in workers)
        assert shared_lane("another kind") is not lane
        assert threading.active_count() == threads + 2  # the two lanes' threads, no others
        done: list[int] = []
        for i, w in enumerate(workers):
            w.submit(lambda i=i: done.append(i))
        assert _wait(lambda: len(done) == 20) and done == list(range(20))
        with pytest.raises(ValueError, match="expected 0"):
            share_worker_threads(-1)
        stop_shared_lanes()  # a host closing: its lanes stop, the next host gets new ones
        assert lane.stopped and shared_lane("pool test") is not lane
        again: list[str] = []
        Worker("pool test", on_error=lambda exc: None).submit(lambda: again.append("ran"))
        assert _wait(lambda: again == ["ran"])
    finally:
        share_worker_threads(0)
        _worker._LANES.clear()
    assert Worker("pool test", on_error=lambda exc: None)._thread is not None


def test_a_stopped_lane_cancels_its_batch_and_starts_no_other():
    lane = Lane("test")
    started, reached, done = threading.Event(), [], []
    running = Worker("running", on_error=lambda exc: None, lane=lane)
    queued = Worker("queued", on_error=lambda exc: None, lane=lane)
    running.submit(_endless(started, reached))
    assert started.wait(5.0)
    queued.submit(lambda: done.append("queued"))
    lane.stop()
    assert _wait(lambda: running.pending == 0), "the running batch was not cancelled"
    queued.submit(lambda: done.append("after the stop"))
    time.sleep(0.1)
    assert reached == [] and done == [] and lane.threads[0].is_alive()
    assert queued.stop() and running.stop()
