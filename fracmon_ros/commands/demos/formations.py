"""The formations a demo runs and what it does to each: read from one ROS 2 params file.

A fleet params file (``config/fleet.yaml``) is an ordinary ``--params-file`` file.  Formation K
runs in the namespace ``/fK``; its nodes (``network_sim``, ``sweep_excitation``,
``identifier``) get what the file's entries give ``/fK/<node>`` by rcl's rules (wildcards
``/**``, ``/**/identifier``, ``/f2/**``, …, later entries winning).  Its damage schedule is the
entry of the demo's own node in that namespace, ``/fK/fracmon_demo``:

``damage``
    damage specs injected through ``network_sim``'s parameter service (``[]`` or ``""``: none)
``inject_after_periods``
    excitation periods of sample time between the baseline (its last estimate) and the
    injection (default 0: as soon as the identifier is within one period of the stream)
``expect``
    the outcome that counts as ok: an alert kind (``stiffness_loss``, ``damping_loss``, …),
    ``alert`` (any kind) or ``none`` (silence: a false-alarm control, or a damage the sensor
    cannot see); default ``alert`` with damage, ``none`` without
``watch_periods``
    with ``expect: none``: periods of sample time of silence, after the baseline or the
    injection, that make the outcome ok (default 3)

Formations listed: the file names ``/f1`` … ``/fM`` as the first token of its keys (which must
be numbered from 1 without a gap).  **Formations beyond those listed cycle through them**:
formation K > M is formation J = (K − 1) mod M + 1 again — its nodes, network and schedule —
with its simulator's noise ``seed`` increased by K − J, so that the copies are independent
measurements.  A file that lists no formation gives every formation its wildcard settings.

:func:`plan_formations` checks everything before a process starts (a schedule naming a
component the formation's network does not have is one error line); :func:`resolved_entries`
is the params file the nodes are then started with: one ``/fK/<node>`` entry per node holding
exactly what :func:`plan_formations` read, so that the copies get their settings too.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from fracmon_ros.core.diagnosis.alerts import KIND_NAMES
from fracmon_ros.core.errors import ConfigurationError
from fracmon_ros.core.fleet.stagger import MAX_SPREAD, start_phase
from fracmon_ros.core.networks.model import NetworkModel, parse_network
from fracmon_ros.core.online.config import WindowSettings
from fracmon_ros.limits import load_yaml

from .processes import params_for

__all__ = ["DEMO_NODE", "FORMATION_NODES", "FormationPlan", "listed_formations",
           "plan_formations", "plan_formation", "read_params_file", "resolved_entries",
           "spread_starts"]

DEMO_NODE = "fracmon_demo"
"""Name of the demo's node in each formation namespace; its entry holds the schedule."""

FORMATION_NODES = ("identifier", "network_sim", "sweep_excitation")
"""The nodes of one formation."""

_WINDOWS = WindowSettings()
"""The identifier's window defaults (``hops``, ``discard_periods``)."""
_SCHEDULE_KEYS = ("damage", "inject_after_periods", "expect", "watch_periods")
_EXPECT = ("alert", "none", *KIND_NAMES.values())
_NETWORK_DEFAULTS = {"network": "tree", "layers": 7, "vehicles": 1000, "k": 2.0, "b": 1.0,
                     "masses": 0.0}
"""The nodes' defaults of the network parameters (as ``NETWORK_PARAMS`` declares them)."""

_FORMATION_KEY = re.compile(r"/?f([0-9]+)(?:/|$)")


@dataclass(frozen=True)
class FormationPlan:
    """One formation of a demo run: where, which network, what to inject, what to expect."""

    namespace: str
    """``/f1``, … (or the single demo's namespace)."""
    source: str
    """Namespace whose entries it takes (itself unless it is a cycled copy)."""
    params: dict[str, dict] = field(repr=False)
    """Node name → the parameters it gets."""
    model: NetworkModel = field(repr=False)
    damage: tuple[str, ...] = ()
    inject_after_periods: float = 0.0
    expect: str = "none"
    """An alert kind, ``alert`` (any) or ``none``."""
    watch_periods: float = 3.0
    baseline_estimates: int = 3

    @property
    def network(self) -> str:
        """E.g. ``7-layer tree, k = 2, b = 1``."""
        return self.model.description


