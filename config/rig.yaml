# Monitoring a real rig: a force/torque sensor and a displacement sensor, no simulator.
#
#   sensor_bridge --ros-args --params-file config/rig.yaml -r __ns:=/rig
#   identifier    --ros-args --params-file config/rig.yaml -r __ns:=/rig
#   (and, for a planned excitation, sweep_excitation with the same file driving the shaker)
#
# The rig publishes (relative to the namespace): `force` — geometry_msgs/WrenchStamped, the drive
# force in wrench.force.x (N); `displacement` — sensor_msgs/JointState with the joint `drive`
# (position, m). Both with header stamps of the same clock, at any rate above 1/sample_period.
# sensor_bridge resamples them onto the 0.01 s grid and publishes `response` blocks; the
# identifier estimates the order and alerts. With a shaker driven by noise (or operational
# forces) set the identifier's `excitation: unplanned` instead of running sweep_excitation.

/**:
  ros__parameters:
    network: tree          # the nominal model (signatures, localisation): tree or ladder
    layers: 7
    k: 2.0
    b: 1.0

/**/sensor_bridge:
  ros__parameters:
    force_topic: force
    force_component: force.x
    force_scale: 1.0        # sign and unit to N
    displacement_topic: displacement
    displacement_type: joint_state
    joint_name: drive
    displacement_scale: 1.0 # sign and unit to m
    sample_period: 0.01
    block_size: 500
    reorder_window: 0.05
    reliability: best_effort
    label: rig

/**/identifier:
  ros__parameters:
    excitation: planned     # or unplanned (H1 of whatever force arrives)
    hold: none              # measured force: no simulator hold to correct
    stale_timeout: 5.0
