# Params of the small committed bag test/data/coverage_small/ (made by make_coverage_small.py,
# replayed by test/test_replay_bag.py): the demo's 7-layer coverage tree (k = 2 N/m, b = 1 N*s/m,
# massless, namespace /coverage) under a reduced excitation, so the blocks are small:
#
# 13 lines (0.2 decade steps between 10^-0.8 and 10^1.6 rad/s), sample period 0.05 s, the
# shortest period with distinct lines (39.5 s = 790 samples), amplitudes 1/|G| of the healthy
# tree, 1 N RMS, blocks of 250 samples; sample time runs 10x wall time (an excitation period in
# 4 s of wall time, an estimate due every second: the identifier's fits keep up on 2 shared
# cores, so the bag holds the estimate of every window — make_coverage_small.py checks that).
# Measurement noise 40 dB SNR.  The identifier: one-period windows every quarter period after
# half a period of transient, baseline from the first three estimates (healthy: order 1/2),
# 30 bootstrap replicates per estimate (so the fits keep up and the bag stays small); the
# script then injects spring:1:1=0.1 (order -> 2/3, stiffness loss).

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
    n_lines: 13
    sample_period: 0.05
    period: 0.0
    amplitudes: inverse_gain
    rms: 1.0
    block_size: 250
    real_time_factor: 10.0

/**/identifier:
  ros__parameters:
    discard_periods: 0.5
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
    bootstrap_samples: 30
    # the automatic-band search spread over the first estimates (the node's default is 1 fit per
    # estimate; 2 here, so the band is found within this short bag)
    band_fits_per_estimate: 2
    # keep every window (this run records a complete bag; the node's default is 1 s)
    max_lag: 60.0
