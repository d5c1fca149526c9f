"""Detection delay by kind of excitation: multisine, stepped sine, log chirp, unplanned noise.

One offline scenario per kind and damage (the monitor is the identifier node's code path): the
healthy 7-layer tree (k = 2, b = 1), 40 dB displacement noise, the baseline learned from the
first three estimates, then spring:1:1 or damper:1:1 at 10 % from a block boundary after it.
Reported side by side: whether the healthy estimates are all 1/2, false alarms before the
change, the alert's kind, the detection delay in sample seconds and in window lengths, and the
monitor's CPU time per estimate (no bootstrap: the fit, band and localisation only).
"""

from __future__ import annotations

# isort: off
import fracmon_ros.blas  # noqa: F401  (first: single-threaded BLAS before numpy)
# isort: on

import math

import numpy as np
from _common import write_results

from fracmon_ros.core.measurement.excitation import LogChirp, SteppedSine, design_multisine
from fracmon_ros.core.measurement.random_excitation import BandLimitedNoise
from fracmon_ros.core.networks.tree import TreeSpec, tree_compliance, tree_network
from fracmon_ros.core.online.monitor import MonitorConfig, OrderMonitor
from fracmon_ros.testing.scenario import run_scenario

TREE = TreeSpec(7, 2.0, 1.0)
DT = 0.01
BLOCK = 1000
BAND = (10 ** -0.8, 10 ** 1.6)


def _kinds():
    """(name, monitor, force, change index, window samples) per excitation kind."""
    cfg = dict(bootstrap_samples=0, auto_band=False, network_spec=TREE)
    lines25 = 10 ** (np.arange(25) / 10 - 0.8)
    lines13 = 10 ** (np.arange(13) / 5 - 0.8)
    multisine = design_multisine(lines25, DT, amplitudes="inverse_gain",
                                 gain=lambda w: tree_compliance(TREE, w))
    gain = np.abs(tree_compliance(TREE, lines13))
    stepped = SteppedSine(lines13, 0.05 / gain, np.full(13, 2.0), np.full(13, 2.0), DT)
    chirp = LogChirp(BAND[0], BAND[1], 400.0, 1.0, DT)
    n, sweep, period = multisine.samples_per_period, stepped.sweep_samples, \
        chirp.samples_per_period
    out = []
    m = OrderMonitor(MonitorConfig.of(**cfg))
    m.set_plan(multisine, 1)
    out.append(("multisine (25 lines, hops 4)", m, multisine, 4 * n, n))
    m = OrderMonitor(MonitorConfig.of(**cfg, discard_periods=0.0))
    m.set_plan(stepped, 1)
    out.append(("stepped sine (13 lines)", m, stepped, 4 * sweep, sweep))
    m = OrderMonitor(MonitorConfig.of(**cfg, chirp_bands_per_decade=5))
    m.set_plan(chirp, 1)
    out.append(("log chirp (400 s, 5 bands/decade)", m, chirp, 5 * period, period))
    m = OrderMonitor(MonitorConfig.of(**cfg, unplanned_band=BAND))
    m.set_unplanned(DT)
    noise = BandLimitedNoise(BAND[0], BAND[1], 1.0, DT, seed=2)
    out.append(("no plan: band-limited noise (H1)", m, noise, 130_000, m.source.window_samples))
    return out


def main() -> None:
    rows = []
    for damage, kind_name in (("spring:1:1=0.1", "stiffness_loss"),
                              ("damper:1:1=0.1", "damping_loss")):
        for name, monitor, signal, change, window in _kinds():
            change = (change // BLOCK) * BLOCK
            total = change + 3 * window + 2 * BLOCK
            res = run_scenario(monitor, signal.samples(0, total), DT, tree_network(TREE),
                               tree_network(TREE.with_damage([damage])), change, BLOCK,
                               snr_db=40.0, seed=5)
            healthy = res.before_change()
            alert = res.alerts[0] if res.alerts else None
            false_alarms = sum(1 for a in res.alerts if a.detection_sample_time < res.change_time)
            delay = res.first_alert_delay
            rows.append({
                "damage": damage, "excitation": name, "window_s": window * DT,
                "healthy_estimates": len(healthy),
                "healthy_all_half": all(abs(e.fit.dominant_order - 0.5) < 1e-9 for e in healthy),
                "false_alarms": false_alarms,
                "kind": alert.kind_name if alert else "none",
                "kind_ok": bool(alert and alert.kind_name == kind_name),
                "delay_s": delay, "delay_windows": delay / (window * DT),
                "confirmed_s": (alert.sample_time - res.change_time) if alert else math.nan,
                "cpu_per_estimate_s": res.monitor_seconds / max(1, len(res.estimates)),
            })
    write_results("excitation", {"rows": rows})
    print("| damage | excitation | window (s) | healthy estimates all 1/2 | false alarms | "
          "alert | seen after (sample s) | seen after (windows) | confirmed after (sample s) | "
          "CPU per estimate (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        delay = "—" if math.isnan(r["delay_s"]) else f"{r['delay_s']:.0f}"
        windows = "—" if math.isnan(r["delay_windows"]) else f"{r['delay_windows']:.2f}"
        print(f"| {r['damage']} | {r['excitation']} | {r['window_s']:.0f} | "
              f"{'yes' if r['healthy_all_half'] else 'NO'} ({r['healthy_estimates']}) | "
              f"{r['false_alarms']} | {r['kind']} | {delay} | {windows} | "
              f"{r['confirmed_s']:.0f} | {r['cpu_per_estimate_s']:.3f} |")
    print()
    print("Offline, the identifier's code path (`OrderMonitor`) on simulated blocks; 40 dB "
          "noise; no bootstrap. *Seen after*: from the change to the end of the first window "
          "beyond the thresholds (the alert's detection time); *confirmed after*: to the "
          "estimate that raised the alert (debounce 2). A window is the data one estimate "
          "uses: one period (estimates every quarter), one sweep, or the H1 window of 8 "
          "segments of 81.92 s (estimates every quarter window).")


if __name__ == "__main__":
    main()
