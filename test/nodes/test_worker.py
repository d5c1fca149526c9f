"""The nodes' worker thread (nodes/_common.Worker): bounded queue, batches, stop."""

from __future__ import annotations

import threading
import time

from fracmon_ros.nodes._common import Worker


def _wait(predicate, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.005)
    return True


def test_drops_oldest_droppable_jobs_beyond_capacity_and_keeps_control_jobs():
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

    worker = Worker("test", on_error=lambda exc: None, capacity=3,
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


def test_errors_are_reported_and_the_worker_goes_on():
    errors: list[BaseException] = []
    done: list[int] = []
    worker = Worker("test", on_error=errors.append)
    worker.submit(lambda: 1 / 0)
    worker.submit(lambda: done.append(1))
    assert _wait(lambda: done == [1])
    assert len(errors) == 1 and isinstance(errors[0], ZeroDivisionError)
    assert worker.stop()


def test_stop_waits_for_the_running_job_and_drops_the_rest():
    started = threading.Event()
    done: list[str] = []

    def slow() -> None:
        started.set()
        time.sleep(0.3)
        done.append("slow")

    worker = Worker("test", on_error=lambda exc: None)
    worker.submit(slow)
    worker.submit(lambda: done.append("never"))
    assert started.wait(5.0)
    assert worker.stop(timeout=5.0)
    assert done == ["slow"]
    worker.submit(lambda: done.append("after stop"))
    time.sleep(0.05)
    assert done == ["slow"] and worker.pending == 0


def test_stop_cancels_a_running_job_unreported():
    started = threading.Event()
    errors: list[BaseException] = []
    reached: list[str] = []

    def endless() -> None:  # a fit that would run a minute: pure Python, like the fit's loops
        started.set()
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            pass
        reached.append("end")

    worker = Worker("test", on_error=errors.append)
    worker.submit(endless)
    assert started.wait(5.0)
    assert worker.stop() is False  # it was running: cancelled, not awaited
    worker._thread.join(30.0)
    assert not worker._thread.is_alive(), "the cancelled job went on"
    assert reached == [] and errors == [] and worker.pending == 0
