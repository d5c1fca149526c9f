"""``fracmon identify --frf FILE`` / ``--bag PATH`` and ``fracmon bode --frf``: the fit of
measured data, from a CSV file or from a recorded bag's response blocks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fracmon_ros.cli import main
from fracmon_ros.core.identification.frf_fit import identify_frf
from fracmon_ros.core.networks.model import parse_network

BAG = Path(__file__).resolve().parents[2] / "data" / "coverage_small"
BAG_PARAMS = BAG.with_suffix(".yaml")


def write_csv(path: Path, w: np.ndarray, g: np.ndarray, header: str = "omega,real,imag",
              preamble: str = "") -> Path:
    """``w``, ``g`` as CSV rows; ``repr`` floats read back to the same bits."""
    rows = "".join(f"{float(wi)!r},{float(gi.real)!r},{float(gi.imag)!r}\n"
                   for wi, gi in zip(w, g, strict=True))
    path.write_text(f"{preamble}{header}\n{rows}", encoding="utf-8")
    return path


def identify_json(capsys, *args: str) -> dict:
    assert main(["identify", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def one_error_line(capsys, *args: str) -> str:
    assert main(list(args)) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and captured.out == "", captured.err
    return lines[0]


def half_order(w: np.ndarray) -> np.ndarray:
    """Exact ``1/(s^0.5 + 1)`` at ``s = jω``."""
    return 1.0 / ((1j * w) ** 0.5 + 1.0)


def test_exact_half_order_data_is_recovered(tmp_path, capsys):
    w = np.logspace(-0.8, 1.6, 25)
    out = identify_json(capsys, "--frf", str(write_csv(tmp_path / "h.csv", w, half_order(w))))
    assert out["J"] < 1e-6
    assert out["orders"] == pytest.approx([0.0, 0.5])
    assert out["network"] == str(tmp_path / "h.csv")
    # the command fits exactly what the core function fits on the same arrays
    fit = identify_frf(w, half_order(w))
    assert {k: v for k, v in out.items() if k != "network"} == fit.as_dict() | {
        "structure": fit.extra["structure"], "down_weighted": fit.extra["down_weighted"]}


def test_tree_csv_matches_network_fit(tmp_path, capsys):
    """The exact tree compliance as a CSV file gives today's ``--network tree`` fit (same J,
    orders and every other JSON field)."""
    args = ["--damage", "spring:1:1=0.1", "--band", "-0.8", "1.6", "--step", "0.1"]
    net = identify_json(capsys, *args)
    w = np.asarray(net["frequencies"])
    tree = parse_network("tree", 7, 1000, 2.0, 1.0, 0.0, ["spring:1:1=0.1"])
    csv = write_csv(tmp_path / "tree.csv", w, tree.compliance(w))
    # the network's structure (constant numerator) given: --frf alone chooses its own
    data = identify_json(capsys, "--frf", str(csv), "--numerator-orders", "0")
    assert data.keys() == net.keys()
    assert data["J"] == net["J"] and data["orders"] == net["orders"]
    assert data["dominant_orders"] == net["dominant_orders"] == [2 / 3]
    assert {k: v for k, v in data.items() if k != "network"} == \
        {k: v for k, v in net.items() if k != "network"}


def test_comments_blank_lines_column_order_and_row_order(tmp_path, capsys):
    w = np.logspace(-0.8, 1.6, 25)
    g = half_order(w)
    plain = identify_json(capsys, "--frf", str(write_csv(tmp_path / "a.csv", w, g)))
    rows = [f"{float(g[i].imag)!r}, {float(w[i])!r} ,{float(g[i].real)!r}"
            for i in range(w.size)][::-1]
    text = "# shaker test, X/F in m/N\n\n  # another comment\nIMAG,omega,Real\n" + \
        "\n\n".join(rows) + "\n# end\n"
    (tmp_path / "b.csv").write_text(text, encoding="utf-8")
    other = identify_json(capsys, "--frf", str(tmp_path / "b.csv"))
    assert other["J"] == plain["J"] and other["orders"] == plain["orders"]
    assert other["coefficients"] == plain["coefficients"]


def test_identify_frf_table_and_options(tmp_path, capsys):
    w = np.logspace(-0.8, 1.6, 25)
    csv = write_csv(tmp_path / "h.csv", w, half_order(w))
    assert main(["identify", "--frf", str(csv), "--resolution", "1/4", "--max-order", "2",
                 "--numerator-orders", "0,0.5"]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"data      {csv}\n")
    assert "25 frequencies" in text and "J " in text


def test_bode_frf_writes_png(tmp_path, capsys):
    w = np.logspace(-0.8, 1.6, 25)
    out = tmp_path / "bode.png"
    csv = write_csv(tmp_path / "h.csv", w, half_order(w))
    assert main(["bode", "--frf", str(csv), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert capsys.readouterr().out.strip() == f"wrote {out}"


GOOD = ["0.1,1.0,-0.5", "0.2,0.9,-0.5", "0.3,0.8,-0.5"]


@pytest.mark.parametrize("lines, line, message", [
    (["omega,real", *GOOD], 1, "missing column(s) imag"),
    (["# c", "omega,re,imag", *GOOD], 2, "missing column(s) real"),
    (["omega,real,imag,extra", *GOOD], 1, "unexpected column(s) extra"),
    (["omega,real,imag", GOOD[0], "0.2,nan,-0.5"], 3, "real is nan; every value must be finite"),
    (["omega,real,imag", "inf,1,1"], 2, "omega is inf"),
    (["omega,real,imag", GOOD[0], "", "0,1,1"], 4, "omega 0 must be positive"),
    (["omega,real,imag", "-1,1,1"], 2, "omega -1 must be positive"),
    (["omega,real,imag", GOOD[0], GOOD[1], "0.1,2,2"], 4, "omega 0.1 already on line 2"),
    (["omega,real,imag", "0.1,1"], 2, "2 values, expected 3"),
    (["omega,real,imag", "0.1,one,1"], 2, "real 'one' is not a number"),
    (["omega,real,imag", "0.1,0,0"], 2, "response 0 at omega 0.1"),
    (["# only a comment"], 1, "no header line 'omega,real,imag'"),
    (["omega,real,imag", *GOOD, "# end"], 5,
     "end of file after 3 frequencies, which give 6 real equations for 15 coefficients"),
])
def test_bad_file_is_one_line_naming_file_and_line(tmp_path, capsys, lines, line, message):
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    text = one_error_line(capsys, "identify", "--frf", str(path))
    assert text.startswith(f"fracmon identify: error: {path}:{line}: ") and message in text, text


@pytest.mark.parametrize("args, message", [
    (["--frf", "/nonexistent/x.csv"], "--frf /nonexistent/x.csv: cannot read"),
    (["--frf", "F", "--layers", "5"], "--layers applies to --network"),
    (["--frf", "F", "--band", "-1", "1"], "--band applies to --network"),
    (["--frf", "F", "--window", "2"], "apply to --bag"),
    (["--bag", str(BAG), "--window", "10"], "the bag has 10 complete windows"),
    (["--bag", str(BAG), "--window-end", "60"], "--window-end 60: no window ends there"),
    (["--bag", str(BAG), "--namespace", "/driving"], "no /driving/response topic"),
    (["--bag", "/nonexistent"], "no such file or directory"),
])
def test_option_errors_are_one_line(tmp_path, capsys, args, message):
    w = np.logspace(-0.8, 1.6, 25)
    csv = str(write_csv(tmp_path / "h.csv", w, half_order(w)))
    args = [csv if a == "F" else a for a in args]
    if "--bag" in args and "/nonexistent" not in args:
        args += ["--params-file", str(BAG_PARAMS)]
    assert message in one_error_line(capsys, "identify", *args)


def recorded_estimates() -> list:
    """The ``order_estimate`` messages the identifier published while the bag was recorded."""
    from fracmon_msgs.msg import OrderEstimate
    from rclpy.serialization import deserialize_message

    from fracmon_ros.bagio import BagReader

    with BagReader(BAG) as reader:
        return [deserialize_message(data, OrderEstimate)
                for _t, _ns, data in reader.messages({"/coverage/order_estimate"})]


def test_bag_refits_the_recorded_estimates(capsys):
    """The last complete window (the default), a window by its sample time and one by number,
    fitted offline with the identifier's settings of the recording (its params file), give the
    estimates it published: the same dominant orders, and J within 1e-9 relative (SLSQP stops
    at ftol = 1e-13 on a flat bottom of J; the replay test measures 3e-11 across arithmetic)."""
    recorded = recorded_estimates()
    assert len(recorded) == 10
    base = ["--bag", str(BAG), "--params-file", str(BAG_PARAMS)]
    last = identify_json(capsys, *base)
    stamp = recorded[5].header.stamp
    by_time = identify_json(capsys, *base, "--window-end", f"{stamp.sec + stamp.nanosec * 1e-9}")
    by_number = identify_json(capsys, *base, "--window", "2")
    for out, msg in ((last, recorded[-1]), (by_time, recorded[5]), (by_number, recorded[2])):
        assert out["J"] == pytest.approx(msg.cost_j, rel=1e-9)
        assert out["dominant_order"] == msg.dominant_order
        assert out["dominant_orders"] == list(msg.dominant_orders)
        assert out["frequencies"] == pytest.approx(list(msg.frequencies), rel=1e-13)
    assert last["dominant_order"] == pytest.approx(2 / 3)  # after spring:1:1=0.1
    assert recorded[5].dominant_order == pytest.approx(2 / 3)
    assert by_number["dominant_order"] == 0.5  # healthy
    assert "window 9 of 10 (samples 2172…2961, sample time 148.05 s)" in last["network"]


def test_bag_refit_with_other_settings(capsys):
    """``--resolution`` and ``--max-order`` override the identifier's grid."""
    out = identify_json(capsys, "--bag", str(BAG), "--params-file", str(BAG_PARAMS),
                        "--resolution", "1/3", "--max-order", "2")
    assert out["grid"] == pytest.approx([i / 3 for i in range(7)])


