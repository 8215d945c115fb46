"""The OPC UA server's configuration file (YAML), checked as a whole before anything starts.

The file holds one mapping ``opcua:`` (see ``seal_monitor/params/opcua_example.yaml`` and
docs/opcua.md)::

    opcua:
      endpoint: opc.tcp://127.0.0.1:4840/seal_monitor/
      seals:
        - {ns: /train_a/k1_de, name: k1_de, preset: n370}
      security:
        allow_anonymous: false
        users:
          - {name: operator, password_hash: "scrypt$16384$8$1$...$..."}

Paths in the file are relative to the file's folder.
"""

from __future__ import annotations

import ipaddress
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import yaml

from ..physics.safe_yaml import UntrustedFileError, read_yaml_file
from .errors import ConfigError
from .passwords import check_hash_format

__all__ = ["SealEntry", "UserEntry", "CertUserEntry", "SecurityConfig", "OpcUaConfig",
           "load_config", "parse_config", "POLICIES", "DEFAULT_SEVERITY"]

#: Message security policies a configuration may name (asyncua's SecurityPolicyType names).
POLICIES = ("None", "Basic256Sha256_Sign", "Basic256Sha256_SignAndEncrypt",
            "Aes128Sha256RsaOaep_Sign", "Aes128Sha256RsaOaep_SignAndEncrypt",
            "Aes256Sha256RsaPss_Sign", "Aes256Sha256RsaPss_SignAndEncrypt")
#: OPC UA severity (1..1000) of each alarm level.
DEFAULT_SEVERITY = {"ALERT": 500, "DANGER": 800}
_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


@dataclass(frozen=True)
class SealEntry:
    """One seal: its node's ROS namespace, the browse name of its OPC UA object, and where
    the contact line (for the margin) comes from: ``contact_gap_m`` [m], else ``preset`` or
    ``seal_file``, else the preset the node names in GapPrediction.model."""

    ns: str
    name: str
    preset: str = ""
    seal_file: str = ""
    contact_gap_m: float | None = None


@dataclass(frozen=True)
class UserEntry:
    """A user who logs in with a name and a password (only its salted hash is kept)."""

    name: str
    password_hash: str
    can_acknowledge: bool = True


@dataclass(frozen=True)
class CertUserEntry:
    """A user who logs in with an X.509 certificate (the file holds the trusted certificate)."""

    name: str
    certificate: Path
    can_acknowledge: bool = True


@dataclass(frozen=True)
class SecurityConfig:
    """Who may connect and how: identity tokens, message security, the server's own
    certificate."""

    allow_anonymous: bool = False
    policies: tuple[str, ...] = ("None",)
    certificate: Path | None = None
    private_key: Path | None = None
    generate_certificate: bool = False
    users: tuple[UserEntry, ...] = ()
    certificate_users: tuple[CertUserEntry, ...] = ()
    allow_insecure_remote: bool = False


@dataclass(frozen=True)
class OpcUaConfig:
    """The whole OPC UA configuration. Times in seconds."""

    endpoint: str = "opc.tcp://127.0.0.1:4840/seal_monitor/"
    server_name: str = "seal_monitor"
    namespace_uri: str = "urn:seal_monitor:opcua"
    seals: tuple[SealEntry, ...] = ()
    security: SecurityConfig = field(default_factory=SecurityConfig)
    #: Period of the variable updates [s]: over each period the minimum gap is the smallest,
    #: the lift-off the largest of the blocks received (no dip is missed between two reads).
    update_period_s: float = 0.2
    #: How long an Acknowledge or shelving method waits for the node's service answer [s].
    service_timeout_s: float = 10.0
    #: Variables turn UncertainLastUsableValue when no gap arrived for this long [s].
    stale_s: float = 5.0
    severity: dict[str, int] = field(default_factory=lambda: dict(DEFAULT_SEVERITY))

    @property
    def host(self) -> str:
        """Host name of the endpoint."""
        return urlparse(self.endpoint).hostname or ""

    @property
    def port(self) -> int:
        """TCP port of the endpoint."""
        return urlparse(self.endpoint).port or 4840

    @property
    def loopback(self) -> bool:
        """The endpoint listens on the loopback interface only."""
        host = self.host
        if host == "localhost":
            return True
        try:
            return ipaddress.ip_address(host).is_loopback
        except ValueError:
            return False


def _get(d: dict[str, Any], key: str, typ: type | tuple[type, ...], default: Any, where: str
         ) -> Any:
    v = d.get(key, default)
    if v is default:
        return v
    if typ is float and isinstance(v, int) and not isinstance(v, bool):
        v = float(v)
    if not isinstance(v, typ) or (typ is not bool and isinstance(v, bool)):
        raise ConfigError(f"{where}{key}: expected {getattr(typ, '__name__', typ)}, got {v!r}")
    return v


