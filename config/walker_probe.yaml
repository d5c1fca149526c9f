# The walker's PD^q controller probed alone, so that the identifier recovers its order q online
# (docs/science.md#controller-probe), under the namespace /walker_probe:
#
#   walker_sim --ros-args --params-file config/walker_probe.yaml -r __ns:=/walker_probe
#   identifier --ros-args --params-file config/walker_probe.yaml -r __ns:=/walker_probe
#
# walker_sim (mode controller_probe; no walker is simulated): a Schroeder multisine on the
# constraint error h, 11 lines log-spaced over s0*10^-0.5 ... s0*10^0.5 = 0.316 ... 3.16 rad/s
# (0.2804 ... 3.224 rad/s on the harmonics of the shortest period with distinct lines, 44.82 s =
# 4482 samples of 0.01 s), RMS 0.01 rad, published once on /walker_probe/excitation/plan
# (transient-local). /walker_probe/response carries blocks of 100 samples in sample time:
# displacement = h, force = y, the output of the controller's Pade realisation of D^q driven by
# h (response_force auto = derivative; unit rad/s^q), in periodic steady state.  The identifier
# then sees X/F = 1/R_n(jw) ~ s^-q, whose share-dominant order is q.
#
# Controller: PD^0.93, K_P = 400, K_D = 60, s^q by the THIRD-order Pade approximant about
# s0 = 1 rad/s: the identifier's dominant order is 56/60 = 0.933 (the grid point nearest q;
# mean 0.930, J 0.02).  With the
# walker's first-order approximant (config/walker.yaml: (1 + 39 s)/(39 + s)-like, q-like only
# near s0) it reports that approximant's own order over the band: dominant 0.967, mean 0.948
# for q = 0.93 (0.983 / 0.970 for q = 0.96) -- still within 0.05 of q.
#
# Identifier: order grid 0, 1/60, ..., 3/2 (the default 1/6 grid cannot resolve q to 0.05; the
# identifier checks a resolution against its default range 13/6, which 1/100 does not divide);
# no transient to discard (the probe starts on its periodic steady state); no hold correction
# (h and y are samples of continuous signals, nothing was held); no bootstrap (100 replicates
# on the fine grid take seconds per estimate); classification from the sign table and no
# localisation (there is no spring/damper network here: the /** network parameters of the other
# scenarios do not apply).  It learns a baseline from its first three estimates and would flag
# a change of the controller order (e.g. `ros2 param set /walker_probe/walker_sim q 0.8`).

/**/walker_sim:
  ros__parameters:
    mode: controller_probe
    q: 0.93
    kp: 400.0
    kd: 60.0
    pade_order: 3
    s0: 1.0
    probe_band_low: -0.5
    probe_band_high: 0.5
    probe_lines: 11
    probe_rms: 0.01
    response_force: auto
    sample_period: 0.01
    block_size: 100
    real_time_factor: 20.0
    duration: 0.0
    min_subscribers: 1

/**/identifier:
  ros__parameters:
    discard_periods: 0.0
    window_periods: 1
    hops: 4
    hold: "none"
    resolution: "1/60"
    max_order: "3/2"
    tie_ratio: 0.8
    baseline_estimates: 3
    dominant_threshold: 0.1
    mean_threshold: 0.05
    debounce: 2
    stale_timeout: 5.0
    classification: signs
    localize: false
    bootstrap_samples: 0
    auto_band: true
