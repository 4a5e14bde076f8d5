rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 30000000000
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 9008
  topics_with_message_count:
  - topic_metadata:
      name: /drill/state
      type: drill_msgs/msg/DrillState
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 2048\n  reliability: 1\n  durability:\
        \ 2\n  deadline: {sec: 2147483647, nsec: 4294967295}\n  lifespan: {sec: 2147483647,\
        \ nsec: 4294967295}\n  liveliness: 1\n  liveliness_lease_duration: {sec: 2147483647,\
        \ nsec: 4294967295}\n  avoid_ros_namespace_conventions: false\n"
      type_description_hash: RIHS01_13ff20be72f504a795a957fa24213699fbdb997a0fa985d511df3e98e439ab4d
    message_count: 3001
  - topic_metadata:
      name: /drill/torque_cmd
      type: drill_msgs/msg/TorqueCommand
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 2048\n  reliability: 1\n  durability:\
        \ 2\n  deadline: {sec: 2147483647, nsec: 4294967295}\n  lifespan: {sec: 2147483647,\
        \ nsec: 4294967295}\n  liveliness: 1\n  liveliness_lease_duration: {sec: 2147483647,\
        \ nsec: 4294967295}\n  avoid_ros_namespace_conventions: false\n"
      type_description_hash: RIHS01_12bab2d030a7974aa7b1514e424292dac19cadf69f690deb501fcc8f8368064a
    message_count: 3001
  - topic_metadata:
      name: /clock
      type: rosgraph_msgs/msg/Clock
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 2048\n  reliability: 1\n  durability:\
        \ 2\n  deadline: {sec: 2147483647, nsec: 4294967295}\n  lifespan: {sec: 2147483647,\
        \ nsec: 4294967295}\n  liveliness: 1\n  liveliness_lease_duration: {sec: 2147483647,\
        \ nsec: 4294967295}\n  avoid_ros_namespace_conventions: false\n"
      type_description_hash: RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
    message_count: 3001
  - topic_metadata:
      name: /drill/wob
      type: std_msgs/msg/Float64
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 2048\n  reliability: 1\n  durability:\
        \ 2\n  deadline: {sec: 2147483647, nsec: 4294967295}\n  lifespan: {sec: 2147483647,\
        \ nsec: 4294967295}\n  liveliness: 1\n  liveliness_lease_duration: {sec: 2147483647,\
        \ nsec: 4294967295}\n  avoid_ros_namespace_conventions: false\n"
      type_description_hash: RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
    message_count: 0
  - topic_metadata:
      name: /drill/active_controller
      type: std_msgs/msg/String
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 1\n  reliability: 1\n  durability:\
        \ 1\n  deadline: {sec: 2147483647, nsec: 4294967295}\n  lifespan: {sec: 2147483647,\
        \ nsec: 4294967295}\n  liveliness: 1\n  liveliness_lease_duration: {sec: 2147483647,\
        \ nsec: 4294967295}\n  avoid_ros_namespace_conventions: false\n"
      type_description_hash: RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
    message_count: 2
  - topic_metadata:
      name: /drill/run_status
      type: drill_msgs/msg/RunStatus
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 1\n  reliability: 1\n  durability:\
        \ 1\n  deadline: {sec: 2147483647, nsec: 4294967295}\n  lifespan: {sec: 2147483647,\
        \ nsec: 4294967295}\n  liveliness: 1\n  liveliness_lease_duration: {sec: 2147483647,\
        \ nsec: 4294967295}\n  avoid_ros_namespace_conventions: false\n"
      type_description_hash: RIHS01_bfa40f2e4d99229d1b3685fd21041c45777bb0d47ed17f40a4a1e4bf19f01afa
    message_count: 3
  - topic_metadata:
      name: /parameter_events
      type: rcl_interfaces/msg/ParameterEvent
      serialization_format: cdr
      offered_qos_profiles: "- history: 1\n  depth: 1000\n  reliability: 1\n  durability:\
        \ 2\n  deadline: {sec: 2147483647, nsec: 4294967295}\n  lifespan: {sec: 2147483647,\
        \ nsec: 4294967295}\n  liveliness: 1\n  liveliness_lease_duration: {sec: 2147483647,\
        \ nsec: 4294967295}\n  avoid_ros_namespace_conventions: false\n"
      type_description_hash: RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204
    message_count: 0
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - example_smc3_switch_0.mcap
  files:
  - path: example_smc3_switch_0.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 30000000000
    message_count: 9008
  custom_data:
    drill_integrity: '{"complete": true, "problems": [], "states_recorded": 3001,
      "states_expected": 3001, "first_state": 0, "last_state": 3000, "state_gaps":
      0, "state_duplicates": 0, "tail_missing": 0, "commands_recorded": 3001, "states_unanswered":
      0, "messages_lost": 0, "messages_by_topic": {"/drill/run_status": 3, "/drill/active_controller":
      2, "/drill/state": 3001, "/clock": 3001, "/drill/torque_cmd": 3001}, "run_state":
      "completed", "run_reason": "duration 30 s reached, 3001 states"}'
  ros_distro: kilted
