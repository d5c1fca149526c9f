rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    fracmon.loss: '{"/coverage/damage_alert":{"before_start":0,"before_start_samples":0,"dds_lost":0,"lost":0,"lost_messages":0,"lost_samples":0,"received":2,"restarts":0,"undecodable":0},"/coverage/excitation/force":{"before_start":0,"before_start_samples":0,"dds_lost":0,"lost":0,"lost_messages":0,"lost_samples":0,"received":12,"restarts":0,"undecodable":0},"/coverage/excitation/plan":{"before_start":0,"before_start_samples":0,"dds_lost":0,"lost":0,"lost_messages":0,"lost_samples":0,"received":1,"restarts":0,"undecodable":0},"/coverage/order_estimate":{"before_start":0,"before_start_samples":0,"dds_lost":0,"lost":0,"lost_messages":0,"lost_samples":0,"received":10,"restarts":0,"undecodable":0},"/coverage/response":{"before_start":0,"before_start_samples":0,"dds_lost":0,"lost":0,"lost_messages":0,"lost_samples":0,"received":12,"restarts":0,"undecodable":0},"/diagnostics":{"before_start":0,"before_start_samples":0,"dds_lost":0,"lost":0,"lost_messages":0,"lost_samples":0,"received":77,"restarts":0,"undecodable":0},"/parameter_events":{"before_start":0,"before_start_samples":0,"dds_lost":0,"lost":0,"lost_messages":0,"lost_samples":0,"received":1,"restarts":0,"undecodable":0}}'
    fracmon.recorder: /coverage/recorder
  duration:
    nanoseconds: 20188420784
  files:
  - duration:
      nanoseconds: 20188420784
    message_count: 115
    path: coverage_small.mcap
    starting_time:
      nanoseconds_since_epoch: 1797586616461588005
  message_count: 115
  relative_file_paths:
  - coverage_small.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1797586616461588005
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 77
    topic_metadata:
      name: /diagnostics
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: diagnostic_msgs/msg/DiagnosticArray
      type_description_hash: 
        RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
  - message_count: 1
    topic_metadata:
      name: /parameter_events
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: rcl_interfaces/msg/ParameterEvent
      type_description_hash: 
        RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204
  - message_count: 2
    topic_metadata:
      name: /coverage/damage_alert
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: fracmon_msgs/msg/DamageAlert
      type_description_hash: 
        RIHS01_b664c13f4e2d84deec409e6d3aa9edea671135921848b48ddd1a67ca89a9cbab
  - message_count: 10
    topic_metadata:
      name: /coverage/order_estimate
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: fracmon_msgs/msg/OrderEstimate
      type_description_hash: 
        RIHS01_0ed379d4bdf2fcf8455923737cd94c5730fd68df761cc7d55a9642222d2f9541
  - message_count: 12
    topic_metadata:
      name: /coverage/excitation/force
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: fracmon_msgs/msg/SampleBlock
      type_description_hash: 
        RIHS01_2922d3944f84b1f750dcf3eadf0bc3ff3c60abc66b0720a35ba224823158828c
  - message_count: 12
    topic_metadata:
      name: /coverage/response
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: fracmon_msgs/msg/SampleBlock
      type_description_hash: 
        RIHS01_2922d3944f84b1f750dcf3eadf0bc3ff3c60abc66b0720a35ba224823158828c
  - message_count: 1
    topic_metadata:
      name: /coverage/excitation/plan
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: fracmon_msgs/msg/ExcitationPlan
      type_description_hash: 
        RIHS01_7e974c8dc8fe4ca8ade237c3ccee7a92a415ad19bcd5a9efdc39b46a5a7bfb08
  version: 9
