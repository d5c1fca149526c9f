"""Simulated hosts: Linux network namespaces on one bridge, for the tests and benchmarks that
put the nodes of a graph on separate machines (imported by both; needs root or CAP_NET_ADMIN).

``Hosts(["sim", "ident", "rec"])`` creates, under names unique to this run (``fm<pid><hex>-…``,
so two runs never collide):

* a namespace ``…-br`` holding only a bridge ``br0`` (no address: the root namespace is never
  touched, nothing of the machine's own network is reachable);
* per host a namespace ``…-<host>`` with ``lo`` up and ``eth0`` (``10.88.0.<i+1>/24``, multicast
  on, a route for 224.0.0.0/4 so DDS discovery multicast leaves through it), the other end of its
  veth pair being port ``v<i>`` of the bridge.

Processes run in a host with :meth:`Hosts.command` (``ip netns exec NAME …``) and the
environment of :meth:`Hosts.env`: Fast DDS with the UDPv4 transport only — its shared-memory
transport would otherwise carry the data between processes of the same machine past the veths
(same ``/dev/shm``), and unplugging a host would change nothing — and discovery on the subnet.
:meth:`Hosts.unplug` / :meth:`Hosts.plug` take the bridge side of a host's veth down and up (the
cable pulled at the switch: the host's own interface keeps its address and routes, and loses its
carrier); :meth:`Hosts.counters` reads the host's interface byte counters, which is how callers
check that their traffic really crossed the veths.

Everything is removed by :meth:`Hosts.close` (also at interpreter exit and on SIGTERM): processes
still running in the namespaces are killed by pid (``ip netns pids``), then the namespaces go,
and their veths and the bridge with them.
"""

from __future__ import annotations

import atexit
import os
import secrets
import signal
import subprocess
from collections.abc import Iterable, Mapping, Sequence

__all__ = ["Hosts", "NetnsError", "leftovers", "unavailable"]

SUBNET = "10.88.0"


class NetnsError(RuntimeError):
    """An ``ip`` command failed (its stderr is the message)."""


def _ip(*args: str, check: bool = True) -> str:
    proc = subprocess.run(["ip", *args], capture_output=True, text=True, check=False)
    if check and proc.returncode != 0:
        raise NetnsError(f"ip {' '.join(args)}: {proc.stderr.strip() or proc.returncode}")
    return proc.stdout


def unavailable() -> str | None:
    """Why network namespaces cannot be used here (None: they can): creates and removes one
    namespace with a veth pair, the least the harness needs."""
    name = f"fm{os.getpid()}{secrets.token_hex(2)}-probe"
    try:
        _ip("netns", "add", name)
    except FileNotFoundError:
        return "the ip command (iproute2) is not installed"
    except NetnsError as exc:
        return f"cannot create a network namespace ({exc}; needs root or CAP_NET_ADMIN)"
    try:
        _ip("-n", name, "link", "add", "a0", "type", "veth", "peer", "name", "a1")
    except NetnsError as exc:
        return f"cannot create a veth pair ({exc})"
    finally:
        _ip("netns", "delete", name, check=False)
    return None


_LIVE: list[Hosts] = []
_previous_sigterm = None


def _close_all() -> None:
    for hosts in list(_LIVE):
        hosts.close()


def _on_sigterm(signum, frame) -> None:
    _close_all()
    handler = _previous_sigterm
    if callable(handler):
        handler(signum, frame)
    else:
        raise SystemExit(128 + signum)


def _install_cleanup() -> None:
    global _previous_sigterm
    if _previous_sigterm is not None:
        return
    atexit.register(_close_all)
    try:
        _previous_sigterm = signal.signal(signal.SIGTERM, _on_sigterm) or signal.SIG_DFL
    except ValueError:  # not the main thread: atexit and close() still clean up
        _previous_sigterm = signal.SIG_DFL