def test_bag_with_several_formations(tmp_path, capsys):
    """A bag of three formations (/a and /b: the committed bag's plan and response blocks, /c:
    its response blocks only) needs --namespace; /a gives the committed bag's last estimate
    and /c, with no plan, no window."""
    from fracmon_ros.bagio import BagReader, BagWriter, TypeDefinitions

    types = TypeDefinitions()
    bag = BagWriter(tmp_path / "three")
    bag.open()
    with BagReader(BAG) as reader:
        by_name = {t.name: t for t in reader.topics}
        sources = {"/coverage/excitation/plan": ("/a", "/b"),
                   "/coverage/response": ("/a", "/b", "/c")}
        topics = {}
        for source, namespaces in sources.items():
            kind = by_name[source].typename
            for ns in namespaces:
                name = ns + source.removeprefix("/coverage")
                topics[name] = bag.add_topic(name, types.definition(kind), typename=kind,
                                             offered_qos=list(by_name[source].qos))
        for topic, log_ns, data in reader.messages(set(sources)):
            for ns in sources[topic.name]:
                bag.write(topics[ns + topic.name.removeprefix("/coverage")], log_ns, data)
    bag.close()
    path = str(tmp_path / "three")
    assert "3 formations (/a, /b, /c); choose one with --namespace" in \
        one_error_line(capsys, "identify", "--bag", path)
    out = identify_json(capsys, "--bag", path, "--namespace", "a", "--params-file",
                        str(BAG_PARAMS))
    assert out["J"] == pytest.approx(recorded_estimates()[-1].cost_j, rel=1e-9)
    assert "no complete window in /c/response (no /c/excitation/plan message)" in \
        one_error_line(capsys, "identify", "--bag", path, "--namespace", "/c")
