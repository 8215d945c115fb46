# seal-monitor opcua --config seal_monitor/params/opcua_example.yaml
# The control room's OPC UA server for two seals of one compressor (see docs/opcua.md).
# Paths are relative to this file's folder. Times in seconds, lengths in metres.
opcua:
  # loopback by default; a non-loopback endpoint needs a SignAndEncrypt policy (below)
  endpoint: opc.tcp://127.0.0.1:4840/seal_monitor/
  server_name: seal_monitor
  namespace_uri: urn:seal_monitor:opcua
  update_period_s: 0.2     # variables: smallest minimum gap / largest lift-off per period
  service_timeout_s: 10.0  # Acknowledge / shelving: wait this long for the node's answer
  stale_s: 5.0             # no gap for this long: variables UncertainLastUsableValue
  severity: {ALERT: 500, DANGER: 800}   # OPC UA severity (1..1000) per alarm level
  seals:
    # ns: the seal node's ROS namespace; name: its object under Objects/SealMonitor;
    # preset / seal_file / contact_gap_m: where the contact line for Margin_m comes from
    # (default: the preset named in the node's GapPrediction.model)
    - {ns: /train_a/k1_de, name: k1_de, preset: n370}
    - {ns: /train_a/k1_nde, name: k1_nde, preset: n370}
  security:
    allow_anonymous: false
    # None is message security off (acceptable on loopback only). With a certificate and
    # key, add e.g. Basic256Sha256_SignAndEncrypt or Aes256Sha256RsaPss_SignAndEncrypt.
    policies: [None]
    # certificate: opcua/server_cert.der
    # private_key: opcua/server_key.pem
    # generate_certificate: true     # a self-signed one at those paths when missing
    users:
      # password_hash from: seal-monitor opcua --hash-password   (never a plain password)
      # this example's hash is of "change-me": replace it
      - name: operator
        password_hash: "scrypt$16384$8$1$tdz8H8ZofUB7UZ+RusU9UQ$dX3UQkX07zr2hO+GitJ4y2rseD0RytCgKUF3gmz+TPs"
        can_acknowledge: true
      - {name: historian, password_hash: "scrypt$16384$8$1$tdz8H8ZofUB7UZ+RusU9UQ$dX3UQkX07zr2hO+GitJ4y2rseD0RytCgKUF3gmz+TPs", can_acknowledge: false}
    # certificate_users:             # X.509 user tokens (needs a signing policy)
    #   - {name: dcs, certificate: opcua/dcs_user_cert.der}
