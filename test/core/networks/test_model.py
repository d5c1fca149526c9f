"""One interface for the tree and the ladder (fracmon_ros.core.networks.model)."""

import numpy as np
import pytest

from fracmon_ros.core.networks.ladder import LadderSpec, ladder_compliance, ladder_network
from fracmon_ros.core.networks.model import network_model, parse_network
from fracmon_ros.core.networks.tree import (
    TreeSpec,
    critical_components,
    tree_compliance,
    tree_network,
)

W = 10 ** np.linspace(-1, 1, 7)


def test_tree_model_matches_the_tree_functions():
    model = parse_network("tree", 4, 99, 2.0, 1.0, 0.1)
    assert (model.kind, model.name, model.input_address) == ("tree", "tree4", "1:1")
    assert model.spec == TreeSpec(4, 2.0, 1.0, 0.1)
    damaged = TreeSpec(4, 2.0, 1.0, 0.1, ("spring:1:1=0.5",))
    np.testing.assert_array_equal(model.compliance(W, ["spring:1:1=0.5"]),
                                  tree_compliance(damaged, W))
    assert model.network(["spring:1:1=0.5"]).n_nodes == tree_network(damaged).n_nodes
    assert model.critical() == set(critical_components(4))
    assert model.description == "4-layer tree, k = 2, b = 1"
    assert len(model.candidates()) == 2 * (2**4 - 1)


def test_ladder_model_and_damage_semantics():
    model = network_model(LadderSpec(5, 20.0, 1.0, damage=("damper:2=0.5",)))
    assert (model.kind, model.name, model.input_address) == ("ladder", "ladder5", "1")
    # None keeps the spec's damage, a sequence replaces it
    np.testing.assert_array_equal(model.compliance(W), ladder_compliance(model.spec, W))
    np.testing.assert_array_equal(model.compliance(W, ()),
                                  ladder_compliance(LadderSpec(5, 20.0, 1.0), W))
    assert model.network(()).n_nodes == ladder_network(LadderSpec(5, 20.0, 1.0)).n_nodes
    assert model.candidates(pairs=2) == ["spring:1", "damper:1", "spring:2", "damper:2"]
    assert model.critical() == set(model.candidates(5))
    assert model.description == "5-vehicle ladder, k = 20, b = 1"
    assert model.check_damage(["spring:5=0.5"]) is not None
    assert model.check_damage(["spring:4=0.5"]) is None


def test_bad_kinds_are_rejected():
    with pytest.raises(ValueError, match="network 'star'"):
        parse_network("star", 3, 3, 1.0, 1.0)
    with pytest.raises(ValueError, match="TreeSpec or LadderSpec"):
        network_model("tree7")  # type: ignore[arg-type]
