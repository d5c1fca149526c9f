"""Params files of the child nodes (fracmon_ros.commands.demos.processes)."""

from fracmon_ros.commands.demos.processes import config_dir, node_params, write_overrides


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


RCL_CASE = """/f1/identifier:
  ros__parameters: {a: 1, c: 10}
/**:
  ros__parameters: {a: 0, b: 0, c: 0}
/**/identifier:
  ros__parameters: {a: 2, b: 2}
/f1/**:
  ros__parameters: {d: 5}
/*/identifier:
  ros__parameters: {e: 7}
/**/f1/identifier:
  ros__parameters: {f: 8}
f1/identifier:
  ros__parameters: {g: 9}
identifier:
  ros__parameters: {h: 10}
"""


def test_params_for_matches_rcl(tmp_path):
    """Wildcards, names without a leading slash and the file order (a later entry wins, even
    a wildcard over a full name) give what rcl gives the node itself."""
    import rclpy
    from rclpy.context import Context

    from fracmon_ros.commands.demos.processes import node_name_matches

    path = tmp_path / "p.yaml"
    path.write_text(RCL_CASE, encoding="utf-8")
    context = Context()
    rclpy.init(args=["--ros-args", "--params-file", str(path)], context=context)
    try:
        for namespace in ("/f1", "/", "/f2", "/f1/x"):
            node = rclpy.create_node("identifier", namespace=namespace, context=context,
                                     start_parameter_services=False, enable_rosout=False)
            try:
                rcl = {k: v.value for k, v in node._parameter_overrides.items()}
            finally:
                node.destroy_node()
            assert node_params(path, "identifier", namespace) == rcl, namespace
    finally:
        rclpy.shutdown(context=context)
    assert node_params(path, "identifier", "/f1") == {"a": 2, "b": 2, "c": 0, "d": 5, "e": 7,
                                                      "f": 8, "g": 9}
    assert node_name_matches("/**", "/a/b/c") and not node_name_matches("/*", "/a/b")


def test_new_run_dir_never_reuses_one(tmp_path):
    from fracmon_ros.commands.demos.processes import new_run_dir

    first, second = new_run_dir(tmp_path), new_run_dir(tmp_path)
    assert first != second and (first / "logs").is_dir() and (second / "logs").is_dir()
    assert first.parent == second.parent == tmp_path
