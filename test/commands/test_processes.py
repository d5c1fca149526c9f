"""Params files of the child nodes (fracmon_ros.commands.processes)."""

from fracmon_ros.commands.processes import config_dir, node_params, write_overrides


def test_node_params_merge_all_nodes_then_the_node(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("/**:\n  ros__parameters: {k: 2.0, b: 1.0}\n"
                    "/**/identifier:\n  ros__parameters: {k: 3.0, resolution: '1/6'}\n"
                    "network_sim:\n  ros__parameters: {b: 5.0}\n", encoding="utf-8")
    assert node_params(path, "identifier") == {"k": 3.0, "b": 1.0, "resolution": "1/6"}
    assert node_params(path, "network_sim") == {"k": 2.0, "b": 5.0}
    assert node_params(path, "walker_sim") == {"k": 2.0, "b": 1.0}


def test_overrides_read_back_per_node(tmp_path):
    path = write_overrides(tmp_path / "o.yaml", {"walker_sim": {"min_subscribers": 2},
                                                 "identifier": {"localize": True}})
    assert node_params(path, "walker_sim") == {"min_subscribers": 2}
    assert node_params(path, "identifier") == {"localize": True}


def test_shipped_walker_config_has_its_disturbance():
    params = node_params(config_dir() / "walker.yaml", "walker_sim")
    assert "disturbance_time" in params and "disturbance_size" in params
