"""Starting the graph's nodes as child processes and reading/writing their params files: shared
by ``fracmon demo``, the walker demo and the script that records the committed test bag."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["NodeProcess", "config_dir", "node_command", "new_run_dir", "node_name_matches",
           "node_params", "params_for", "write_overrides", "stop_nodes", "stop_on_termination"]


def config_dir() -> Path:
    """``config/`` of the source tree, else ``<prefix>/share/fracmon_ros/config``."""
    here = Path(__file__).resolve().parents[3] / "config"
    if here.is_dir():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("fracmon_ros")) / "config"
    except Exception:
        return Path(sys.prefix) / "share" / "fracmon_ros" / "config"


def new_run_dir(out: Path) -> Path:
    """A new ``<out>/<YYYYmmdd-HHMMSS>[-N]`` directory of a demo run, with its ``logs/``.

    Atomic: each candidate is created with one ``mkdir`` (which fails if it exists), never
    checked first, so demos started at once from one directory each get their own."""
    from ...errors import UsageError

    stamp = time.strftime("%Y%m%d-%H%M%S")
    try:
        out.mkdir(parents=True, exist_ok=True)
        for suffix in range(100_000):
            run_dir = out / (f"{stamp}-{suffix}" if suffix else stamp)
            try:
                run_dir.mkdir()
            except FileExistsError:
                continue
            (run_dir / "logs").mkdir()
            return run_dir
    except OSError as exc:
        raise UsageError(f"cannot create a run directory in {out}: {exc.strerror or exc}"
                         ) from None
    raise UsageError(f"{out}: 100000 run directories named {stamp}[-N] exist already")


def node_name_matches(key: str, fqn: str) -> bool:
    """Whether the params-file key ``key`` (a node name, ``*`` one token, ``**`` any number of
    tokens, a name without a leading ``/`` taken from the root) names the node ``fqn``."""
    pattern = ""
    for token in key.strip("/").split("/"):
        pattern += {"**": "(?:/[^/]+)*", "*": "/[^/]+"}.get(token, "/" + re.escape(token))
    return re.fullmatch(pattern, fqn) is not None


def params_for(data: dict, node: str, namespace: str = "/") -> dict:
    """The parameters the parsed params file ``data`` gives ``node`` in ``namespace``: every
    entry whose key names the node merged in the file's order, later entries winning (rcl's
    rule: ``/f1/identifier`` above ``/**/identifier`` loses to it)."""
    fqn = namespace.rstrip("/") + "/" + node
    out: dict = {}
    for key, entry in data.items():
        if isinstance(key, str) and node_name_matches(key, fqn):
            out.update((entry or {}).get("ros__parameters", {}) or {})
    return out


def node_params(path: Path, node: str, namespace: str = "/") -> dict:
    """The parameters the params file ``path`` gives ``node`` in ``namespace``, as the node
    would see them (:func:`params_for`)."""
    from ...core.errors import ConfigurationError
    from ...limits import load_yaml

    return params_for(load_yaml(path, ConfigurationError) or {}, node, namespace)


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
    """One node in its own session (a terminal's Ctrl-C reaches the caller, which stops its nodes
    in order), its output in ``log``; stopped with SIGINT, then SIGKILL.

    The child gets ``FRACMON_PARENT_PID`` (:data:`~fracmon_ros.ros.lifetime.PARENT_ENV`): every
    node asks the kernel for SIGTERM when this process dies, however it dies (SIGKILL
    included), and then stops as on a Ctrl-C, so a killed demo leaves no orphan."""

    def __init__(self, name: str, argv: list[str], env: dict, log: Path) -> None:
        from ...ros.lifetime import PARENT_ENV

        self.name = name
        self.log_path = log
        self.log = open(log, "w", encoding="utf-8")  # noqa: SIM115 - closed in wait()
        self.popen = subprocess.Popen(argv, env={**env, PARENT_ENV: str(os.getpid())},
                                      stdout=self.log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, start_new_session=True)

    @property
    def kind(self) -> str:
        """The executable's name: ``name`` without a formation prefix (``f2/identifier``)."""
        return self.name.rsplit("/", 1)[-1]

    def alive(self) -> bool:
        return self.popen.poll() is None

    def interrupt(self) -> None:
        if self.alive():
            self.popen.send_signal(signal.SIGINT)

    def kill(self) -> None:
        """SIGKILL to the child's whole process group (its session)."""
        if self.alive():
            try:
                os.killpg(self.popen.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

    def wait(self, grace: float) -> int:
        """Exit status, killing the process if it has not exited within ``grace`` seconds."""
        try:
            code = self.popen.wait(grace)
        except subprocess.TimeoutExpired:
            self.kill()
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

    SIGINT goes to the nodes whose :attr:`~NodeProcess.kind` is named in ``first``, in that
    order (the data sources before their consumers), then to the other nodes but the recorder;
    ``settle()`` runs (e.g. the caller spins to take what they still publish) and each is
    awaited (10 s).  The recorder is stopped last (15 s), so that it records the tail.  If this is
    interrupted (a second Ctrl-C or SIGTERM), every child still running is killed on the way out.
    """
    rank = {name: i for i, name in enumerate(first)}
    producers = [c for c in children if c.kind != "recorder"]
    try:
        for child in sorted(producers, key=lambda c: rank.get(c.kind, len(rank))):
            child.interrupt()
        if settle is not None:
            settle()
        codes = {child.name: child.wait(10.0) for child in producers}
        for child in children:
            if child.kind == "recorder":
                codes[child.name] = child.stop(15.0)
    finally:
        for child in children:
            child.kill()
    return codes


def stop_on_termination() -> None:
    """Make SIGTERM and SIGHUP end the calling command like a Ctrl-C (``KeyboardInterrupt``), so
    that its ``finally`` stops the nodes it started (``timeout``, a closed terminal, ``kill``)."""
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.default_int_handler)
