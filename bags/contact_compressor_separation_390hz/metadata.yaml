rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    seal_monitor.generator: seal-monitor simulate
    seal_monitor.scenario: '{"duration_s": 2.0, "sample_rate_hz": 20000.0, "block_s":
      0.02, "seed": 1, "axial": [{"freq_hz": 389.9296105751436, "amplitude_m": 0.00011999999999999999,
      "phase_rad": 0.0}], "angular": [], "speed_rpm": 0.0, "runout_axial": [], "runout_angular":
      [], "noise_axial_m": 5e-08, "noise_angle_rad": 0.0, "drift_axial_m_s": 0.0,
      "drift_angle_rad_s": 0.0, "offset_axial_m": 0.0, "offset_angle_rad": 0.0, "ramp_s":
      0.1, "t0_s": 1700000000.0, "description": "Contact seal in its separation band
      (paper Fig. 3), axial probe only: 120 um at 2450 rad/s (390 Hz), ramped in over
      0.1 s, noise 0.05 um rms"}'
    seal_monitor.topics: '{"axial": "/rotor/axial_displacement"}'
  duration:
    nanoseconds: 1980000000
  files:
  - duration:
      nanoseconds: 1980000000
    message_count: 100
    path: contact_compressor_separation_390hz.mcap
    starting_time:
      nanoseconds_since_epoch: 1700000000020450000
  message_count: 100
  relative_file_paths:
  - contact_compressor_separation_390hz.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1700000000020450000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 100
    topic_metadata:
      name: /rotor/axial_displacement
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 100
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: seal_monitor_msgs/msg/Waveform
      type_description_hash: 
        RIHS01_3100d598680315682f4c9aa371b77a8726bd6a4289d20b8a834ef44d8ebb2acb
  version: 9
