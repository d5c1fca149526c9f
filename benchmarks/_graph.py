"""Helpers of the benchmarks that run ROS graphs (bench_recorder, bench_load): their
environment, a ``/diagnostics`` watcher, process CPU time and what a recorded bag holds."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path


def graph_env(default_domain: int, domain: int | None = None) -> dict[str, str]:
    """This environment for the graph's processes: ``domain`` (else the caller's
    ``ROS_DOMAIN_ID``, else ``default_domain``), localhost-only discovery, unbuffered output,
    single-threaded BLAS unless set."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain if domain is not None else
                               env.get("ROS_DOMAIN_ID") or default_domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def bag_blocks(bag: Path, suffix: str = "/response") -> dict[str, list[int]]:
    """topic -> sequence numbers of the SampleBlock messages on topics ending in ``suffix``."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list[int]] = {}
    with open(next(bag.glob("*.mcap")), "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        topics = [c.topic for c in summary.channels.values() if c.topic.endswith(suffix)]
        for _, channel, _, msg in reader.iter_decoded_messages(topics=topics):
            out.setdefault(channel.topic, []).append(int(msg.sequence))
    return out


def bag_loss_record(bag: Path) -> dict[str, dict[str, int]]:
    """The recorder's loss counts by topic: ``custom_data`` ``fracmon.loss`` of the rosbag2
    metadata record in the MCAP file (read with ``mcap``; empty if none)."""
    import yaml
    from mcap.reader import make_reader

    with open(next(bag.glob("*.mcap")), "rb") as fh:
        for record in make_reader(fh).iter_metadata():
            if record.name == "rosbag2":
                info = yaml.safe_load(record.metadata.get("serialized_metadata", "")) or {}
                return json.loads((info.get("custom_data") or {}).get("fracmon.loss", "{}"))
    return {}


class DiagnosticsWatch:
    """Latest ``/diagnostics`` key-values by status name, from a helper node in this process."""

    def __init__(self, name: str) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.signals import SignalHandlerOptions

        from fracmon_ros.ros.topics import DIAGNOSTICS_QOS

        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, start_parameter_services=False)
        self.status: dict[str, dict[str, str]] = {}
        self.levels: dict[str, int] = {}

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                self.status[st.name] = {kv.key: kv.value for kv in st.values}
                self.levels[st.name] = st.level[0] if isinstance(st.level, bytes) else st.level
        self.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag,
                                      DIAGNOSTICS_QOS)

    def spin(self, seconds: float) -> None:
        import rclpy

        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.05)

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown()


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a running process (Linux ``/proc``)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mb(pid: int) -> float:
    """Resident memory of process ``pid`` (MB; NaN once it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")
