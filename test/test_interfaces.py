"""seal_monitor_msgs: every interface imports, and round-trips through rclpy and rosbags.

The rosbags types are registered from the ``.msg``/``.srv`` text in ``msg/`` (as a bag reader
without ROS would do), and values are compared field by field, never as CDR bytes (padding is
not zeroed). Every interface file in ``msg/`` is covered, so a new message is tested as well.
"""

from __future__ import annotations

import importlib
import math
import random
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosidl_parser import definition as idl

PKG = "seal_monitor_msgs"
MSG_DIR = Path(__file__).resolve().parent.parent / "msg"
MSG_FILES = sorted(MSG_DIR.glob("*.msg"))
SRV_FILES = sorted((MSG_DIR / "srv").glob("*.srv"))

#: (rclpy class path, rosbags type name) of every interface, services as Request/Response.
INTERFACES: list[tuple[str, str, str]] = [
    (f"{PKG}.msg", f.stem, f"{PKG}/msg/{f.stem}") for f in MSG_FILES
] + [
    (f"{PKG}.srv", f"{f.stem}.{part}", f"{PKG}/srv/{f.stem}_{part}")
    for f in SRV_FILES
    for part in ("Request", "Response")
]
IDS = [name for _, _, name in INTERFACES]

_INT_RANGES = {
    "int8": (-(2**7), 2**7 - 1),
    "uint8": (0, 2**8 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
    "octet": (0, 255),
    "char": (0, 255),
}
_FLOATS = ("float", "double", "long double")


def test_interface_files_present() -> None:
    """The contract's interfaces exist in msg/ (others may be added)."""
    assert {f.stem for f in MSG_FILES} >= {"Waveform", "GapPrediction", "SealAlarm", "AlarmState"}
    assert {f.stem for f in SRV_FILES} >= {"AcknowledgeAlarm", "ResetAlarms", "ShelveAlarm"}


def _rclpy_class(module: str, name: str) -> type:
    obj: Any = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


class Rosbags:
    """A Jazzy rosbags typestore with seal_monitor_msgs registered from the .msg/.srv text."""

    def __init__(self) -> None:
        self.store = get_typestore(Stores.ROS2_JAZZY)
        #: Our type name -> the name rosbags registered it under (services get ".../srv/msg/...").
        self.names: dict[str, str] = {}
        types: dict = {}
        texts = [(f"{PKG}/msg/{f.stem}", f.read_text(encoding="utf-8")) for f in MSG_FILES]
        for f in SRV_FILES:
            parts = re.split(r"^---\s*$", f.read_text(encoding="utf-8"), flags=re.M)
            assert len(parts) == 2, f"{f.name}: one '---' line expected"
            texts += [(f"{PKG}/srv/{f.stem}_Request", parts[0])]
            texts += [(f"{PKG}/srv/{f.stem}_Response", parts[1])]
        for name, text in texts:
            found = get_types_from_msg(text, name)
            assert len(found) == 1, name
            (self.names[name],) = found
            types.update(found)
        self.store.register(types)

    def fields(self, name: str) -> list[str]:
        """Field names of rosbags type ``name`` (ours or rosbags' spelling), in order."""
        return [f for f, _ in self.store.get_msgdef(self.names.get(name, name)).fields]

    def cls(self, name: str) -> type:
        """The rosbags message class of type ``name``."""
        return self.store.types[self.names.get(name, name)]


@pytest.fixture(scope="module")
def rosbags() -> Rosbags:
    """seal_monitor_msgs registered in a rosbags typestore from the interface files."""
    return Rosbags()


# --- values: a plain tree (dicts, lists, scalars) built from the rclpy type description ---------


def _value(t: idl.AbstractType, rng: random.Random, empty: bool) -> Any:
    """A random plain value of IDL type ``t``; ``empty``: every sequence and string empty."""
    if isinstance(t, idl.BasicType):
        name = t.typename
        if name == "boolean":
            return rng.random() < 0.5
        if name in _FLOATS:
            if name == "float":
                return float(np.float32(rng.uniform(-1e3, 1e3)))
            return rng.choice([rng.uniform(-1e-3, 1e-3), rng.uniform(-1e6, 1e6), 0.0, -0.0])
        lo, hi = _INT_RANGES[name]
        return rng.choice([lo, hi, rng.randint(lo, hi)])
    if isinstance(t, idl.AbstractString):
        if empty:
            return ""
        return rng.choice(["LOW_GAP.DANGER", "axial_probe_de", "gap < 30 % of h0 — µm", "x" * 300])
    if isinstance(t, idl.Array):
        return [_value(t.value_type, rng, empty) for _ in range(t.size)]
    if isinstance(t, idl.AbstractSequence):
        if empty:
            return []
        nested = isinstance(t.value_type, idl.NamespacedType)
        n = rng.randint(1, 3) if nested else rng.randint(1, 50)
        if isinstance(t, idl.BoundedSequence):
            n = min(n, t.maximum_size)
        return [_value(t.value_type, rng, empty) for _ in range(n)]
    if isinstance(t, idl.NamespacedType):
        return _plain_of_class(_rclpy_class(".".join(t.namespaces), t.name), rng, empty)
    raise TypeError(f"unsupported IDL type {t!r}")


def _plain_of_class(cls: type, rng: random.Random, empty: bool) -> dict[str, Any]:
    fields = cls.get_fields_and_field_types()
    return {
        name: _value(t, rng, empty) for name, t in zip(fields, cls.SLOT_TYPES, strict=True)
    }


def _to_rclpy(cls: type, plain: dict[str, Any]) -> Any:
    msg = cls()
    for name, t in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES, strict=True):
        setattr(msg, name, _to_rclpy_value(t, plain[name]))
    return msg


