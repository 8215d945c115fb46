"""The alarm state file: the management state as data, saved atomically with a checksum and
restored all or nothing (:class:`StateFileError` for anything that cannot be trusted)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tempfile
from collections.abc import Iterable, Mapping
from typing import Any, Self

from ..errors import TwinError
from .evaluate import _Alarm
from .events import AlarmEvent, StandingAlarms, _jf, _pf
from .setpoints import AlarmSetpoint, make_alarm_id, parse_alarm_id

__all__ = ["STATE_FORMAT", "STATE_FORMAT_VERSION", "AlarmStore", "StateFileError"]

STATE_FORMAT = "seal_monitor.alarm_state"
STATE_FORMAT_VERSION = 1
_MAX_STATE_BYTES = 16 * 1024 * 1024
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

    def save_state(self, path: str | os.PathLike[str]) -> None:
        """Write the state file atomically (temp file in the same directory, fsync,
        os.replace, directory fsync), with a SHA-256 of the content against corruption."""
        payload = self.to_dict()
        body = _canonical(payload)
        doc = {"sha256": hashlib.sha256(body.encode("utf-8")).hexdigest(), "state": payload}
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

    def load_state(self, path: str | os.PathLike[str]) -> StandingAlarms:
        """Restore from a file written by :meth:`save_state`; returns the standing alarms.

        FileNotFoundError if there is none (a first start); StateFileError (naming the file
        and the reason) if it is corrupt, truncated, tampered with, for another seal or of an
        unknown format: the caller decides (log, keep the file for inspection, start fresh).
        """
        path = os.fspath(path)
        with open(path, "rb") as f:
            raw = f.read(_MAX_STATE_BYTES + 1)
        if len(raw) > _MAX_STATE_BYTES:
            raise StateFileError(f"{path}: larger than {_MAX_STATE_BYTES} bytes")
        try:
            doc = json.loads(raw.decode("utf-8"), parse_constant=_reject_constant)
        except (UnicodeDecodeError, ValueError) as exc:
            raise StateFileError(f"{path}: not a valid state file ({exc})") from None
        if not isinstance(doc, dict) or set(doc) != {"sha256", "state"}:
            raise StateFileError(f"{path}: not a valid state file (expected sha256 and state)")
        payload = doc["state"]
        try:
            digest = hashlib.sha256(_canonical(payload).encode("utf-8")).hexdigest()
        except (TypeError, ValueError) as exc:
            raise StateFileError(f"{path}: not a valid state file ({exc})") from None
        if digest != doc["sha256"]:
            raise StateFileError(f"{path}: checksum mismatch (corrupt or edited)")
        try:
            return self.restore(payload)
        except StateFileError as exc:
            raise StateFileError(f"{path}: {exc}") from None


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
    for k in ("text", "cond_text", "operator"):
        if not isinstance(e[k], str):
            raise ValueError(f"{k} must be a string")
        out[k] = e[k]
    if out["shelved"] and not math.isfinite(out["shelved_until_s"]):
        raise ValueError("shelved without a finite shelved_until_s")
    rec = e["record"]
    out["record"] = None if rec is None else AlarmEvent.from_dict(rec)
    if out["record"] is not None and out["record"].alarm_id != out["alarm_id"]:
        raise ValueError("record is for another alarm")
    return out
