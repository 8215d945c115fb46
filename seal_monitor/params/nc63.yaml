# seal_monitor node parameters for the nc63 preset (nc63, two-mass model).
# Run: seal-monitor node --ros-args --params-file seal_monitor/params/nc63.yaml -r __ns:=/train_a/k1_de
# Every value is the node's default for this preset, except seal_id (set it to the seal's
# tag: it names the state file), use_angle (false for contact seals watched by one probe)
# and the nominal rates (20 kHz in 20 ms blocks, as the shipped bags). Alarm setpoints
# (alarms.*) can be changed at run time; everything else needs a restart. docs/node.md.
/**:
  ros__parameters:
    # Seal preset name (seal-monitor presets lists them); ignored when seal_file is set
    preset: nc63
    # Seal data file (preset format, loaded safely); overrides preset
    seal_file: ""
    # Seal id in every output, hardware_id of /diagnostics and name of the state file (letters,
    # digits, _ and -)
    seal_id: nc63
    # Subscribe rotor/angle and use the tilt when it is present; false: axial-only
    use_angle: true
    # An input is stale (SENSOR_FAULT) after this long without data, node clock [s]
    stale_s: 0.5
    # A gap in the stamps this long, or a jump back, re-initialises the twin [s]
    reinit_gap_s: 0.5
    # How long an axial block waits for angle data, measurement time [s]
    channel_skew_s: 0.1
    # Blocks with more samples are rejected (counted)
    max_block_samples: 200000
    # Load shedding: blocks queued longer than this (wall clock) are dropped, counted and
    # diagnosed [s]
    max_latency_s: 2.0
    # Period of /diagnostics, node clock [s]
    diagnostics_period_s: 1.0
    # File keeping latched and unacknowledged alarms across restarts (written atomically,
    # locked, HMAC-keyed). Empty: $ROS_HOME/seal_monitor/<namespace>/<seal_id>.json (ROS_HOME
    # defaults to ~/.ros; a temp dir if not writable); a folder: <folder>/<seal_id>.json;
    # 'none': no state file
    state_file: ""
    # With use_sim_time: no /clock for this long (steady clock) is a SENSOR_FAULT DANGER on
    # channel 'clock', and /diagnostics says so [s]
    clock_timeout_s: 10.0
    # Allow run-time changes that weaken protection (disable an alarm, a less severe DANGER
    # setpoint, a longer DANGER on-delay, an unlatched DANGER, shelving a DANGER, switching
    # use_sim_time); false refuses them
    allow_runtime_weakening: false
    axial:
      # axial probe sign: 1.0, or -1.0 for a probe mounted the other way round
      sign: 1.0
      # axial probe scale to SI (m per probe unit, e.g. 1e-6 for a probe reporting um); > 0
      scale: 1.0
      # axial offset added after scaling [m]
      offset: 0.0
      # axial plausibility limit [m] after conversion: larger samples are rejected
      # (SENSOR_FAULT)
      max_abs: 0.005
      # axial probe flat-lined (identical samples) for this long is a SENSOR_FAULT [s]
      flatline_s: 1.0
      # configured axial sample rate [Hz], compared with the measured one in /diagnostics; 0:
      # not checked
      nominal_rate_hz: 20000.0
      # configured axial blocks per second [Hz], compared with the measured one in /diagnostics;
      # 0: not checked
      nominal_block_rate_hz: 50.0
    angle:
      # angle probe sign: 1.0, or -1.0 for a probe mounted the other way round
      sign: 1.0
      # angle probe scale to SI (rad per probe unit, e.g. 1e-3 for a probe reporting mrad); > 0
      scale: 1.0
      # angle offset added after scaling [rad]
      offset: 0.0
      # angle plausibility limit [rad] after conversion: larger samples are rejected
      # (SENSOR_FAULT)
      max_abs: 0.02
      # angle probe flat-lined (identical samples) for this long is a SENSOR_FAULT [s]
      flatline_s: 1.0
      # configured angle sample rate [Hz], compared with the measured one in /diagnostics; 0:
      # not checked
      nominal_rate_hz: 20000.0
      # configured angle blocks per second [Hz], compared with the measured one in /diagnostics;
      # 0: not checked
      nominal_block_rate_hz: 50.0
    qos:
      # Subscription queue depth (KEEP_LAST)
      depth: 100
      # Subscription reliability: reliable (nothing lost silently) or best_effort (for
      # publishers that offer only that; a lost block shows as missing samples)
      reliability: reliable
    # Alarm setpoints (docs/alarms.md): ratio = fraction of the equilibrium gap or of the
    # closing force, m for separations; delays in seconds of measurement time.
    alarms:
      FACE_CONTACT:
        ALERT:
          setpoint: 1.0e-06
          deadband: 0.0
          on_delay_s: 0.0
          off_delay_s: 1.0
          latching: false
          enabled: true
        DANGER:
          setpoint: 0.01
          deadband: 0.005
          on_delay_s: 0.0
          off_delay_s: 2.0
          latching: true
          enabled: true
      LOW_GAP:
        ALERT:
          setpoint: 0.5
          deadband: 0.05
          on_delay_s: 0.0
          off_delay_s: 1.0
          latching: false
          enabled: true
        DANGER:
          setpoint: 0.25
          deadband: 0.05
          on_delay_s: 0.0
          off_delay_s: 2.0
          latching: true
          enabled: true
      ROTOR_RING_SEPARATION:
        ALERT:
          setpoint: 1.0e-06
          deadband: 5.0e-07
          on_delay_s: 0.0
          off_delay_s: 1.0
          latching: false
          enabled: false
        DANGER:
          setpoint: 1.0e-05
          deadband: 2.0e-06
          on_delay_s: 0.0
          off_delay_s: 2.0
          latching: true
          enabled: false
      STATOR_RING_SEPARATION:
        ALERT:
          setpoint: 5.0e-07
          deadband: 2.5e-07
          on_delay_s: 0.0
          off_delay_s: 1.0
          latching: false
          enabled: false
        DANGER:
          setpoint: 2.0e-06
          deadband: 5.0e-07
          on_delay_s: 0.0
          off_delay_s: 2.0
          latching: true
          enabled: false
      GAP_OPENING:
        ALERT:
          setpoint: 2.0
          deadband: 0.2
          on_delay_s: 0.0
          off_delay_s: 1.0
          latching: false
          enabled: true
        DANGER:
          setpoint: 4.0
          deadband: 0.4
          on_delay_s: 0.0
          off_delay_s: 2.0
          latching: true
          enabled: true
      SENSOR_FAULT:
        ALERT:
          on_delay_s: 0.0
          off_delay_s: 1.0
          latching: false
          enabled: true
        DANGER:
          on_delay_s: 0.0
          off_delay_s: 1.0
          latching: false
          enabled: true
      MODEL_FAULT:
        ALERT:
          on_delay_s: 0.0
          off_delay_s: 1.0
          latching: false
          enabled: true
        DANGER:
          on_delay_s: 0.0
          off_delay_s: 1.0
          latching: false
          enabled: true
