"""The XML launch files in ``launch/``, checked without ``launch`` (not on PyPI): each parses,
every argument has a default, every node's package and executable exist where launch_ros looks
(``<prefix>/lib/<pkg>/<exec>`` of a package in the ament index), and every params file and
included launch file they name exists in the install prefix, for every combination of their
boolean arguments.

Substitutions are evaluated as launch does for the ones these files use: ``$(var NAME)``,
``$(find-pkg-share PKG)`` and ``$(eval EXPR)``."""

from __future__ import annotations

import itertools
import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LAUNCH_FILES = sorted((REPO / "launch").glob("*.launch.xml"))
PREFIX = Path(sys.prefix)
INDEX = PREFIX / "share" / "ament_index" / "resource_index" / "packages"


def _share(package: str) -> Path:
    assert (INDEX / package).is_file(), f"package {package} is not in the ament index of {PREFIX}"
    return PREFIX / "share" / package


def _split_args(text: str) -> list[str]:
    """The arguments of one substitution: whitespace-separated, single-quoted ones with ``\\'``
    escapes, nested ``$(...)`` kept whole."""
    args: list[str] = []
    i, n = 0, len(text)
    while i < n:
        if text[i].isspace():
            i += 1
            continue
        if text[i] == "'":
            j, out = i + 1, []
            while text[j] != "'":
                if text[j] == "\\" and text[j + 1] == "'":
                    out.append("'")
                    j += 2
                else:
                    out.append(text[j])
                    j += 1
            args.append("".join(out))
            i = j + 1
            continue
        j, depth = i, 0
        while j < n and (depth or not text[j].isspace()):
            if text.startswith("$(", j):
                depth += 1
                j += 1
            elif text[j] == ")" and depth:
                depth -= 1
            j += 1
        args.append(text[i:j])
        i = j
    return args


def substitute(text: str, values: dict[str, str]) -> str:
    """``text`` with its substitutions performed."""
    out, i = [], 0
    while (start := text.find("$(", i)) >= 0:
        out.append(text[i:start])
        depth, j, quoted = 1, start + 2, False
        while depth:
            c = text[j]
            if c == "\\" and quoted:
                j += 2
                continue
            if c == "'":
                quoted = not quoted
            elif not quoted and text.startswith("$(", j):
                depth += 1
                j += 1
            elif not quoted and c == ")":
                depth -= 1
            j += 1
        name, _, rest = text[start + 2:j - 1].partition(" ")
        args = [substitute(a, values) for a in _split_args(rest)]
        if name == "var":
            assert args[0] in values, f"$(var {args[0]}) names no declared argument"
            out.append(values[args[0]])
        elif name == "find-pkg-share":
            out.append(str(_share(args[0])))
        elif name == "eval":
            out.append(str(eval(args[0], {}, {})))  # noqa: S307 - as launch's PythonExpression
        else:
            raise AssertionError(f"substitution $({name} ...) not handled by this test")
        i = j
    out.append(text[i:])
    return "".join(out)


def _arguments(root: ET.Element) -> dict[str, str]:
    """Declared argument → its default (every argument must have one)."""
    args = {}
    for arg in root.findall("arg"):
        assert "default" in arg.attrib, f"argument {arg.get('name')} has no default"
        args[arg.get("name")] = arg.get("default")
    return args


def _evaluate(root: ET.Element, given: dict[str, str]) -> dict[str, str]:
    """Argument and ``let`` values, in the order launch evaluates them."""
    values: dict[str, str] = {}
    for element in root.iter():
        if element.tag == "arg" and element in list(root):
            name = element.get("name")
            values[name] = given[name] if name in given else substitute(element.get("default"),
                                                                        values)
        elif element.tag == "let":
            values[element.get("name")] = substitute(element.get("value"), values)
    return values


def _boolean_choices(root: ET.Element) -> list[dict[str, str]]:
    """Every combination of the boolean arguments' values."""
    flags = [a.get("name") for a in root.findall("arg") if a.get("default") in ("true", "false")]
    return [dict(zip(flags, combo, strict=True))
            for combo in itertools.product(("true", "false"), repeat=len(flags))]


def check_launch_file(path: Path, given: dict[str, str]) -> None:
    root = ET.parse(path).getroot()
    assert root.tag == "launch"
    declared = _arguments(root)
    for combo in _boolean_choices(root):
        values = _evaluate(root, {**combo, **given})
        for node in root.iter("node"):
            package, executable = node.get("pkg"), node.get("exec")
            exe = _share(package).parent.parent / "lib" / package / executable
            assert exe.is_file() and os.access(exe, os.X_OK), f"{path.name}: no {exe}"
            for param in node.findall("param"):
                if "from" in param.attrib:
                    params_file = Path(substitute(param.get("from"), values))
                    assert params_file.is_file(), f"{path.name} ({combo}): no {params_file}"
                else:
                    substitute(param.get("value"), values)
            if "if" in node.attrib:
                assert substitute(node.get("if"), values) in ("true", "false")
        for include in root.iter("include"):
            if "if" in include.attrib:
                assert substitute(include.get("if"), values) in ("true", "false")
            target = Path(substitute(include.get("file"), values))
            assert target.is_file(), f"{path.name}: included {target} missing"
            inner = _arguments(ET.parse(target).getroot())
            passed = {a.get("name"): substitute(a.get("value"), values)
                      for a in include.findall("arg")}
            assert set(passed) <= set(inner), f"{path.name}: {set(passed) - set(inner)} " \
                                              f"not arguments of {target.name}"
            check_launch_file(target, passed)
    assert set(given) <= set(declared), f"{path.name}: {set(given) - set(declared)} undeclared"


