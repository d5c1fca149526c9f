# fracmon demo --formations N: a fleet of formations /f1 … /fN, one params file for all.
#
#   fracmon demo --formations 4                      # the four formations below, one recorder
#   ros2 launch fracmon_ros fleet.launch.xml formations:=4
#   identifier --ros-args --params-file config/fleet.yaml -r __ns:=/f2     # one node by hand
#
# An ordinary ROS 2 params file: every node of every formation is started with it and takes
# what its entries give /fK/<node> (rcl's rules: /** is every node, /**/identifier every
# identifier, /f4/** every node of /f4; entries further down win).  The common settings come
# first - those of config/demo.yaml: the 7-layer coverage tree, k = 2 N/m, b = 1 N*s/m, the
# Schroeder multisine 10^-0.8 ... 10^1.6 rad/s, 40 dB noise - but at 15x real time, not the
# single demo's 25x - then what each formation changes.  Why 15x: an estimate of the tree costs
# ~0.085 s CPU, four per period, so at 25x twelve trees' identifiers need 1.1 cores; with 16
# formations on two cores they fell 30-60 windows behind and detected in up to 2.2 periods
# (load 1-8); at 15x 0.64-1.77 periods, the ladders 0.72-0.94, 107 s of wall time.
#
# Damage schedule: the /fK/fracmon_demo entry (the demo's node in that namespace, which applies
# it through /fK/network_sim's parameter service):
#   damage                damage specs to inject ([] or "": none)
#   inject_after_periods  excitation periods of sample time after the baseline (default 0: as
#                         soon as the identifier is within one period of the stream)
#   expect                what counts as ok: an alert kind (stiffness_loss, damping_loss, …),
#                         alert (any kind) or none (silence); default alert with damage, none
#                         without
#   watch_periods         with expect: none, periods of silence that make it ok (default 3)
#
# Formations beyond those listed here (/f1 … /f4) cycle through them: /f5 is /f1 again, /f6 is
# /f2, … (formation K takes formation J = (K-1) mod 4 + 1), its simulator's noise seed increased
# by K - J so that the copies are independent measurements.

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
    real_time_factor: 15.0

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

# /f1: the coverage tree, first spring at 10 % right after the baseline (order 1/2 -> 2/3)
/f1/fracmon_demo:
  ros__parameters:
    damage: ["spring:1:1=0.1"]
    expect: stiffness_loss

# /f2: the same tree left healthy - the false-alarm control
/f2/network_sim:
  ros__parameters:
    seed: 2
/f2/fracmon_demo:
  ros__parameters:
    damage: ""
    expect: none
    watch_periods: 3.0

# /f3: the tree, first damper at 10 % one period after the baseline (order 1/2 -> 1/3)
/f3/network_sim:
  ros__parameters:
    seed: 3
/f3/fracmon_demo:
  ros__parameters:
    damage: ["damper:1:1=0.1"]
    inject_after_periods: 1.0
    expect: damping_loss

# /f4: the driving ladder of config/ladder.yaml (1000 vehicles, k = 100 N/m, its own band),
# first spring at 10 % (order 1/2 -> 1/3: a stiffness loss).  At 150x real time, not the 1000x
# of ladder.yaml: an estimate of the ladder costs ~0.24 s CPU against a tree's ~0.085 s
# (median, one core), so at 150x (a 10.5 s period of wall time against the tree's 6.0 s) its
# identifier needs about the CPU of a tree's beside it; at 250x, with 16 formations on two
# cores, the ladders' identifiers fell 30-40 windows behind and detected in 2.1-3.4 periods
/f4/**:
  ros__parameters:
    network: ladder
    vehicles: 1000
    k: 100.0
/f4/sweep_excitation:
  ros__parameters:
    band_low: -2.4
    band_high: 0.6
    n_lines: 16
    sample_period: 0.1
    block_size: 2000
    real_time_factor: 150.0
/f4/identifier:
  ros__parameters:
    discard_periods: 3.0
/f4/fracmon_demo:
  ros__parameters:
    damage: ["spring:1=0.1"]
    expect: stiffness_loss
