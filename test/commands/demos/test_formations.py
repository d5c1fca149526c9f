"""The formations of ``fracmon demo --formations N`` read from one params file
(fracmon_ros.commands.demos.formations): the shipped fleet, cycling beyond the listed formations,
the file the nodes are started with, and one error line for each mistake."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from fracmon_ros.cli import main
from fracmon_ros.commands.demos.demo import host_formations
from fracmon_ros.commands.demos.formations import (
    MAX_SPREAD,
    plan_formations,
    resolved_entries,
    spread_starts,
)
from fracmon_ros.commands.demos.processes import config_dir, params_for
from fracmon_ros.core.errors import ConfigurationError

FLEET = config_dir() / "fleet.yaml"

COMMON = """/**:
  ros__parameters: {network: tree, layers: 7, k: 2.0, b: 1.0}
/**/network_sim:
  ros__parameters: {seed: 1, noise_snr_db: 40.0}
/**/identifier:
  ros__parameters: {baseline_estimates: 3}
"""


def _file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "fleet.yaml"
    path.write_text(COMMON + text, encoding="utf-8")
    return path


def test_shipped_fleet_lists_four_different_formations():
    plans = plan_formations(FLEET, 4)
    assert [p.namespace for p in plans] == ["/f1", "/f2", "/f3", "/f4"]
    assert [p.source for p in plans] == ["/f1", "/f2", "/f3", "/f4"]
    assert [p.damage for p in plans] == [("spring:1:1=0.1",), (), ("damper:1:1=0.1",),
                                         ("spring:1=0.1",)]
    assert [p.expect for p in plans] == ["stiffness_loss", "none", "damping_loss",
                                         "stiffness_loss"]
    assert [p.inject_after_periods for p in plans] == [0.0, 0.0, 1.0, 0.0]
    assert plans[0].network == "7-layer tree, k = 2, b = 1"
    assert plans[3].network == "1000-vehicle ladder, k = 100, b = 1"
    # /f4/** gives every node of /f4 the ladder; its own entries its band, rate and discard
    for node in ("network_sim", "sweep_excitation", "identifier"):
        assert plans[3].params[node]["network"] == "ladder", node
    assert plans[3].params["sweep_excitation"]["real_time_factor"] == 150.0
    assert plans[3].params["identifier"]["discard_periods"] == 3.0
    assert plans[0].params["sweep_excitation"]["real_time_factor"] == 15.0
    assert len({p.params["network_sim"]["seed"] for p in plans[:3]}) == 3


def test_formations_beyond_the_listed_cycle_through_them():
    plans = plan_formations(FLEET, 9)
    assert [p.source for p in plans] == ["/f1", "/f2", "/f3", "/f4", "/f1", "/f2", "/f3",
                                         "/f4", "/f1"]
    assert plans[4].namespace == "/f5"
    assert plans[4].damage == plans[0].damage and plans[4].expect == plans[0].expect
    assert plans[7].network == plans[3].network
    # a copy's noise is its own: the seed moves on by K - J
    assert plans[4].params["network_sim"]["seed"] == plans[0].params["network_sim"]["seed"] + 4
    assert plans[8].params["network_sim"]["seed"] == plans[0].params["network_sim"]["seed"] + 8
    assert [p.namespace for p in plan_formations(FLEET, 2)] == ["/f1", "/f2"]


@pytest.mark.parametrize("hosts", [1, 2, 3, 5])
def test_hosts_get_equal_shares_and_the_ladders_are_spread(hosts):
    plans = plan_formations(FLEET, 16)  # every fourth a 1000-vehicle ladder
    dealt = host_formations(plans, hosts)
    spaces = [[p.namespace for p in host] for host in dealt]
    assert sorted(sum(spaces, [])) == sorted(p.namespace for p in plans)  # each once
    for names in spaces:  # formation order on each host
        assert names == sorted(names, key=lambda ns: int(ns[2:]))
    sizes = [len(host) for host in dealt]
    ladders = [sum(p.model.kind == "ladder" for p in host) for host in dealt]
    assert max(sizes) - min(sizes) <= 1 and max(ladders) - min(ladders) <= 1
    assert sum(ladders) == 4


def test_each_hosts_sweeps_start_spread_over_one_hop_at_most_max_spread():
    hosted = [["/f1", "/f3", "/f5", "/f7"], ["/f2", "/f4"]]
    entries = {"/f4/identifier": {"ros__parameters": {"hops": 1}},
               "/f4/sweep_excitation": {"ros__parameters": {
                   "real_time_factor": 1.0, "band_low": -0.3, "band_high": 1.6, "n_lines": 16}}}
    delays = spread_starts(hosted, entries, hops=4, period=2.0)
    # /f4: its own sweep's period, 18.3 s at 1x (the capacity benchmark's multisine)
    assert delays == pytest.approx({"/f1": 0.0, "/f3": 2 / 16, "/f5": 2 * 2 / 16,
                                    "/f7": 3 * 2 / 16, "/f2": 0.0, "/f4": 18.3 * MAX_SPREAD / 2})
    # the defaults: config's 89.42 s multisine at 100x, four hops
    assert spread_starts([["/a", "/b"]])["/b"] == pytest.approx(0.8942 / 4 / 2, abs=1e-3)
    random = {"/b/sweep_excitation": {"ros__parameters": {"kind": "random"}}}
    assert spread_starts([["/a", "/b"]], random)["/b"] == 0.0  # no period: no delay


def test_file_without_formations_gives_each_the_wildcards(tmp_path):
    plans = plan_formations(_file(tmp_path, ""), 3)
    assert [p.source for p in plans] == ["/f1", "/f2", "/f3"]
    assert all(p.damage == () and p.expect == "none" and p.watch_periods == 3.0 for p in plans)


def test_resolved_file_gives_each_node_its_plan_and_the_overrides():
    plans = plan_formations(FLEET, 6)
    data = resolved_entries(plans, {"sweep_excitation": {"min_subscribers": 2}})
    data = yaml.safe_load(yaml.safe_dump(data, sort_keys=False))
    for plan in plans:
        for node, params in plan.params.items():
            got = params_for(data, node, plan.namespace)
            extra = {"min_subscribers": 2} if node == "sweep_excitation" else {}
            assert got == {**params, **extra}, (plan.namespace, node)
        schedule = params_for(data, "fracmon_demo", plan.namespace)
        assert schedule["damage"] == list(plan.damage)
        assert schedule["expect"] == plan.expect
    # the copy /f6 gets /f2's settings although the original names only /f2
    assert params_for(data, "network_sim", "/f6")["seed"] == 6


@pytest.mark.parametrize("text, expected", [
    ("/f1/fracmon_demo:\n  ros__parameters: {damage: ['spring:9:1=0.1']}\n",
     "/f1/fracmon_demo: damage spring:9:1=0.1 on the 7-layer tree"),
    ("/f1/fracmon_demo:\n  ros__parameters: {damage: 'spring:1:1=0.1,gear:1=2'}\n",
     "/f1/fracmon_demo: damage spring:1:1=0.1, gear:1=2 on the 7-layer tree"),
    ("/f1/fracmon_demo:\n  ros__parameters: {damge: ['spring:1:1=0.1']}\n",
     "/f1/fracmon_demo: unknown parameter damge (known: damage,"),
    ("/f1/fracmon_demo:\n  ros__parameters: {damage: 'spring:1:1=0.1', expect: cracked}\n",
     "/f1/fracmon_demo: expect = 'cracked' is not one of alert, none, unknown, "
     "stiffness_loss"),
    ("/f1/fracmon_demo:\n  ros__parameters: {expect: stiffness_loss}\n",
     "/f1/fracmon_demo: expect = stiffness_loss but no damage is scheduled"),
    ("/f1/fracmon_demo:\n  ros__parameters: {damage: 'spring:1:1=0.1', "
     "inject_after_periods: -1}\n", "inject_after_periods = -1: expected a number ≥ 0"),
    ("/f1/network_sim:\n  ros__parameters: {seed: 1}\n/f3/network_sim:\n"
     "  ros__parameters: {seed: 3}\n", "formations are numbered /f1, /f2, … without a gap; "
     "/f2 is missing"),
    ("/f1/network_sim:\n  ros__parameters: {seed: 1}\n/f2/**:\n  ros__parameters: "
     "{network: star}\n", "/f2/network_sim: network 'star' is "
     "not one of tree, ladder"),
])
def test_mistakes_are_one_clear_error(tmp_path, text, expected):
    path = _file(tmp_path, text)
    with pytest.raises(ConfigurationError) as info:
        plan_formations(path, 2)
    assert str(info.value).startswith(f"{path}: ")
    assert expected in str(info.value), str(info.value)
    assert "\n" not in str(info.value)


def test_ladder_component_on_a_tree_named(tmp_path):
    """A ladder spring named for a tree formation: the error says which formation and why."""
    path = _file(tmp_path, "/f1/fracmon_demo:\n  ros__parameters: {damage: ['spring:1=0.1']}\n")
    with pytest.raises(ConfigurationError, match=r"/f1/fracmon_demo: damage spring:1=0.1 on "
                                                 r"the 7-layer tree, k = 2, b = 1: "):
        plan_formations(path, 1)


@pytest.mark.parametrize("count", [0, -1, 1.5, True, "2"])
def test_bad_count_refused(count):
    with pytest.raises(ConfigurationError, match="positive integer"):
        plan_formations(FLEET, count)


def _one_line_error(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and not captured.out, captured
    return lines[0]


@pytest.mark.parametrize("value", ["0", "-3", "two", "1.5"])
def test_cli_bad_formation_count_is_one_line(capsys, tmp_path, value):
    line = _one_line_error(capsys, ["demo", f"--formations={value}", "--out", str(tmp_path)])
    assert line == (f"fracmon demo: error: --formations {value}: expected a whole number of "
                    "formations ≥ 1")
    assert not any(tmp_path.iterdir())


def test_cli_unknown_component_is_one_line_before_any_process(capsys, tmp_path):
    path = _file(tmp_path, "/f1/network_sim:\n  ros__parameters: {seed: 5}\n"
                           "/f2/fracmon_demo:\n  ros__parameters: {damage: ['damper:8:1=0.5']}\n")
    out = tmp_path / "runs"
    line = _one_line_error(capsys, ["demo", "--formations", "3", "--params-file", str(path),
                                    "--out", str(out)])
    assert line.startswith(f"fracmon demo: error: {path}: /f2/fracmon_demo: damage "
                           "damper:8:1=0.5 on the 7-layer tree")
    assert not out.exists()


def test_cli_formations_exclude_scenario_and_damage(capsys, tmp_path):
    line = _one_line_error(capsys, ["demo", "--formations", "2", "--scenario", "no_damage",
                                    "--out", str(tmp_path)])
    assert "no --scenario or --damage" in line
    line = _one_line_error(capsys, ["demo", "--formations", "2", "--damage", "spring:1:1=0.1",
                                    "--out", str(tmp_path)])
    assert "no --scenario or --damage" in line


def test_cli_attach_takes_no_rate_and_no_walker(capsys, tmp_path):
    line = _one_line_error(capsys, ["demo", "--formations", "2", "--attach",
                                    "--real-time-factor", "50", "--out", str(tmp_path)])
    assert line == ("fracmon demo: error: --attach starts no node: the running ones keep their "
                    "real_time_factor")
    line = _one_line_error(capsys, ["demo", "--scenario", "walker", "--attach", "--out",
                                    str(tmp_path)])
    assert "--attach" in line and "walker" in line



def test_localhost_discovery_warning_beyond_what_it_finds():
    from fracmon_ros.commands.demos.demo import LOCALHOST_PARTICIPANTS, discovery_warning

    assert discovery_warning(LOCALHOST_PARTICIPANTS, "LOCALHOST") is None
    assert discovery_warning(LOCALHOST_PARTICIPANTS + 1, "SUBNET") is None
    line = discovery_warning(36, "LOCALHOST")
    assert line.startswith("36 ROS processes with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST")
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET" in line