def test_launch_files_exist():
    names = {p.name for p in LAUNCH_FILES}
    assert {"formation.launch.xml", "formations.launch.xml", "fleet.launch.xml",
            "walker.launch.xml", "replay.launch.xml"} <= names


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_file_names_what_is_installed(path: Path):
    check_launch_file(path, {})
    installed = _share("fracmon_ros") / "launch" / path.name
    assert installed.is_file(), f"{path.name} is not installed in {installed.parent}"


def test_formation_arguments():
    """One formation: namespace, params file and scenario are arguments; the scenario selects
    the installed params file."""
    root = ET.parse(REPO / "launch" / "formation.launch.xml").getroot()
    args = _arguments(root)
    assert {"namespace", "params_file", "scenario"} <= set(args)
    values = _evaluate(root, {"scenario": "ladder"})
    assert Path(values["params_file"]) == _share("fracmon_ros") / "config" / "ladder.yaml"
    assert _evaluate(root, {"record": "true"})["listeners"] == "2"
    assert _evaluate(root, {})["listeners"] == "1"


def test_substitution_quoting():
    assert substitute("$(eval '\\'a\\' if \\'$(var x)\\' == \\'1\\' else \\'b\\'')",
                      {"x": "1"}) == "a"
    assert substitute("pre/$(var x)/post", {"x": "v"}) == "pre/v/post"


@pytest.mark.parametrize("count", [1, 2, 4, 8])
def test_fleet_starts_the_formations_asked_for(count: int):
    """``formations:=N hosts:=0`` starts /f1 … /fN, a process per node, each with the fleet
    params file, and one recorder that every formation's excitation waits for."""
    root = ET.parse(REPO / "launch" / "fleet.launch.xml").getroot()
    values = _evaluate(root, {"formations": str(count), "hosts": "0"})
    assert Path(values["params_file"]) == _share("fracmon_ros") / "config" / "fleet.yaml"
    started = []
    for include in root.iter("include"):
        if substitute(include.get("if"), values) == "true":
            passed = {a.get("name"): substitute(a.get("value"), values)
                      for a in include.findall("arg")}
            assert passed["params_file"] == values["params_file"]
            assert passed["record"] == "true" and passed["start_recorder"] == "false"
            started.append(passed["namespace"])
    assert started == [f"/f{k}" for k in range(1, count + 1)]
    assert _started_nodes(root, values) == ["recorder", "fleet_monitor"]


def _started_nodes(root: ET.Element, values: dict[str, str]) -> list[str]:
    return [n.get("exec") for n in root.iter("node")
            if "if" not in n.attrib or substitute(n.get("if"), values) == "true"]


@pytest.mark.parametrize("count, hosts", [(1, 2), (4, 2), (10, 4), (100, 2), (100, 8)])
def test_fleet_hosts_share_the_formations(count: int, hosts: int):
    """``formations:=N hosts:=K``: no node process of its own, K formation hosts (at most N),
    formation i on host 1 + (i-1) mod K, each host with the fleet params file and the
    excitations waiting for the recorder too; a host that dies is respawned."""
    root = ET.parse(REPO / "launch" / "fleet.launch.xml").getroot()
    values = _evaluate(root, {"formations": str(count), "hosts": str(hosts)})
    assert not [i for i in root.iter("include") if substitute(i.get("if"), values) == "true"]
    used = min(count, hosts)
    assert _started_nodes(root, values) == ["formation_host"] * used + [
        "recorder", "fleet_monitor"]
    seen = []
    for node in root.iter("node"):
        if node.get("exec") != "formation_host" or substitute(node.get("if"), values) != "true":
            continue
        k = int(node.get("name").removeprefix("host"))
        params = {p.get("name"): substitute(p.get("value"), values)
                  for p in node.findall("param") if "name" in p.attrib}
        mine = params["formations"].strip("[]").split(",")
        assert mine == [f"/f{i}" for i in range(1, count + 1) if (i - 1) % hosts == k - 1]
        seen += mine
        (from_file,) = [p.get("from") for p in node.findall("param") if "from" in p.attrib]
        assert Path(substitute(from_file, values)) == Path(values["params_file"])
        assert substitute(node.get("ros_args"), values) == (
            "-p min_subscribers:=2 -p min_response_subscribers:=2")
        assert substitute(node.get("respawn"), values) == "true"
    assert sorted(seen, key=lambda s: int(s[2:])) == [f"/f{i}" for i in range(1, count + 1)]
    # launch waits for a host's close budget (formation_host.close_budget) before SIGTERM
    from fracmon_ros.nodes.formation_host import CLOSE_PER_NODE

    per_host = -(-count // hosts) * 3
    assert float(values["sigterm_timeout"]) >= max(5.0, CLOSE_PER_NODE * per_host), values
