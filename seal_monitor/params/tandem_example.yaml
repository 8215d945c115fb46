# seal-monitor node --seals seal_monitor/params/tandem_example.yaml
# (or: seal_monitor_node --seals $(ros2 pkg prefix seal_monitor)/share/seal_monitor/params/tandem_example.yaml)
# One process, two seal monitors: compressor K-101's drive-end (DE) and non-drive-end (NDE)
# tandem dry gas seals, each an N370 (three-mass model) in its own namespace, with its own
# seal_id (it names the state file and the /diagnostics hardware_id), probes, setpoints and
# state file. Each seal subscribes <namespace>/rotor/axial_displacement and
# <namespace>/rotor/angle and publishes <namespace>/seal/gap, ...; /diagnostics shows each
# seal's CPU (cpu_s, cpu_percent). docs/node.md, "Many seals in one process".
#
# Parameters are the node's (docs/node.md, or seal_monitor/params/n370.yaml with every one
# described), nested as here or dotted ("axial.sign: -1.0"). Per seal, lowest first: the
# command line's --ros-args, defaults, the seal's params_file, its parameters. Relative paths
# (params_file, seal_file, state_file) are taken from this file's folder. A bad value refuses
# the start with one line naming the seal and the key (exit 2).
defaults:
  preset: n370                  # or seal_file: my_seal.yaml (preset format)
  use_angle: true
  stale_s: 0.5
  axial: {nominal_rate_hz: 20000.0, nominal_block_rate_hz: 50.0}    # 20 kHz in 20 ms blocks
  angle: {nominal_rate_hz: 20000.0, nominal_block_rate_hz: 50.0}
seals:
  - namespace: /k101/de
    parameters:
      seal_id: k101_de
      # "": $ROS_HOME/seal_monitor/k101/de/k101_de.json; or a folder (ending in /) or a path
      state_file: ""
      axial: {sign: 1.0, scale: 1.0}      # probe in m (scale 1.0e-6 for one reporting um)
      angle: {sign: 1.0, scale: 1.0}      # rad (1.0e-3 for mrad)
  - namespace: /k101/nde
    # params_file: n370.yaml    # a ROS parameter file as a base (here: the shipped one)
    parameters:
      seal_id: k101_nde
      state_file: ""                      # $ROS_HOME/seal_monitor/k101/nde/k101_nde.json
      # The NDE seal faces the other way: rotor motion that opens the DE gap closes this one.
      # Fed from the same thrust-position probe as the DE seal, it takes the signal reversed.
      axial: {sign: -1.0, scale: 1.0}
      angle: {sign: 1.0, scale: 1.0}
      # The NDE seal (process side, dirtier gas here) alerts earlier on a low gap: a more
      # severe LOW_GAP ALERT (fraction of the equilibrium gap; the DANGER stays at 0.25).
      alarms: {LOW_GAP: {ALERT: {setpoint: 0.55}}}