def _damage_items(value) -> tuple[str, ...]:
    if value is None:
        return ()
    items = value.split(",") if isinstance(value, str) else [str(v) for v in value]
    return tuple(s.strip() for s in items if s.strip())


def listed_formations(data: dict, where: str = "params file") -> int:
    """How many formations the parsed params file lists (``/f1`` … ``/fM``); 0 if none."""
    numbers = set()
    for key in data:
        match = _FORMATION_KEY.match(str(key))
        if match:
            numbers.add(int(match.group(1)))
    if not numbers:
        return 0
    missing = sorted(set(range(1, max(numbers) + 1)) - numbers)
    if 0 in numbers or missing:
        bad = "/f0" if 0 in numbers else ", ".join(f"/f{k}" for k in missing)
        raise ConfigurationError(f"{where}: formations are numbered /f1, /f2, … without a gap; "
                                 f"{bad} {'is' if ',' not in bad else 'are'} "
                                 f"{'not allowed' if 0 in numbers else 'missing'}")
    return max(numbers)


def _number(value, what: str, low: float = 0.0) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number) or number < low:
        raise ConfigurationError(f"{what} = {value!r}: expected a number ≥ {low:g}")
    return number


def plan_formation(data: dict, namespace: str, source: str | None = None, seed_offset: int = 0,
                   where: str = "params file", damage: tuple[str, ...] | None = None,
                   expect: str | None = None) -> FormationPlan:
    """The plan of the formation in ``namespace`` that takes ``source``'s entries of the parsed
    params file ``data``; ``damage``/``expect`` replace the schedule's when given."""
    source = source or namespace
    params = {node: params_for(data, node, source) for node in FORMATION_NODES}
    if seed_offset:
        sim = params["network_sim"]
        sim["seed"] = int(sim.get("seed", 0)) + seed_offset
    # the schedule's keys among what the wildcards give every node; a misspelt key in an
    # entry of the demo's node itself is an error
    schedule = {k: v for k, v in params_for(data, DEMO_NODE, source).items()
                if k in _SCHEDULE_KEYS}
    label = f"{where}: {source}/{DEMO_NODE}"
    for key, entry in data.items():
        if str(key).rstrip("/").rsplit("/", 1)[-1] == DEMO_NODE:
            unknown = sorted(set((entry or {}).get("ros__parameters", {}) or {})
                             - set(_SCHEDULE_KEYS))
            if unknown:
                raise ConfigurationError(f"{where}: {key}: unknown parameter "
                                         f"{', '.join(unknown)} (known: "
                                         f"{', '.join(_SCHEDULE_KEYS)})")
    net = {**_NETWORK_DEFAULTS, **params["network_sim"]}
    try:
        model = parse_network(str(net["network"]), int(net["layers"]), int(net["vehicles"]),
                              float(net["k"]), float(net["b"]), float(net["masses"]))
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{where}: {source}/network_sim: {exc}") from None
    except ConfigurationError as exc:
        raise ConfigurationError(f"{where}: {source}/network_sim: {exc}") from None
    items = _damage_items(schedule.get("damage")) if damage is None else tuple(damage)
    if items and (reason := model.check_damage(items)):
        raise ConfigurationError(f"{label}: damage {', '.join(items)} on the "
                                 f"{model.description}: {reason}")
    if expect is None:
        expect = str(schedule.get("expect", "alert" if items else "none"))
    if expect not in _EXPECT:
        raise ConfigurationError(f"{label}: expect = {expect!r} is not one of "
                                 f"{', '.join(_EXPECT)}")
    if expect != "none" and not items:
        raise ConfigurationError(f"{label}: expect = {expect} but no damage is scheduled")
    baseline = params["identifier"].get("baseline_estimates", 3)
    return FormationPlan(
        namespace=namespace, source=source, params=params, model=model, damage=items,
        inject_after_periods=_number(schedule.get("inject_after_periods", 0.0),
                                     f"{label}: inject_after_periods"),
        expect=expect,
        watch_periods=_number(schedule.get("watch_periods", 3.0), f"{label}: watch_periods",
                              low=0.25),
        baseline_estimates=int(_number(baseline, f"{where}: {source}/identifier: "
                                       "baseline_estimates", low=1)))


