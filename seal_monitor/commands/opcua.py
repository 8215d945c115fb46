"""``seal-monitor opcua``: the control room's OPC UA server for running seal_monitor nodes."""

from __future__ import annotations

import argparse
import getpass
import sys

HELP = """Serve running seal_monitor nodes over OPC UA (asyncua) for a DCS or historian: per
seal the minimum gap, lift-off, margin to the contact line, twin status and standing alarms
as variables, and the alarms as OPC UA Alarms & Conditions (Active, Acked, Shelved states,
severity from the level). The conditions' Acknowledge method calls the node's
seal/alarm/acknowledge service (TimedShelve / Unshelve call seal/alarm/shelve), so the ROS and
OPC UA views agree. Endpoint, seals (their ROS namespaces), users and security come from the
configuration file; anonymous access is off unless the file allows it.

  seal-monitor opcua --config seal_monitor/params/opcua_example.yaml
  seal-monitor opcua --config plant_opcua.yaml --ros-args -r __ns:=/plant
  seal-monitor opcua --check --config plant_opcua.yaml     check the file and exit
  seal-monitor opcua --hash-password < pw.txt              a password hash for the file

Runs until SIGINT / SIGTERM (exit 0); exit 1 when the configuration or the endpoint is
unusable. See docs/opcua.md."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--config, --check, --hash-password, --scheme."""
    parser.add_argument("--config", metavar="FILE",
                        help="the OPC UA configuration (YAML, key opcua:)")
    parser.add_argument("--check", action="store_true",
                        help="check the configuration file and exit (0 when usable)")
    parser.add_argument("--hash-password", action="store_true",
                        help="read a password (standard input, or a prompt on a terminal) and "
                             "print its salted hash for password_hash")
    parser.add_argument("--scheme", choices=("scrypt", "pbkdf2_sha256"), default="scrypt",
                        help="hash scheme for --hash-password (default scrypt)")


def _read_password() -> str:
    if sys.stdin is not None and sys.stdin.isatty():
        first = getpass.getpass("password: ")
        if getpass.getpass("again: ") != first:
            raise ValueError("the two passwords differ")
        return first
    return (sys.stdin.readline() if sys.stdin is not None else "").rstrip("\r\n")


def run(args: argparse.Namespace) -> int:
    """Serve until stopped; 1 on an unusable configuration."""
    from ..opcua import ConfigError, hash_password, load_config

    if args.hash_password:
        try:
            print(hash_password(_read_password(), args.scheme))
        except (ValueError, EOFError) as exc:
            print(f"seal-monitor opcua: {exc}", file=sys.stderr)
            return 1
        return 0
    if not args.config:
        print("seal-monitor opcua: --config FILE is required (see "
              "seal_monitor/params/opcua_example.yaml)", file=sys.stderr)
        return 1
    try:
        cfg = load_config(args.config)
    except ConfigError as exc:
        print(f"seal-monitor opcua: {exc}", file=sys.stderr)
        return 1
    if args.check:
        sec = cfg.security
        print(f"{args.config}: OK: {cfg.endpoint}, {len(cfg.seals)} seal(s), "
              f"{len(sec.users)} password user(s), {len(sec.certificate_users)} certificate "
              f"user(s), anonymous {'allowed' if sec.allow_anonymous else 'refused'}, "
              f"policies {', '.join(sec.policies)}")
        return 0
    from ..ros.opcua_bridge import run as serve

    return serve(cfg, list(getattr(args, "ros_args", None) or []))
