"""How the graph's processes find each other: the three ways ``fracmon demo``, the launch files
and the benchmarks offer.

* ``localhost`` — DDS simple discovery on this machine only (``ROS_AUTOMATIC_DISCOVERY_RANGE=
  LOCALHOST``): every participant announces itself to the first 32 participant ports of
  127.0.0.1, so about 32 processes of a domain find each other.
* ``subnet`` — DDS simple discovery by multicast (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``):
  every participant announces itself to every other (n² discovery traffic).
* ``server`` — a Fast DDS Discovery Server (``fast-discovery-server``, shipped in the ROS wheels;
  ``fastdds discovery`` is its front end): every participant is its client
  (``ROS_DISCOVERY_SERVER=ADDRESS:PORT``) and learns from it only about the endpoints it matches
  (n traffic).  Tools that list the whole graph (``ros2 node list``, ``fracmon topic list``) need
  ``ROS_SUPER_CLIENT=TRUE`` to see everyone.

:class:`DiscoveryServer` starts the server binary directly, with ``LD_LIBRARY_PATH`` holding the
wheels' libraries (the ``fastdds`` script would need ``psutil``, not a dependency here).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["DISCOVERY_MODES", "DiscoveryServer", "discovery_env", "server_binary"]

DISCOVERY_MODES = ("localhost", "subnet", "server")


def server_binary() -> Path:
    """``<prefix>/bin/fast-discovery-server`` of the running interpreter's environment."""
    return Path(sys.prefix) / "bin" / "fast-discovery-server"


def _library_path() -> str:
    site = Path(sys.prefix) / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}"
    dirs = [Path(sys.prefix) / "lib", site / "site-packages" / "ros_fastdds.libs"]
    old = os.environ.get("LD_LIBRARY_PATH", "")
    return os.pathsep.join([str(d) for d in dirs if d.is_dir()] + ([old] if old else []))


def free_udp_port(address: str = "127.0.0.1") -> int:
    """A UDP port nobody on ``address`` uses right now (the kernel's choice)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((address, 0))
        return int(sock.getsockname()[1])


class DiscoveryServer:
    """A Fast DDS Discovery Server child process listening on ``address:port`` (UDP).

    ``port`` None takes a free one.  ``server_id`` fixes the server's GUID prefix (the
    ``-i`` option), so clients that saw a previous server on the same address accept a
    restarted one.  Use as a context manager, or :meth:`start` and :meth:`stop`.
    """

    def __init__(self, address: str = "127.0.0.1", port: int | None = None,
                 log: Path | None = None, server_id: int = 0,
                 prefix: list[str] | None = None) -> None:
        self.address = address
        self.port = port if port is not None else free_udp_port(address)
        self.log = log
        self.server_id = server_id
        self.prefix = list(prefix or [])
        """Words before the command (e.g. ``ip netns exec NAME``)."""
        self.popen: subprocess.Popen | None = None

    @property
    def locator(self) -> str:
        """``ADDRESS:PORT``: the value of ``ROS_DISCOVERY_SERVER`` for its clients."""
        return f"{self.address}:{self.port}"

    def start(self, settle: float = 0.3) -> DiscoveryServer:
        binary = server_binary()
        if not binary.exists():
            raise FileNotFoundError(f"{binary} not found (it ships with the ros-fastdds wheel)")
        env = dict(os.environ, LD_LIBRARY_PATH=_library_path())
        for name in ("ROS_DISCOVERY_SERVER", "ROS_SUPER_CLIENT"):
            env.pop(name, None)
        out = open(self.log, "w", encoding="utf-8") if self.log else subprocess.DEVNULL  # noqa: SIM115
        self.popen = subprocess.Popen(
            [*self.prefix, str(binary), "42", "-i", str(self.server_id), "-l", self.address,
             "-p", str(self.port)], env=env, stdout=out, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True)
        if out is not subprocess.DEVNULL:
            out.close()
        # its clients keep pinging the server until it answers, so nothing to wait for but a
        # start that fails at once (e.g. the port is taken); its output is block-buffered
        time.sleep(settle)
        if self.popen.poll() is not None:
            raise RuntimeError(f"the discovery server exited (status {self.popen.returncode}) "
                               f"on {self.locator}")
        return self

    def alive(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def stop(self, grace: float = 5.0) -> None:
        """SIGINT, then SIGKILL after ``grace`` seconds."""
        if self.popen is None:
            return
        if self.popen.poll() is None:
            self.popen.send_signal(2)
            try:
                self.popen.wait(grace)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(5.0)

    def __enter__(self) -> DiscoveryServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def discovery_env(env: dict[str, str], mode: str,
                  server: DiscoveryServer | None = None) -> dict[str, str]:
    """``env`` for ROS processes discovering each other the ``mode`` way (a copy)."""
    out = dict(env)
    for name in ("ROS_DISCOVERY_SERVER", "ROS_SUPER_CLIENT"):
        out.pop(name, None)
    if mode == "localhost":
        out["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    elif mode == "subnet":
        out["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    elif mode == "server":
        if server is None:
            raise ValueError("discovery mode server needs a DiscoveryServer")
        out["ROS_DISCOVERY_SERVER"] = server.locator
        out["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    else:
        raise ValueError(f"discovery {mode!r}: one of {', '.join(DISCOVERY_MODES)}")
    return out
