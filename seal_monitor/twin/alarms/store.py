"""The alarm state file: the management state as data, saved atomically with a checksum (an
HMAC-SHA256 when the caller gives a key) and restored all or nothing, every field checked
(:class:`StateFileError` for anything that cannot be trusted).

Files are opened without blocking and read only when they are regular files (a FIFO or a
device at the path is refused, never waited on); :func:`is_state_file` tells a file this
code wrote (by its format marker) from anything else, so a caller sets aside only its own.
"""

from __future__ import annotations

import dataclasses
import hashlib
import hmac
import json
import math
import os
import secrets
import stat
import tempfile
from collections.abc import Iterable, Mapping
from typing import Any, Self

from ..errors import TwinError
from ..timefmt import iso_utc
from .evaluate import _Alarm
from .events import AlarmEvent, StandingAlarms, _jf, _pf
from .setpoints import MAX_SHELVE_S, AlarmSetpoint, make_alarm_id, parse_alarm_id

__all__ = ["STATE_FORMAT", "STATE_FORMAT_VERSION", "AlarmStore", "StateFileError",
           "is_state_file", "load_or_create_key", "read_regular_file"]

STATE_FORMAT = "seal_monitor.alarm_state"
STATE_FORMAT_VERSION = 1
_MAX_STATE_BYTES = 16 * 1024 * 1024
_MAX_TEXT = 4096  # longest text field restored [characters]
_MAX_OPERATOR = 128  # as AlarmManager._request keeps
_KEY_BYTES = 32
_MARKER = f'"format": "{STATE_FORMAT}"'.encode()
_NAN = math.nan


class StateFileError(TwinError, ValueError):
    """A state file or state dict that cannot be trusted (corrupt, foreign, wrong format)."""


