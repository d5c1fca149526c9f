"""Networks: tree and ladder recursions against dense and sparse nodal solves, damage syntax."""

import numpy as np
import pytest

from fracmon_ros.core.networks.damage import parse_damage, parse_damages
from fracmon_ros.core.networks.ladder import (
    LadderSpec,
    ladder_compliance,
    ladder_compliance_recursive,
    ladder_network,
)
from fracmon_ros.core.networks.network import GROUND, Branch, Network
from fracmon_ros.core.networks.tree import (
    TreeSpec,
    critical_components,
    tree_compliance,
    tree_network,
)

W = np.logspace(-2, 2, 17)
REL = 1e-9  # the agreement target between methods


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


@pytest.mark.parametrize("damage", [
    (),
    ("spring:1:1=0.1",),
    ("damper:1:1=0.1",),
    ("damper:3:4=0.2", "spring:4:5=3", "damper:2:1=0"),
    ("spring:5:16=0.5", "spring:5:16=0.5"),  # repeats multiply: 0.25
])
def test_tree_recursion_matches_dense_and_sparse(damage):
    spec = TreeSpec(5, k=2.0, b=1.0, masses=[0.1, 0.0, 0.2, 0.0, 0.3], damage=damage)
    net = tree_network(spec)
    dense = net.compliance(W, method="dense")
    assert rel_err(tree_compliance(spec, W), dense) < REL
    assert rel_err(net.compliance(W, method="sparse"), dense) < REL


def test_tree_layout_and_counts():
    spec = TreeSpec(7)
    net = tree_network(spec)
    assert net.n_nodes == 127
    assert len(net.branches) == 254
    names = net.component_names()
    assert names[:2] == ["spring:1:1", "damper:1:1"]
    assert "damper:7:64" in names
    assert critical_components(3) == ["spring:1:1", "spring:2:1", "spring:3:1",
                                      "damper:1:1", "damper:2:2", "damper:3:4"]


def test_tree_massless_one_layer_and_limit():
    w = np.logspace(-1, 1, 5)
    g1 = tree_compliance(TreeSpec(1, 2.0, 1.0), w)
    np.testing.assert_allclose(g1, 1.0 / (2.0 + 1j * w), rtol=1e-14)
    # deep tree → (k b s)^(-1/2) in the middle of the band
    g = tree_compliance(TreeSpec(40, 2.0, 1.0), np.array([2.0]))
    np.testing.assert_allclose(g, (2.0 * 1.0 * 2.0j) ** -0.5, rtol=1e-3)


def test_tree_rigid_and_removed_components():
    w = np.array([0.3, 3.0])
    # removing the first damper leaves the spring in series with the upper subtree
    spec = TreeSpec(3, damage=("damper:1:1=0",))
    sub = tree_compliance(TreeSpec(2), w)
    np.testing.assert_allclose(tree_compliance(spec, w), 1 / 2.0 + sub, rtol=1e-12)
    # a rigid first spring joins the input to the upper child: G = 1/(Y_sub + series(bs, Y_sub))
    rigid = TreeSpec(3, damage=("spring:1:1=inf",))
    y_sub = 1 / sub
    expect = 1 / (y_sub + (1j * w) * y_sub / (1j * w + y_sub))
    np.testing.assert_allclose(tree_compliance(rigid, w), expect, rtol=1e-12)


@pytest.mark.parametrize("damage", [
    (),
    ("spring:1=0.1",),
    ("spring:10=0.2", "damper:10=5", "damper:30=0"),
])
def test_ladder_methods_agree(damage):
    spec = LadderSpec(30, k=100.0, b=1.0, masses=0.01, damage=damage)
    dense = ladder_network(spec).compliance(W, method="dense")
    assert rel_err(ladder_compliance(spec, W), dense) < REL
    assert rel_err(ladder_compliance_recursive(spec, W), dense) < REL
    assert rel_err(ladder_network(spec).compliance(W), dense) < REL


def test_ladder_long_runs_by_mobius_powers():
    spec = LadderSpec(5000, k=100.0, b=1.0, damage=("spring:2500=0.3",))
    w = np.logspace(-3, 0.6, 9)
    assert rel_err(ladder_compliance(spec, w), ladder_compliance_recursive(spec, w)) < 1e-11


def test_general_network_with_admittance_branch():
    # a fractional branch Y = s^0.5 between node 0 and ground, plus a spring to node 1
    net = Network(masses=np.array([0.0, 1.0]), branches=[
        Branch(0, GROUND, "admittance", admittance=lambda s: np.sqrt(s), name="frac"),
        Branch(0, 1, "spring", k=3.0),
        Branch(1, GROUND, "spring_damper", k=1.0, c=0.5),
    ])
    s = 1j * W
    y1 = s**2 + 1.0 + 0.5 * s
    expect = 1.0 / (np.sqrt(s) + 3.0 * y1 / (3.0 + y1))
    np.testing.assert_allclose(net.compliance(W), expect, rtol=1e-12)
    np.testing.assert_allclose(net.compliance(W, method="dense"), expect, rtol=1e-12)


@pytest.mark.parametrize("spec, message", [
    ("spring:9:1=0.1", "layer 9 is outside 1…7"),
    ("spring:3:5=0.1", "index 5 is outside 1…4"),
    ("spring:3=0.1", "spring:LAYER:INDEX"),
])
def test_tree_damage_errors_name_the_component(spec, message):
    with pytest.raises(ValueError, match=message):
        TreeSpec(7, damage=(spec,))


@pytest.mark.parametrize("spec, message", [
    ("spring:1000=0.1", "spring 1000 is outside 1…999"),
    ("damper:0=2", "damper 0 is outside 1…1000"),
])
def test_ladder_damage_errors_name_the_component(spec, message):
    with pytest.raises(ValueError, match=message):
        LadderSpec(1000, damage=(spec,))


@pytest.mark.parametrize("text, message", [
    ("mass:1=2", "unknown element"),
    ("spring:1:1", "expected ELEMENT:ADDRESS=FACTOR"),
    ("spring:a=2", "whole numbers"),
    ("spring:1=-1", "factor must be ≥ 0"),
    ("spring:1=x", "not a number"),
])
def test_damage_parse_errors(text, message):
    with pytest.raises(ValueError, match=message):
        parse_damage(text)


def test_damage_parsing_forms():
    d = parse_damage(" damper:25=5 ")
    assert (d.element, d.address, d.factor) == ("damper", (25,), 5.0)
    assert str(d) == "damper:25=5" and d.component == "damper:25"
    assert [str(x) for x in parse_damages("spring:1:1=0.1,damper:1:1=inf")] == \
        ["spring:1:1=0.1", "damper:1:1=inf"]
