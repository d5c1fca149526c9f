# fracmon demo (default scenario tree_spring): the 7-layer coverage tree (eight generations of
# robots, 254 springs/dampers), k = 2 N/m, b = 1 N*s/m, massless, under the namespace /coverage.
#
#   sweep_excitation --ros-args --params-file config/demo.yaml -r __ns:=/coverage
#   network_sim      --ros-args --params-file config/demo.yaml -r __ns:=/coverage
#   identifier       --ros-args --params-file config/demo.yaml -r __ns:=/coverage
#
# Excitation: Schroeder multisine on the 25 harmonics nearest 10^-0.8 ... 10^1.6 rad/s (0.1 decade
# steps), the shortest period with distinct lines (89.42 s = 8942 samples of 0.01 s), amplitudes
# 1/|G| of the healthy tree (flat response), 1 N RMS; sample time runs 25x wall time (a period in
# 3.6 s: an estimate (0.3-0.7 s idle, 1-3 s when four demos share 2 cores) then takes well under a
# period, so a detection stays within 2 periods on a busy machine; at 100x it took 3.5 periods).
# Measurement noise 40 dB SNR on the displacement.  The identifier fits every quarter period a
# one-period window (after one period of transient) and learns the baseline from its first three
# estimates (healthy: dominant order 1/2), with bootstrap confidence intervals (40 replicates; alerts
# also come from the uncertainty-based shift test, and name the suspected components); `fracmon
# demo` then sets network_sim's `damage` to spring:1:1=0.1 (order -> 2/3, stiffness loss).

/**:
  ros__parameters:
    network: tree
    layers: 7
    k: 2.0
    b: 1.0
    masses: 0.0

/**/network_sim:
  ros__parameters:
    damage: ""
    noise_snr_db: 40.0
    seed: 1
    hold: foh

/**/sweep_excitation:
  ros__parameters:
    kind: multisine
    band_low: -0.8
    band_high: 1.6
    n_lines: 25
    sample_period: 0.01
    period: 0.0
    amplitudes: inverse_gain
    rms: 1.0
    block_size: 500
    real_time_factor: 25.0

/**/identifier:
  ros__parameters:
    discard_periods: 1.0
    window_periods: 1
    hops: 4
    hold: foh
    resolution: "1/6"
    max_order: "13/6"
    baseline_estimates: 3
    dominant_threshold: 0.1
    mean_threshold: 0.05
    debounce: 2
    stale_timeout: 5.0
    classification: model
    bootstrap_samples: 40
