"""Figures of the walker study, after dissertation ch. 6.

* :func:`plot_h_traces` — constraint error ``h(t)`` for selected q (and PD);
* :func:`plot_int_abs_h_vs_q` — ``∫|h| dt`` over PD's window against q;
* :func:`plot_torque_comparison` — hip torque ``u(t)``: PD vs the reduced-gain PD^q;
* :func:`write_walker_study_figures` — all three next to the study's tables.

Each takes the dict from :func:`~fracmon_ros.core.walker.study.run_walker_study`, re-simulates
the runs it shows from ``result["settings"]`` and writes a PNG, returning its path.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from fracmon_ros.core.errors import InputDataError
from fracmon_ros.core.walker.dynamics import WalkerParams
from fracmon_ros.core.walker.simulate import WalkerRun
from fracmon_ros.core.walker.study import study_run

from . import plt, save

__all__ = ["plot_h_traces", "plot_int_abs_h_vs_q", "plot_torque_comparison",
           "write_walker_study_figures"]


def _settings(result: dict[str, object]) -> dict[str, object]:
    s = result.get("settings")
    if not isinstance(s, dict):
        raise InputDataError("result has no 'settings' dict; pass the output of run_walker_study")
    return s


def _rerun(
    result: dict[str, object], q: float | None, kp: float, kd: float, dt: float = 0.002
) -> WalkerRun:
    s = _settings(result)
    return study_run(
        q,
        kp,
        kd,
        t_final=float(s["t_window"]),
        pade_order=int(s["pade_order"]),
        s0=float(s["s0"]),
        init=s["init"],
        reset=s["reset"],
        state0=tuple(s["state0"]),
        params=WalkerParams(slope=float(s["slope"])),
        method=str(s["method"]),
        rtol=float(s["rtol"]),
        record_dt=dt,
    )  # type: ignore[arg-type]


def plot_h_traces(
    result: dict[str, object], path: str | Path, q_select: Sequence[float] | None = None
) -> Path:
    """``h(t)`` over PD's window for PD and selected q (default: 0.93, best q, 0.99 if swept)."""
    s = _settings(result)
    kp, kd = float(s["kp"]), float(s["kd"])
    if q_select is None:
        avail = {round(float(r["q"]), 10) for r in result["rows"]}  # type: ignore[attr-defined]
        q_select = sorted(
            {q for q in (0.93, float(result["best_q"]), 0.99) if q in avail and q != 1.0}
        )
    fig, ax = plt.subplots(figsize=(7.0, 3.8))
    pd_run = _rerun(result, None, kp, kd)
    assert pd_run.samples is not None
    ax.plot(pd_run.samples["t"], pd_run.samples["h"], "k-", lw=1.4, label="PD")
    for q in q_select:
        run = _rerun(result, float(q), kp, kd)
        assert run.samples is not None
        tag = "" if run.status == "ok" else f" ({run.status})"
        ax.plot(run.samples["t"], run.samples["h"], lw=1.0, label=f"PD$^{{{q:g}}}${tag}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("h = θ1 − z(θ2) [rad]")
    ax.set_title(f"Constraint error, disturbance case (K_P = {kp:g}, K_D = {kd:g})")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path)


def plot_int_abs_h_vs_q(result: dict[str, object], path: str | Path) -> Path:
    """``∫|h| dt`` over PD's window against q; failed runs marked ×, PD as a dashed line."""
    rows = result["rows"]
    assert isinstance(rows, list)
    pd = result["pd"]
    assert isinstance(pd, dict)
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    ok = [r for r in rows if r["status"] == "ok"]
    bad = [r for r in rows if r["status"] != "ok"]
    ax.plot(
        [r["q"] for r in ok], [r["int_abs_h"] for r in ok], "o-", label="over PD's ten-step time"
    )
    own = [r for r in ok if r["own_status"] == "ok"]
    ax.plot(
        [r["q"] for r in own],
        [r["own_int_abs_h"] for r in own],
        "s--",
        ms=4,
        label="over own ten steps",
    )
    ax.axhline(float(pd["int_abs_h"]), color="k", ls=":", label="PD")
    ax.set_ylim(bottom=0.0)
    if bad:
        ax.plot(
            [r["q"] for r in bad],
            [0.0] * len(bad),
            "rx",
            ms=9,
            mew=2,
            clip_on=False,
            label="failed",
        )
    ax.set_xlabel("q")
    ax.set_ylabel("∫|h| dt [rad·s]")
    ax.set_title(
        f"best q = {float(result['best_q']):.2f}, {float(result['improvement']):.0%} less than PD"
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path)


def plot_torque_comparison(result: dict[str, object], path: str | Path) -> Path:
    """Hip torque ``u(t)``: PD vs PD^q at best q, reduced gains (full gains if none found)."""
    s = _settings(result)
    kp, kd = float(s["kp"]), float(s["kd"])
    rg = result["reduced_gain"]
    assert isinstance(rg, dict)
    q = float(result["best_q"])
    if rg.get("found"):
        kq, dq = float(rg["kp"]), float(rg["kd"])
    else:
        kq, dq = kp, kd
    pd_run = _rerun(result, None, kp, kd, dt=0.0005)
    fr_run = _rerun(result, q, kq, dq, dt=0.0005)
    assert pd_run.samples is not None and fr_run.samples is not None
    fig, ax = plt.subplots(figsize=(7.0, 3.8))
    ax.plot(
        pd_run.samples["t"],
        pd_run.samples["u"],
        "k-",
        lw=1.2,
        label=f"PD ({kp:g}, {kd:g}): ∫|u| = {pd_run.int_abs_u:.2f}",
    )
    ax.plot(
        fr_run.samples["t"],
        fr_run.samples["u"],
        lw=1.0,
        label=f"PD$^{{{q:g}}}$ ({kq:.0f}, {dq:.1f}): ∫|u| = {fr_run.int_abs_u:.2f}",
    )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("hip torque u [N·m]")
    ax.set_title("Hip torque, disturbance case")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path)


def write_walker_study_figures(result: dict[str, object], out_dir: str | Path) -> dict[str, Path]:
    """The three figures in ``out_dir`` (``walker_h_traces.png``, ``walker_int_abs_h_vs_q.png``,
    ``walker_torque.png``), by name."""
    out = Path(out_dir)
    return {"h_traces": plot_h_traces(result, out / "walker_h_traces.png"),
            "int_abs_h_vs_q": plot_int_abs_h_vs_q(result, out / "walker_int_abs_h_vs_q.png"),
            "torque": plot_torque_comparison(result, out / "walker_torque.png")}