def _to_rclpy_value(t: idl.AbstractType, v: Any) -> Any:
    if isinstance(t, idl.NamespacedType):
        return _to_rclpy(_rclpy_class(".".join(t.namespaces), t.name), v)
    if isinstance(t, idl.AbstractNestedType) and isinstance(t.value_type, idl.NamespacedType):
        return [_to_rclpy_value(t.value_type, x) for x in v]
    return v


def _to_rosbags(rb: Rosbags, t_name: str, plain: dict[str, Any]) -> Any:
    """A rosbags message of type ``t_name`` ("pkg/msg/Name") holding ``plain``."""
    msgdef = rb.store.get_msgdef(rb.names.get(t_name, t_name))
    kwargs = {fname: _to_rosbags_value(rb, ftype, plain[fname]) for fname, ftype in msgdef.fields}
    return rb.cls(t_name)(**kwargs)


def _to_rosbags_value(rb: Rosbags, ftype: tuple, v: Any) -> Any:
    """``ftype``: rosbags' field type, (Nodetype, detail)."""
    kind = ftype[0].name  # BASE, NAME, ARRAY, SEQUENCE
    if kind == "BASE":
        return v
    if kind == "NAME":
        return _to_rosbags(rb, ftype[1], v)
    inner = ftype[1][0]
    if inner[0].name == "NAME":
        return [_to_rosbags(rb, inner[1], x) for x in v]
    base = inner[1][0]
    if base == "string":
        return list(v)
    dtype = {"bool": np.bool_, "byte": np.uint8, "char": np.uint8}.get(base, np.dtype(base))
    return np.array(v, dtype=dtype)