class AlarmStore:
    """Persistence of the management state (part of AlarmManager)."""

    _lock: Any
    _alarms: dict[str, _Alarm]

    def to_dict(self) -> dict[str, Any]:
        """The management state as JSON-serialisable data: setpoints in force, and every
        standing or shelved alarm with its flags, episode and last record. Delay timers are
        not kept (a restart is a new time base, as :meth:`reset_time`)."""
        with self._lock:
            alarms = []
            for a in self._alarms.values():
                if not a.listed:
                    continue
                alarms.append({
                    "alarm_id": a.id,
                    "active": a.active,
                    "acknowledged": a.acknowledged,
                    "latched": a.latched,
                    "onset_s": _jf(a.onset_s),
                    "raised_s": _jf(a.raised_s),
                    "extreme_value": _jf(a.extreme),
                    "value": _jf(a.value),
                    "text": a.text,
                    "cond_text": a.cond_text,
                    "shelved": a.shelved,
                    "shelved_until_s": _jf(a.shelved_until),
                    "operator": a.operator,
                    "record": a.record.to_dict() if a.record is not None else None,
                })
            return {
                "format": STATE_FORMAT,
                "format_version": STATE_FORMAT_VERSION,
                "seal_id": self._seal_id,
                "now_s": _jf(self._now),
                "changed_s": _jf(self._changed_t),
                "version": self._version,
                "setpoints": {k: sp.to_dict() for k, sp in self._setpoints.items()},
                "alarms": alarms,
            }

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        setpoints: Mapping[str, AlarmSetpoint] | Iterable[AlarmSetpoint] | None = None,
        *,
        channels: Mapping[int, Iterable[str]] | None = None,
    ) -> Self:
        """A manager from :meth:`to_dict` data: with the saved setpoints, or with the
        given (current) ones. StateFileError if the data cannot be trusted."""
        _check_header(data)
        if setpoints is None:
            setpoints = _saved_setpoints(data)
        mgr = cls(data["seal_id"], setpoints, channels=channels)
        mgr.restore(data)
        return mgr

    def restore(self, data: Mapping[str, Any]) -> StandingAlarms:
        """Apply saved management state to this manager (same seal). All or nothing:
        StateFileError leaves the manager unchanged. An alarm saved but no longer configured
        comes back out of service (disabled, returned) so it can still be acknowledged and
        reset: a standing DANGER is never dropped silently."""
        _check_header(data)
        if data["seal_id"] != self._seal_id:
            raise StateFileError(f"state is for seal {data['seal_id']!r}, "
                                 f"this manager is {self._seal_id!r}")
        entries = data.get("alarms")
        if not isinstance(entries, list):
            raise StateFileError("'alarms' must be a list")
        parsed = []
        saved_sps: dict[str, AlarmSetpoint] | None = None
        for e in entries:
            try:
                parsed.append(_parse_alarm_entry(e))
            except (ValueError, TypeError, KeyError) as exc:
                raise StateFileError(f"bad alarm entry {e!r:.200}: {exc}") from None
        for p in parsed:
            kind, level = p["kind"], p["level"]
            if make_alarm_id(kind, level) not in self._setpoints:
                if saved_sps is None:
                    saved_sps = _saved_setpoints(data)
                if make_alarm_id(kind, level) not in saved_sps:
                    raise StateFileError(f"{p['alarm_id']}: no setpoint in the state file")
        try:
            now = _pf(data.get("now_s"), "now_s")
            changed_t = _pf(data.get("changed_s"), "changed_s")
        except ValueError as exc:
            raise StateFileError(str(exc)) from None
        _check_times(parsed, now, changed_t, data.get("version"))
        with self._lock:
            self._gen += 1
            for p in parsed:
                aid = p["alarm_id"]
                a = self._alarms.get(aid)
                if a is None:
                    base = make_alarm_id(p["kind"], p["level"])
                    sp = self._setpoints.get(base)
                    if sp is None:
                        assert saved_sps is not None
                        sp = dataclasses.replace(saved_sps[base], enabled=False)
                        self._setpoints[base] = sp
                    a = _Alarm(sp, p["channel"])
                    self._add(a)
                a.active = p["active"] and a.cfg.enabled
                a.cond = a.active
                a.restart_timers()
                a.acknowledged = p["acknowledged"]
                a.latched = p["latched"]
                a.onset_s = p["onset_s"]
                a.raised_s = p["raised_s"]
                a.extreme = p["extreme_value"]
                a.value = p["value"]
                a.text = p["text"]
                a.cond_text = p["cond_text"]
                a.shelved = p["shelved"]
                a.shelved_until = p["shelved_until_s"] if a.shelved else _NAN
                a.operator = p["operator"]
                rec = p["record"]
                if rec is not None and rec.active != a.active:
                    rec = dataclasses.replace(rec, active=a.active)
                a.record = rec
                if a.standing and math.isnan(a.onset_s):
                    a.onset_s = a.raised_s if math.isfinite(a.raised_s) else 0.0
            self._last_sample_t = None
            self._now = now
            self._changed_t = changed_t
            self._version += 1
            return self.standing()

    def save_state(self, path: str | os.PathLike[str], key: bytes | None = None) -> None:
        """Write the state file atomically (temp file in the same directory, fsync,
        os.replace, directory fsync), with a SHA-256 of the content against corruption and,
        with ``key``, an HMAC-SHA256 against editing."""
        payload = self.to_dict()
        body = _canonical(payload).encode("utf-8")
        doc: dict[str, Any] = {"format": STATE_FORMAT,
                               "sha256": hashlib.sha256(body).hexdigest(), "state": payload}
        if key is not None:
            doc["hmac_sha256"] = _mac(key, body)
        text = json.dumps(doc, sort_keys=True, indent=1, allow_nan=False) + "\n"
        path = os.fspath(path)
        directory = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp",
                                   dir=directory)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.chmod(tmp, 0o644)
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        try:
            dfd = os.open(directory, os.O_RDONLY)
        except OSError:
            return
        try:
            os.fsync(dfd)
        except OSError:
            pass
        finally:
            os.close(dfd)

    def load_state(self, path: str | os.PathLike[str], key: bytes | None = None, *,
                   accept_unkeyed: bool = True) -> StandingAlarms:
        """Restore from a file written by :meth:`save_state`; returns the standing alarms.

        FileNotFoundError if there is none (a first start); StateFileError (naming the file
        and the reason) if it is not a regular file, corrupt, truncated, tampered with, for
        another seal, of an unknown format, or a field is out of its range: the caller
        decides (log, keep the file for inspection, start fresh). With ``key`` the file's
        HMAC is checked; a file without one is accepted only with ``accept_unkeyed`` (a
        file from before keys, on the start that creates the key).
        """
        path = os.fspath(path)
        raw = read_regular_file(path, _MAX_STATE_BYTES)
        try:
            doc = json.loads(raw.decode("utf-8"), parse_constant=_reject_constant)
        except (UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise StateFileError(f"{path}: not a valid state file ({exc})") from None
        if not isinstance(doc, dict) or not {"sha256", "state"} <= set(doc) <= _DOC_KEYS:
            raise StateFileError(f"{path}: not a valid state file (expected sha256 and state)")
        payload = doc["state"]
        try:
            body = _canonical(payload).encode("utf-8")
        except (TypeError, ValueError, RecursionError) as exc:
            raise StateFileError(f"{path}: not a valid state file ({exc})") from None
        if not hmac.compare_digest(hashlib.sha256(body).hexdigest(), str(doc["sha256"])):
            raise StateFileError(f"{path}: checksum mismatch (corrupt or edited)")
        if key is not None:
            mac = doc.get("hmac_sha256")
            if mac is None:
                if not accept_unkeyed:
                    raise StateFileError(f"{path}: no HMAC although a key exists (edited, or "
                                         "written without the key)")
            elif not hmac.compare_digest(_mac(key, body), str(mac)):
                raise StateFileError(f"{path}: HMAC mismatch (edited, or written with "
                                     "another key)")
        try:
            return self.restore(payload)
        except StateFileError as exc:
            raise StateFileError(f"{path}: {exc}") from None


_DOC_KEYS = frozenset({"format", "sha256", "hmac_sha256", "state"})


def _mac(key: bytes, body: bytes) -> str:
    return hmac.new(key, body, hashlib.sha256).hexdigest()


def read_regular_file(path: str | os.PathLike[str], max_bytes: int) -> bytes:
    """The content of ``path`` if it is a regular file of at most ``max_bytes`` bytes.

    Opened without blocking (O_NONBLOCK: a FIFO at the path never hangs the caller), then
    checked with fstat; FileNotFoundError if there is none, StateFileError if it is not a
    regular file or too large.
    """
    path = os.fspath(path)
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise StateFileError(f"{path}: not a regular file ({_file_type(st.st_mode)})")
        if st.st_size > max_bytes:
            raise StateFileError(f"{path}: larger than {max_bytes} bytes")
        chunks = []
        size = 0
        while size <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    finally:
        os.close(fd)
    raw = b"".join(chunks)
    if len(raw) > max_bytes:
        raise StateFileError(f"{path}: larger than {max_bytes} bytes")
    return raw


def _file_type(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def is_state_file(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is a regular file this module wrote (it carries the state format
    marker), even a damaged one; False for anything else (a folder, a FIFO, a foreign
    file), which a caller must leave alone."""
    try:
        raw = read_regular_file(path, _MAX_STATE_BYTES)
    except (OSError, StateFileError):
        return False
    return _MARKER in raw


def load_or_create_key(path: str | os.PathLike[str]) -> tuple[bytes, bool]:
    """The HMAC key in ``path`` (hex text, mode 0600), created with a new random key when
    there is none: (key, created). StateFileError if the file is not a regular file, not
    the owner's alone (group or other may read it) or not a key."""
    path = os.fspath(path)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0),
                     0o600)
    except FileExistsError:
        pass
    else:
        key = secrets.token_bytes(_KEY_BYTES)
        try:
            os.write(fd, key.hex().encode() + b"\n")
            os.fsync(fd)
        finally:
            os.close(fd)
        return key, True
    st = os.stat(path)
    if stat.S_ISREG(st.st_mode) and st.st_mode & 0o077:
        raise StateFileError(f"{path}: key file readable by others (mode "
                             f"{stat.S_IMODE(st.st_mode):04o}; it must be 0600)")
    text = read_regular_file(path, 1024).decode("ascii", "replace").strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != _KEY_BYTES:
        raise StateFileError(f"{path}: not a key file ({_KEY_BYTES * 2} hex digits)")
    return key, False


def _canonical(payload: Any) -> str:
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"non-standard JSON constant {name}")