class Hosts:
    """Namespaces ``names`` on one bridge (module docstring); a context manager."""

    def __init__(self, names: Sequence[str]) -> None:
        if len(set(names)) != len(names) or not names:
            raise ValueError(f"host names must be distinct and not empty: {list(names)}")
        self.tag = f"fm{os.getpid()}{secrets.token_hex(2)}"
        self.bridge = f"{self.tag}-br"
        self.names = list(names)
        self.namespaces = {h: f"{self.tag}-{h}" for h in self.names}
        self.addresses = {h: f"{SUBNET}.{i + 1}" for i, h in enumerate(self.names)}
        self._ports = {h: f"v{i}" for i, h in enumerate(self.names)}
        self._created: list[str] = []
        _install_cleanup()
        _LIVE.append(self)
        try:
            self._create()
        except BaseException:
            self.close()
            raise

    def _create(self) -> None:
        _ip("netns", "add", self.bridge)
        self._created.append(self.bridge)
        br = ("-n", self.bridge)
        _ip(*br, "link", "add", "br0", "type", "bridge")
        # flood multicast to every port: no IGMP querier runs on this bridge
        _ip(*br, "link", "set", "br0", "type", "bridge", "mcast_snooping", "0")
        _ip(*br, "link", "set", "br0", "up")
        for host in self.names:
            ns, port = self.namespaces[host], self._ports[host]
            _ip("netns", "add", ns)
            self._created.append(ns)
            _ip(*br, "link", "add", port, "type", "veth", "peer", "name", "eth0", "netns", ns)
            _ip(*br, "link", "set", port, "master", "br0")
            _ip(*br, "link", "set", port, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "addr", "add", f"{self.addresses[host]}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up", "multicast", "on")
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", "eth0")

    def __enter__(self) -> Hosts:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- running things in a host ---------------------------------------------------------------
    def command(self, host: str, argv: Iterable[str]) -> list[str]:
        """``argv`` run in ``host``'s namespace."""
        return ["ip", "netns", "exec", self.namespaces[host], *map(str, argv)]

    @staticmethod
    def env(base: Mapping[str, str]) -> dict[str, str]:
        """``base`` for a process in a host: Fast DDS over UDPv4 only (no shared memory past
        the veths), discovery on the subnet (multicast over the bridge)."""
        return {**base, "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
                "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}

    # -- the network ----------------------------------------------------------------------------
    def unplug(self, host: str) -> None:
        """Take the bridge side of ``host``'s veth down: the host is off the network."""
        _ip("-n", self.bridge, "link", "set", self._ports[host], "down")

    def plug(self, host: str) -> None:
        """Bring ``host`` back onto the network."""
        _ip("-n", self.bridge, "link", "set", self._ports[host], "up")

    def counters(self, host: str) -> dict[str, int]:
        """``rx_bytes``, ``tx_bytes``, ``rx_packets``, ``tx_packets`` of ``host``'s eth0."""
        out = {}
        for key in ("rx_bytes", "tx_bytes", "rx_packets", "tx_packets"):
            out[key] = int(subprocess.run(
                self.command(host, ["cat", f"/sys/class/net/eth0/statistics/{key}"]),
                capture_output=True, text=True, check=True).stdout)
        return out

    def netem(self, host: str, spec: str) -> str | None:
        """Shape ``host``'s outgoing traffic with ``tc qdisc … netem SPEC`` (e.g. ``delay 5ms
        loss 1%``); returns why not (None: applied)."""
        proc = subprocess.run(["tc", "-n", self.namespaces[host], "qdisc", "add", "dev", "eth0",
                               "root", "netem", *spec.split()], capture_output=True, text=True,
                              check=False)
        if proc.returncode != 0:
            return f"tc netem {spec}: {proc.stderr.strip() or proc.returncode}"
        return None

    # -- cleanup --------------------------------------------------------------------------------
    def pids(self) -> list[int]:
        """Processes still running in this run's namespaces."""
        found = []
        for ns in self._created:
            found += [int(p) for p in _ip("netns", "pids", ns, check=False).split()]
        return found

    def close(self) -> None:
        """Kill what still runs in the namespaces (by pid), delete them; idempotent."""
        for pid in self.pids():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for ns in reversed(self._created):
            _ip("netns", "delete", ns, check=False)
        self._created.clear()
        if self in _LIVE:
            _LIVE.remove(self)


def leftovers(tag: str) -> list[str]:
    """Namespaces whose name starts with ``tag`` (an empty list once a run cleaned up)."""
    return [line.split()[0] for line in _ip("netns", "list").splitlines()
            if line.startswith(tag)]