def read_params_file(path: Path) -> dict:
    """A params file parsed (one error line if it cannot be read, is beyond the limits of
    :func:`fracmon_ros.limits.load_yaml`, or is no params file)."""
    data = load_yaml(path, ConfigurationError) or {}
    if not isinstance(data, dict) or not all(
            isinstance(v, dict) and "ros__parameters" in v for v in data.values()):
        raise ConfigurationError(f"{path}: not a ROS params file (every entry is "
                                 "'<node>: {ros__parameters: {…}}')")
    return data


def plan_formations(path: Path, count: int) -> list[FormationPlan]:
    """Formations ``/f1`` … ``/f<count>`` of the fleet params file ``path`` (module docstring:
    the listed ones, then copies cycling through them)."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ConfigurationError(f"the number of formations must be a positive integer, "
                                 f"got {count!r}")
    data = read_params_file(path)
    listed = listed_formations(data, str(path))
    plans = []
    for k in range(1, count + 1):
        j = (k - 1) % listed + 1 if listed else k
        plans.append(plan_formation(data, f"/f{k}", f"/f{j}", seed_offset=k - j,
                                    where=str(path)))
    return plans


def resolved_entries(plans: list[FormationPlan],
                     overrides: dict[str, dict] | None = None) -> dict[str, dict]:
    """A params file's content giving each formation's nodes exactly their planned parameters
    (``overrides`` — node → parameters — on top), one ``<namespace>/<node>`` entry each, and
    the schedule as the ``fracmon_demo`` entry."""
    out: dict[str, dict] = {}
    for plan in plans:
        for node, params in plan.params.items():
            out[f"{plan.namespace}/{node}"] = {"ros__parameters": {
                **params, **(overrides or {}).get(node, {})}}
        out[f"{plan.namespace}/{DEMO_NODE}"] = {"ros__parameters": {
            "damage": list(plan.damage), "inject_after_periods": plan.inject_after_periods,
            "expect": plan.expect, "watch_periods": plan.watch_periods}}
    return out


def spread_starts(hosted: list[list[str]], entries: dict[str, dict] | None = None,
                  hops: int | None = None, period: float | None = None,
                  most: float = MAX_SPREAD) -> dict[str, float]:
    """The ``start_delay`` of each formation's sweep that spreads each host's windows in wall
    time: formation j (from 0) of a host's n starts ``j·s/n`` periods later, ``s`` = one hop
    (``1/hops`` of a period) but at most ``most`` periods (default :data:`MAX_SPREAD`).

    Delaying the sweep shifts everything of its formation — the blocks as well as the windows
    they complete — whereas a longer discard of each identifier would shift the windows' ends
    but not the blocks: every sweep that starts together publishes its blocks together,
    and a window is ready only when the block holding its end arrives, so the spread windows
    of a host still fall into a few block arrivals (5 s blocks at 1×) and are fitted together.

    Parameters
    ----------
    hosted
        The namespaces of each host's formations.
    entries
        The params file's entries (``<namespace>/identifier`` gives a formation's ``hops``,
        ``<namespace>/sweep_excitation`` its excitation: :func:`~fracmon_ros.nodes.
        sweep_excitation.wall_period`); None: every formation has ``hops`` and ``period``.
    hops, period
        Estimates per period and the wall seconds of a period where ``entries`` say nothing
        (default the identifier's hops and the period the sweep's parameters give).

    Returns
    -------
    dict
        Namespace → ``start_delay`` (wall s, rounded to 1 ms; 0 for a sweep without a period
        or running as fast as its simulator answers).
    """
    from fracmon_ros.nodes.sweep_excitation import wall_period

    periods: dict[str, float] = {}  # the sweeps' parameters → wall period, designed once each
    out: dict[str, float] = {}
    for host in hosted:
        for j, ns in enumerate(host):
            ident = ((entries or {}).get(f"{ns}/identifier") or {}).get("ros__parameters", {})
            h = int(ident.get("hops", hops or _WINDOWS.hops))
            sweep = ((entries or {}).get(f"{ns}/sweep_excitation") or {}).get(
                "ros__parameters", {})
            wall = period
            if wall is None or sweep:
                key = repr(sorted(sweep.items()))
                if key not in periods:
                    periods[key] = wall_period(sweep)
                wall = periods[key]
            delay = start_phase(j, len(host), h, most) * wall
            out[ns] = round(delay, 3) if math.isfinite(delay) else 0.0
    return out