def _check_header(data: Any) -> None:
    if not isinstance(data, Mapping):
        raise StateFileError("state must be a mapping")
    if data.get("format") != STATE_FORMAT:
        raise StateFileError(f"not an alarm state (format {data.get('format')!r})")
    if data.get("format_version") != STATE_FORMAT_VERSION:
        raise StateFileError(f"unsupported alarm state version {data.get('format_version')!r}")
    if not isinstance(data.get("seal_id"), str) or not data["seal_id"]:
        raise StateFileError("state lacks a seal_id")


def _check_times(parsed: list[dict[str, Any]], now: float, changed_t: float,
                 version: Any) -> None:
    """The state's times and counters in range: now and the last change finite (or none),
    no alarm twice, shelving at most MAX_SHELVE_S past the saved time (ShelveAlarm's limit:
    a file saying "shelved until 1e300" was edited)."""
    for name, v in (("now_s", now), ("changed_s", changed_t)):
        if math.isinf(v):
            raise StateFileError(f"{name} must be finite or none, got {v!r}")
    if isinstance(version, bool) or not isinstance(version, int) or version < 0:
        raise StateFileError(f"version must be a non-negative integer, got {version!r:.40}")
    seen: set[str] = set()
    for p in parsed:
        aid = p["alarm_id"]
        if aid in seen:
            raise StateFileError(f"{aid}: listed twice")
        seen.add(aid)
        if p["shelved"]:
            if not math.isfinite(now):
                raise StateFileError(f"{aid}: shelved, but the state has no time (now_s)")
            if p["shelved_until_s"] > now + MAX_SHELVE_S * (1.0 + 1e-12):
                raise StateFileError(
                    f"{aid}: shelved until {p['shelved_until_s']:.6g} s, more than "
                    f"{MAX_SHELVE_S:g} s past the state's time {iso_utc(now)} (the shelving limit)")