def _plain(obj: Any, rb: Rosbags | None = None) -> Any:
    """Plain tree of an rclpy or a rosbags message (or of a field value)."""
    if hasattr(obj, "get_fields_and_field_types"):
        return {name: _plain(getattr(obj, name)) for name in obj.get_fields_and_field_types()}
    if hasattr(obj, "__msgtype__"):  # rosbags: constants are dataclass fields too, skip them
        assert rb is not None
        return {name: _plain(getattr(obj, name), rb) for name in rb.fields(obj.__msgtype__)}
    if isinstance(obj, np.ndarray):
        return [_plain(x) for x in obj.tolist()]
    if isinstance(obj, (list, tuple)) or type(obj).__name__ == "array":
        return [_plain(x, rb) for x in obj]
    if isinstance(obj, (bytes, bytearray)):
        return list(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _diff(a: Any, b: Any, path: str = "") -> str | None:
    """Where two plain trees differ first (None when equal); -0.0 and 0.0 count as different."""
    if isinstance(a, dict):
        if not isinstance(b, dict) or a.keys() != b.keys():
            return f"{path or '.'}: fields {list(a)} != {b if not isinstance(b, dict) else list(b)}"
        for k in a:
            if (d := _diff(a[k], b[k], f"{path}.{k}")) is not None:
                return d
        return None
    if isinstance(a, list):
        if not isinstance(b, list) or len(a) != len(b):
            return f"{path}: {a!r:.80} != {b!r:.80}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if (d := _diff(x, y, f"{path}[{i}]")) is not None:
                return d
        return None
    if isinstance(a, float) or isinstance(b, float):
        same = float(a) == float(b) and math.copysign(1, a) == math.copysign(1, b)
    else:
        same = type(a) is type(b) and a == b
    return None if same else f"{path}: {a!r:.80} != {b!r:.80}"


def _rosbags_decode(rb: Rosbags, raw: bytes, t_name: str) -> Any:
    """Decode rclpy-serialized bytes with rosbags.

    ``serialize_message`` can leave up to 7 slack bytes after a trailing empty ``float64[]``
    (the buffer is sized for the alignment of a first element that is not there); rosbags
    tolerates 3. The slack carries no data, so it is cut off here; the decoded values are then
    compared with what was sent.
    """
    name = rb.names.get(t_name, t_name)
    for cut in range(8):
        try:
            return rb.store.deserialize_cdr(raw[: len(raw) - cut], name)
        except SerdeError as exc:
            if "size mismatch" not in str(exc):
                raise
    raise AssertionError(f"rosbags cannot decode rclpy's {t_name} bytes")


# --- tests ------------------------------------------------------------------------------------


@pytest.mark.parametrize(("module", "name", "t_name"), INTERFACES, ids=IDS)
def test_imports(module: str, name: str, t_name: str) -> None:
    """Every message and service type imports from seal_monitor_msgs.msg / .srv."""
    cls = _rclpy_class(module, name)
    assert cls.get_fields_and_field_types()
    if module.endswith(".srv"):
        srv = _rclpy_class(module, name.split(".")[0])
        assert srv.Request is not None and srv.Response is not None


@pytest.mark.parametrize("empty", [False, True], ids=["filled", "empty"])
@pytest.mark.parametrize(("module", "name", "t_name"), INTERFACES, ids=IDS)
def test_rclpy_round_trip(module: str, name: str, t_name: str, empty: bool) -> None:
    """serialize_message then deserialize_message gives the same field values."""
    cls = _rclpy_class(module, name)
    for seed in range(5):
        plain = _plain_of_class(cls, random.Random(seed), empty)
        msg = _to_rclpy(cls, plain)
        back = deserialize_message(serialize_message(msg), cls)
        assert back == msg
        assert _diff(_plain(back), plain) is None


@pytest.mark.parametrize("empty", [False, True], ids=["filled", "empty"])
@pytest.mark.parametrize(("module", "name", "t_name"), INTERFACES, ids=IDS)
def test_rosbags_round_trip(rosbags, module: str, name: str, t_name: str, empty: bool) -> None:
    """rclpy -> rosbags and rosbags -> rclpy decode the same field values."""
    cls = _rclpy_class(module, name)
    for seed in range(5):
        plain = _plain_of_class(cls, random.Random(1000 + seed), empty)
        # rclpy serializes, rosbags decodes.
        decoded = _rosbags_decode(rosbags, serialize_message(_to_rclpy(cls, plain)), t_name)
        assert _diff(_plain(decoded, rosbags), plain) is None, "rosbags decoded other values"
        # rosbags serializes, rclpy decodes.
        name_rb = rosbags.names[t_name]
        raw = bytes(rosbags.store.serialize_cdr(_to_rosbags(rosbags, t_name, plain), name_rb))
        back = deserialize_message(raw, cls)
        assert _diff(_plain(back), plain) is None, "rclpy decoded other values"


def test_rosbags_field_names_match(rosbags) -> None:
    """The .msg text registered in rosbags has the fields, in order, of the generated types."""
    for module, name, t_name in INTERFACES:
        cls = _rclpy_class(module, name)
        assert rosbags.fields(t_name) == list(cls.get_fields_and_field_types()), t_name


def test_seal_alarm_constants(rosbags) -> None:
    """SealAlarm's kind and level constants exist, are distinct, and agree with rosbags."""
    from seal_monitor_msgs.msg import SealAlarm

    kinds = [
        "FACE_CONTACT",
        "LOW_GAP",
        "ROTOR_RING_SEPARATION",
        "STATOR_RING_SEPARATION",
        "GAP_OPENING",
        "SENSOR_FAULT",
        "MODEL_FAULT",
    ]
    levels = ["ALERT", "DANGER"]
    rb = rosbags.cls(f"{PKG}/msg/SealAlarm")
    for group in (kinds, levels):
        values = [getattr(SealAlarm, c) for c in group]
        assert len(set(values)) == len(values)
        assert [getattr(rb, c) for c in group] == values


def test_waveform_trailing_slack_is_only_padding(rosbags) -> None:
    """The one known rclpy/rosbags difference: slack bytes after an empty trailing float64[].

    The values still agree; this documents why bytes from serialize_message must not go into
    a bag unchecked (bytes taken from the wire are exact: see test_two_process.py).
    """
    from seal_monitor_msgs.msg import Waveform

    msg = Waveform(sample_rate_hz=20_000.0)
    msg.header.frame_id = "p"
    raw = serialize_message(msg)
    decoded = _rosbags_decode(rosbags, raw, f"{PKG}/msg/Waveform")
    assert decoded.sample_rate_hz == 20_000.0 and len(decoded.samples) == 0
    assert decoded.header.frame_id == "p"