def _path(base: Path, value: str | None) -> Path | None:
    if not value:
        return None
    p = Path(value).expanduser()
    return p if p.is_absolute() else base / p


def _check_keys(d: dict[str, Any], allowed: set[str], where: str) -> None:
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(unknown)} "
                          f"(known: {', '.join(sorted(allowed))})")


def _seals(raw: Any) -> tuple[SealEntry, ...]:
    if not isinstance(raw, list) or not raw:
        raise ConfigError("opcua.seals: a non-empty list of {ns: NAMESPACE, ...} entries")
    out: list[SealEntry] = []
    for i, s in enumerate(raw):
        w = f"opcua.seals[{i}]."
        if isinstance(s, str):
            s = {"ns": s}
        if not isinstance(s, dict):
            raise ConfigError(f"{w[:-1]}: expected a mapping, got {s!r}")
        _check_keys(s, {"ns", "name", "preset", "seal_file", "contact_gap_m"}, w[:-1])
        ns = "/" + str(_get(s, "ns", str, "/", w)).strip("/")
        name = _get(s, "name", str, "", w) or (ns.rsplit("/", 1)[-1] or "seal")
        if not _NAME.match(name):
            raise ConfigError(f"{w}name: {name!r}: letters, digits, _ . - (1-64)")
        cg = s.get("contact_gap_m")
        if cg is not None:
            cg = _get(s, "contact_gap_m", float, None, w)
            if not (math.isfinite(cg) and 0.0 <= cg < 1e-3):
                raise ConfigError(f"{w}contact_gap_m: {cg!r} m: expected 0 <= value < 1 mm")
        preset = _get(s, "preset", str, "", w)
        seal_file = _get(s, "seal_file", str, "", w)
        if preset and seal_file:
            raise ConfigError(f"{w[:-1]}: give preset or seal_file, not both")
        out.append(SealEntry(ns, name, preset, seal_file, cg))
    for key in ("ns", "name"):
        vals = [getattr(s, key) for s in out]
        dup = sorted({v for v in vals if vals.count(v) > 1})
        if dup:
            raise ConfigError(f"opcua.seals: {key} used twice: {', '.join(dup)}")
    return tuple(out)


def _security(raw: Any, base: Path, loopback: bool) -> SecurityConfig:
    w = "opcua.security."
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError("opcua.security: expected a mapping")
    _check_keys(raw, {"allow_anonymous", "policies", "certificate", "private_key",
                      "generate_certificate", "users", "certificate_users",
                      "allow_insecure_remote"}, w[:-1])
    policies = raw.get("policies", ["None"])
    if isinstance(policies, str):
        policies = [policies]
    if not isinstance(policies, list) or not policies:
        raise ConfigError(f"{w}policies: a non-empty list of {', '.join(POLICIES)}")
    for p in policies:
        if p not in POLICIES:
            raise ConfigError(f"{w}policies: unknown policy {p!r} (known: {', '.join(POLICIES)})")
    users: list[UserEntry] = []
    for i, u in enumerate(raw.get("users") or []):
        wu = f"{w}users[{i}]."
        if not isinstance(u, dict):
            raise ConfigError(f"{wu[:-1]}: expected a mapping")
        if "password" in u:
            raise ConfigError(f"{wu}password: plain passwords are not accepted; put its hash "
                              "in password_hash (seal-monitor opcua --hash-password)")
        _check_keys(u, {"name", "password_hash", "can_acknowledge"}, wu[:-1])
        name = _get(u, "name", str, "", wu)
        if not _NAME.match(name):
            raise ConfigError(f"{wu}name: {name!r}: letters, digits, _ . - (1-64)")
        hashed = _get(u, "password_hash", str, "", wu)
        try:
            check_hash_format(hashed)
        except ConfigError as exc:
            raise ConfigError(f"{wu}password_hash: {exc}") from None
        users.append(UserEntry(name, hashed, _get(u, "can_acknowledge", bool, True, wu)))
    cert_users: list[CertUserEntry] = []
    for i, u in enumerate(raw.get("certificate_users") or []):
        wu = f"{w}certificate_users[{i}]."
        if not isinstance(u, dict):
            raise ConfigError(f"{wu[:-1]}: expected a mapping")
        _check_keys(u, {"name", "certificate", "can_acknowledge"}, wu[:-1])
        name = _get(u, "name", str, "", wu)
        path = _path(base, _get(u, "certificate", str, "", wu))
        if not name or path is None or not path.is_file():
            raise ConfigError(f"{wu[:-1]}: needs a name and an existing certificate file "
                              f"(got {path})")
        cert_users.append(CertUserEntry(name, path, _get(u, "can_acknowledge", bool, True, wu)))
    names = [u.name for u in users] + [u.name for u in cert_users]
    if len(set(names)) != len(names):
        raise ConfigError(f"{w}users: a user name is used twice")
    sec = SecurityConfig(
        allow_anonymous=_get(raw, "allow_anonymous", bool, False, w),
        policies=tuple(policies),
        certificate=_path(base, _get(raw, "certificate", str, "", w)),
        private_key=_path(base, _get(raw, "private_key", str, "", w)),
        generate_certificate=_get(raw, "generate_certificate", bool, False, w),
        users=tuple(users), certificate_users=tuple(cert_users),
        allow_insecure_remote=_get(raw, "allow_insecure_remote", bool, False, w))
    if not sec.allow_anonymous and not users and not cert_users:
        raise ConfigError(f"{w[:-1]}: anonymous access is off and no user is configured: "
                          "nobody could connect (add users or set allow_anonymous: true)")
    secure = [p for p in sec.policies if p != "None"]
    if (secure or cert_users) and (sec.certificate is None or sec.private_key is None):
        raise ConfigError(f"{w[:-1]}: policies {', '.join(secure) or '(certificate users)'} "
                          "need the server's certificate and private_key")
    if not sec.generate_certificate:
        for key in ("certificate", "private_key"):
            p = getattr(sec, key)
            if p is not None and not p.is_file():
                raise ConfigError(f"{w}{key}: {p} does not exist (or set "
                                  "generate_certificate: true)")
    if not loopback and not secure and not sec.allow_insecure_remote:
        raise ConfigError(f"{w[:-1]}: the endpoint is not on loopback but only the None "
                          "policy is offered: passwords and alarms would cross the network "
                          "in the clear (add a SignAndEncrypt policy with a certificate, or "
                          "set allow_insecure_remote: true)")
    return sec