def _saved_setpoints(data: Mapping[str, Any]) -> dict[str, AlarmSetpoint]:
    raw = data.get("setpoints")
    if not isinstance(raw, Mapping):
        raise StateFileError("state lacks its setpoints")
    out = {}
    for key, d in raw.items():
        try:
            sp = AlarmSetpoint.from_dict(d)
        except ValueError as exc:
            raise StateFileError(f"setpoint {key!r}: {exc}") from None
        if sp.alarm_id != key:
            raise StateFileError(f"setpoint keyed {key!r} is for {sp.alarm_id!r}")
        out[key] = sp
    return out


def _parse_alarm_entry(e: Any) -> dict[str, Any]:
    if not isinstance(e, Mapping):
        raise ValueError("not a mapping")
    kind, level, channel = parse_alarm_id(e["alarm_id"])
    out: dict[str, Any] = {"alarm_id": e["alarm_id"], "kind": kind, "level": level,
                           "channel": channel}
    for k in ("active", "acknowledged", "latched", "shelved"):
        if not isinstance(e[k], bool):
            raise ValueError(f"{k} must be a boolean")
        out[k] = e[k]
    for k in ("onset_s", "raised_s", "extreme_value", "value", "shelved_until_s"):
        out[k] = _pf(e[k], k)
    for k in ("onset_s", "raised_s", "shelved_until_s"):
        if math.isinf(out[k]):
            raise ValueError(f"{k} must be finite or none, got {e[k]!r}")
    for k, most in (("text", _MAX_TEXT), ("cond_text", _MAX_TEXT), ("operator", _MAX_OPERATOR)):
        if not isinstance(e[k], str):
            raise ValueError(f"{k} must be a string")
        if len(e[k]) > most:
            raise ValueError(f"{k} longer than {most} characters")
        out[k] = e[k]
    if out["shelved"] and not math.isfinite(out["shelved_until_s"]):
        raise ValueError("shelved without a finite shelved_until_s")
    rec = e["record"]
    out["record"] = None if rec is None else AlarmEvent.from_dict(rec)
    if out["record"] is not None and out["record"].alarm_id != out["alarm_id"]:
        raise ValueError("record is for another alarm")
    return out
