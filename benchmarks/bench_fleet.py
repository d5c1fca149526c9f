"""Benchmark: the fleet_monitor's cost at 100 and 1000 formations, offline, side by side.

What ``fleet_monitor`` does per second with ``N`` formations of three nodes, each node publishing
one ``/diagnostics`` array a second (``DiagnosticsReporter``, 1 Hz), and one summary a second
(``publish_period`` 1 s): for every array ``records_of`` + merge into its table, and per summary
``fleet_summary`` + ``fleet_array`` (the ``/diagnostics_agg`` message).  Real
``DiagnosticArray`` messages (rclpy's Python types, no middleware); CPU time of this process
(``time.process_time``).  Side by side: the merge that copied the table for every array
(``merge``, as the node did before) against the in-place ``merge_into`` it uses now.

Usage: ``.venv/bin/python benchmarks/bench_fleet.py`` — prints a markdown table, writes
``benchmarks/results/fleet.json``.
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, write_results  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402

from fracmon_ros.core.fleet.summary import fleet_summary, merge, merge_into  # noqa: E402
from fracmon_ros.ros.fleet import fleet_array, records_of  # noqa: E402

NODES = ("identifier", "network_sim", "sweep_excitation")


def arrays(n: int, second: int) -> list[DiagnosticArray]:
    """One second of /diagnostics: an array per node of each of ``n`` formations."""
    out = []
    for k in range(1, n + 1):
        for node in NODES:
            msg = DiagnosticArray()
            msg.header.stamp.sec = second
            st = DiagnosticStatus(name=f"/f{k}/{node}: status", level=b"\x00",
                                  message="ok", hardware_id="tree7")
            st.values = [KeyValue(key="order", value="0.5"),
                         KeyValue(key="baseline_order", value="0.5"),
                         KeyValue(key="blocks", value=str(second))] if node == "identifier" \
                else [KeyValue(key="blocks", value=str(second))]
            msg.status = [st]
            out.append(msg)
    return out


def one_second(n: int, seconds: int, merge_kind: str) -> dict:
    latest: dict = {}
    receive = summary = 0.0
    for s in range(seconds):
        batch = arrays(n, s)  # built outside the timing: that is the middleware's work
        t0 = time.process_time()
        for msg in batch:
            records = list(records_of(msg, float(s)))
            if merge_kind == "copy":
                latest, _ = merge(latest, records, 5.0)
            else:
                merge_into(latest, records, 5.0)
        t1 = time.process_time()
        fleet_array(fleet_summary(latest, float(s) + 0.5, 5.0, {}), float(s))
        t2 = time.process_time()
        receive += t1 - t0
        summary += t2 - t1
    return {"receive_s": receive / seconds, "summary_s": summary / seconds,
            "cpu_percent": 100.0 * (receive + summary) / seconds}


def main() -> None:
    rows = []
    t0 = time.perf_counter()
    for n in (100, 1000):
        for kind in ("copy", "in place"):
            r = one_second(n, 3, kind)
            rows.append({"formations": n, "merge": kind, **r})
    payload = {"machine": machine(), "loadavg": os.getloadavg(),
               "seconds": time.perf_counter() - t0, "rows": rows}
    write_results("fleet", payload)
    print(f"load average {payload['loadavg'][0]:.1f}")
    print("| formations | statuses/s | merge | receive (s per s) | summary (s per s) | "
          "CPU % of a core |")
    print("|---:|---:|---|---:|---:|---:|")
    for r in rows:
        print(f"| {r['formations']} | {3 * r['formations']} | {r['merge']} | "
              f"{r['receive_s']:.4f} | {r['summary_s']:.4f} | {r['cpu_percent']:.1f} |")
    print("\nThe fleet_monitor's own work per second (3 statuses a second per formation, one "
          "summary a second), without the middleware's deserialisation.  The copying merge "
          "grew with the square of the fleet (each array copied the whole table); in place it "
          "is linear: 1000 formations cost a few % of a core.")


if __name__ == "__main__":
    main()