def parse_config(data: Any, base: Path | None = None) -> OpcUaConfig:
    """An :class:`OpcUaConfig` from the parsed YAML ``data``; relative paths against
    ``base``. ConfigError naming the key of the first problem."""
    base = base or Path.cwd()
    if not isinstance(data, dict) or not isinstance(data.get("opcua"), dict):
        raise ConfigError("the file must hold a mapping 'opcua:' (see "
                          "seal_monitor/params/opcua_example.yaml)")
    d = data["opcua"]
    w = "opcua."
    _check_keys(d, {"endpoint", "server_name", "namespace_uri", "seals", "security",
                    "update_period_s", "service_timeout_s", "stale_s", "severity"}, "opcua")
    endpoint = _get(d, "endpoint", str, OpcUaConfig.endpoint, w)
    url = urlparse(endpoint)
    if url.scheme != "opc.tcp" or not url.hostname:
        raise ConfigError(f"{w}endpoint: {endpoint!r}: expected opc.tcp://HOST:PORT/PATH")
    try:
        port = url.port
    except ValueError:
        port = -1
    if port is not None and not 1 <= port <= 65535:
        raise ConfigError(f"{w}endpoint: port out of range in {endpoint!r}")
    times = {}
    for key, lo, hi in (("update_period_s", 0.01, 60.0), ("service_timeout_s", 0.5, 120.0),
                        ("stale_s", 0.1, 3600.0)):
        v = _get(d, key, float, getattr(OpcUaConfig, key), w)
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ConfigError(f"{w}{key}: {v!r} s: expected {lo:g} to {hi:g}")
        times[key] = v
    severity = dict(DEFAULT_SEVERITY)
    sev = d.get("severity") or {}
    if not isinstance(sev, dict):
        raise ConfigError(f"{w}severity: a mapping ALERT: n, DANGER: n")
    for k, v in sev.items():
        if k not in DEFAULT_SEVERITY or isinstance(v, bool) or not isinstance(v, int) \
                or not 1 <= v <= 1000:
            raise ConfigError(f"{w}severity.{k}: expected ALERT or DANGER with 1..1000, got {v!r}")
        severity[k] = v
    if severity["DANGER"] < severity["ALERT"]:
        raise ConfigError(f"{w}severity: DANGER must not be less severe than ALERT")
    cfg = OpcUaConfig(
        endpoint=endpoint,
        server_name=_get(d, "server_name", str, OpcUaConfig.server_name, w),
        namespace_uri=_get(d, "namespace_uri", str, OpcUaConfig.namespace_uri, w),
        seals=_seals(d.get("seals")), severity=severity, **times)
    return OpcUaConfig(**{**cfg.__dict__,
                          "security": _security(d.get("security"), base, cfg.loopback)})


def load_config(path: str | Path) -> OpcUaConfig:
    """Read and check the configuration file ``path``; ConfigError saying what is wrong."""
    p = Path(path)
    try:
        data = read_yaml_file(p, what="OPC UA configuration")
    except UntrustedFileError as exc:
        raise ConfigError(f"{p}: {exc}") from None
    except OSError as exc:
        raise ConfigError(f"{p}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from None
    try:
        return parse_config(data, p.resolve().parent)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None
