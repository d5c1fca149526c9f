"""Starting the graph's nodes as child processes and reading/writing their params files: shared
by ``fracmon demo``, the walker demo and the script that records the committed test bag."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["NodeProcess", "config_dir", "node_command", "node_params", "write_overrides",
           "stop_nodes"]


def config_dir() -> Path:
    """``config/`` of the source tree, else ``<prefix>/share/fracmon_ros/config``."""
    here = Path(__file__).resolve().parents[2] / "config"
    if here.is_dir():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("fracmon_ros")) / "config"
    except Exception:
        return Path(sys.prefix) / "share" / "fracmon_ros" / "config"


def node_params(path: Path, node: str) -> dict:
    """The parameters a params file gives ``node``: its ``/**`` (all nodes), ``/**/<node>`` and
    ``<node>`` sections merged, later ones winning, as the node would see them."""
    import yaml

    data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    out: dict = {}
    for key in ("/**", f"/**/{node}", node):
        out.update((data.get(key) or {}).get("ros__parameters", {}) or {})
    return out


def write_overrides(path: Path, values: dict[str, dict]) -> Path:
    """A params file ``{node: {param: value}}`` under ``/**/<node>`` keys.

    ``-p name:=value`` on the command line is a ``/**`` (all nodes) override, which a params
    file's node-specific ``/**/<node>`` entry beats; a second ``--params-file`` with the same
    keys, given after the first, wins.
    """
    import yaml

    data = {f"/**/{node}": {"ros__parameters": dict(params)} for node, params in values.items()}
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def node_command(name: str) -> list[str]:
    """The console script next to this interpreter, else ``python -m fracmon_ros.nodes.X``."""
    script = Path(sys.executable).with_name(name)
    if script.exists():
        return [str(script)]
    found = shutil.which(name)
    if found:
        return [found]
    return [sys.executable, "-m", f"fracmon_ros.nodes.{name}"]


class NodeProcess:
    """One node in its own session, its output in ``log``; stopped with SIGINT, then SIGKILL."""

    def __init__(self, name: str, argv: list[str], env: dict, log: Path) -> None:
        self.name = name
        self.log_path = log
        self.log = open(log, "w", encoding="utf-8")  # noqa: SIM115 - closed in wait()
        self.popen = subprocess.Popen(argv, env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, start_new_session=True)

    def alive(self) -> bool:
        return self.popen.poll() is None

    def interrupt(self) -> None:
        if self.alive():
            self.popen.send_signal(signal.SIGINT)

    def wait(self, grace: float) -> int:
        """Exit status, killing the process if it has not exited within ``grace`` seconds."""
        try:
            code = self.popen.wait(grace)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            code = self.popen.wait(5.0)
        self.log.close()
        return code

    def stop(self, grace: float = 15.0) -> int:
        """SIGINT, then :meth:`wait`."""
        self.interrupt()
        return self.wait(grace)

    def tail(self, lines: int = 15) -> str:
        try:
            text = self.log_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])


def stop_nodes(children: Sequence[NodeProcess], first: Sequence[str] = (),
               settle: Callable[[], None] | None = None) -> dict[str, int]:
    """Stop a graph of child nodes; each one's exit status by name.

    SIGINT goes to the nodes named in ``first``, in that order (the data sources before their
    consumers), then to the other nodes but the recorder; ``settle()`` runs (e.g. the caller
    spins to take what they still publish) and each is awaited (10 s).  The recorder is stopped
    last (15 s), so that it records the tail.
    """
    rank = {name: i for i, name in enumerate(first)}
    producers = [c for c in children if c.name != "recorder"]
    for child in sorted(producers, key=lambda c: rank.get(c.name, len(rank))):
        child.interrupt()
    if settle is not None:
        settle()
    codes = {child.name: child.wait(10.0) for child in producers}
    for child in children:
        if child.name == "recorder":
            codes[child.name] = child.stop(15.0)
    return codes
