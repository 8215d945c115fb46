"""The fleet's seals file (``--seals seals.yaml``) and the search for bags.

The YAML says which seal is recorded on which topics, with its preset or seal file::

    defaults:                  # optional, for every seal that does not say otherwise
      preset: n370
    seals:
      - id: K101-DE            # unique seal id
        namespace: /k101/de    # /k101/de/rotor/axial_displacement and /k101/de/rotor/angle
      - id: K101-NDE
        namespace: /k101/nde
        seal_file: k101_nde.yaml      # relative to the seals file
      - id: P7
        axial_topic: /p7/probe_z      # as analyze --axial-topic / --angle-topic
        angle_topic: /p7/probe_tilt
        bags: ["p7_*"]                # optional: only bags whose file name matches

``seals`` may also be a mapping ``{id: {...}}``. Keys of a seal: ``id``, ``preset`` or
``seal_file``, ``namespace``, ``axial_topic``, ``angle_topic``, ``no_angle`` (axial-only, as
``analyze --no-angle``), ``bags`` (file-name globs). A seal without namespace or topics takes
the relative ``rotor/axial_displacement``, which matches a bag holding exactly one such topic
(as ``analyze`` does).
"""

from __future__ import annotations

import fnmatch
import os
import shlex
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..bags import qualify_topic
from ..physics.safe_yaml import UntrustedFileError, read_yaml_file
from ..twin.names import ANGLE_TOPIC, AXIAL_TOPIC, DEFAULT_PRESET
from .errors import NoBagsFound, SealsFileError

__all__ = ["Seal", "load_seals", "find_bags", "BAG_SUFFIXES"]

#: File suffixes of bags given bare (not inside a rosbag2 folder with metadata.yaml).
BAG_SUFFIXES = (".mcap", ".db3", ".bag")
_SEAL_KEYS = ("id", "preset", "seal_file", "namespace", "axial_topic", "angle_topic",
              "no_angle", "bags")


@dataclass(frozen=True)
class Seal:
    """One seal of the fleet: where its measurements are recorded and which model it is.

    ``axial_topic``/``angle_topic`` are what :func:`seal_monitor.bags.analyze.analyze_bag`
    gets (qualified with ``namespace`` when one is given); ``angle_topic`` ``None``:
    axial-only. ``angle_explicit``: the angle topic was named, so a bag without it is an error
    (as ``analyze --angle-topic``) rather than axial-only. ``bag_globs``: file-name patterns
    restricting the bags this seal is looked for in (empty: every bag).
    """

    seal_id: str
    preset: str = ""
    seal_file: str = ""
    namespace: str = ""
    axial_topic: str = AXIAL_TOPIC
    angle_topic: str | None = ANGLE_TOPIC
    angle_explicit: bool = False
    bag_globs: tuple[str, ...] = field(default_factory=tuple)

    def analyze_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``analyze_bag`` for this seal (the ``analyze`` options)."""
        return {"preset": self.preset, "seal_file": self.seal_file,
                "axial_topic": self.axial_topic, "angle_topic": self.angle_topic,
                "angle_explicit": self.angle_explicit}

    def wants(self, bag: str | os.PathLike[str]) -> bool:
        """Whether this seal is looked for in ``bag`` (its ``bags`` globs, on the file name)."""
        if not self.bag_globs:
            return True
        name = Path(bag).name
        return any(fnmatch.fnmatch(name, g) for g in self.bag_globs)

    def command_line(self, bag: str, axial: str | None = None) -> str:
        """The ``seal-monitor analyze`` command line giving this seal's analysis of ``bag``
        (``axial``: the topic the fleet resolved, default this seal's)."""
        parts = ["seal-monitor", "analyze", bag]
        parts += ["--seal-file", self.seal_file] if self.seal_file else ["--preset", self.preset]
        parts += ["--axial-topic", axial or self.axial_topic]
        if self.angle_topic is None:
            parts.append("--no-angle")
        elif self.angle_explicit or self.angle_topic != ANGLE_TOPIC:
            parts += ["--angle-topic", self.angle_topic]
        return " ".join(shlex.quote(p) for p in parts)


def _text(where: str, key: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise SealsFileError(f"{where}: {key} must be a non-empty string, got {value!r}")
    return value.strip()


def _seal_items(raw: Any, where: str) -> list[dict[str, Any]]:
    if isinstance(raw, Mapping):
        items = []
        for sid, body in raw.items():
            body = {} if body is None else body
            if not isinstance(body, Mapping):
                raise SealsFileError(f"{where}: seals.{sid} must be a mapping")
            items.append({"id": str(sid), **body})
        return items
    if isinstance(raw, list):
        for k, body in enumerate(raw):
            if not isinstance(body, Mapping):
                raise SealsFileError(f"{where}: seals[{k}] must be a mapping")
        return [dict(b) for b in raw]
    raise SealsFileError(f"{where}: 'seals' must be a list or a mapping of seals")


def _make_seal(item: Mapping[str, Any], defaults: Mapping[str, Any], base: Path,
               where: str) -> Seal:
    unknown = sorted(set(item) - set(_SEAL_KEYS))
    if unknown:
        raise SealsFileError(f"{where}: unknown key(s) {', '.join(unknown)} "
                             f"(known: {', '.join(_SEAL_KEYS)})")
    sid = _text(where, "id", item.get("id"))
    where = f"{where} (seal {sid})"
    own_model = "preset" in item or "seal_file" in item
    merged = {**defaults, **item} if not own_model else {
        **{k: v for k, v in defaults.items() if k not in ("preset", "seal_file")}, **item}
    if merged.get("preset") and merged.get("seal_file"):
        raise SealsFileError(f"{where}: give preset or seal_file, not both")
    preset = _text(where, "preset", merged["preset"]) if merged.get("preset") else ""
    seal_file = ""
    if merged.get("seal_file"):
        p = Path(_text(where, "seal_file", merged["seal_file"])).expanduser()
        seal_file = str(p if p.is_absolute() else (base / p).resolve())
    if not preset and not seal_file:
        preset = DEFAULT_PRESET
    ns = merged.get("namespace") or ""
    if not isinstance(ns, str):
        raise SealsFileError(f"{where}: namespace must be a string, got {ns!r}")
    try:
        axial_name = merged.get("axial_topic") or AXIAL_TOPIC
        axial = qualify_topic(axial_name, ns) if ns else axial_name
        angle_explicit = bool(merged.get("angle_topic"))
        if merged.get("no_angle"):
            angle = None
        else:
            angle_name = merged.get("angle_topic") or ANGLE_TOPIC
            angle = qualify_topic(angle_name, ns) if ns else angle_name
    except (ValueError, TypeError) as err:
        raise SealsFileError(f"{where}: {err}") from None
    globs = merged.get("bags") or ()
    if isinstance(globs, str):
        globs = (globs,)
    if not all(isinstance(g, str) for g in globs):
        raise SealsFileError(f"{where}: bags must be a list of file-name globs")
    return Seal(seal_id=sid, preset=preset, seal_file=seal_file, namespace=ns,
                axial_topic=axial, angle_topic=angle, angle_explicit=angle_explicit,
                bag_globs=tuple(globs))


def load_seals(path: str | os.PathLike[str], *, check_models: bool = True) -> list[Seal]:
    """Read the seals file at ``path`` (format: the module docstring).

    ``check_models``: load every preset / seal file once (a bad one is reported before any bag
    is read). Raises :class:`SealsFileError` naming the file, the seal and the problem.
    """
    p = Path(path)
    where = str(p)
    try:
        doc = read_yaml_file(p, what="seals file")
    except UntrustedFileError as err:
        raise SealsFileError(f"{where}: {err}") from None
    except OSError as err:
        raise SealsFileError(f"{where}: {err.strerror or err}") from None
    except yaml.YAMLError as err:
        raise SealsFileError(f"{where}: not valid YAML: {err}") from None
    if not isinstance(doc, Mapping) or "seals" not in doc:
        raise SealsFileError(f"{where}: expected a mapping with a 'seals' list")
    extra = sorted(set(doc) - {"seals", "defaults"})
    if extra:
        raise SealsFileError(f"{where}: unknown top-level key(s) {', '.join(map(str, extra))}")
    defaults = doc.get("defaults") or {}
    if not isinstance(defaults, Mapping):
        raise SealsFileError(f"{where}: defaults must be a mapping")
    bad = sorted(set(defaults) - set(_SEAL_KEYS) - {"id"}) + (["id"] if "id" in defaults else [])
    if bad:
        raise SealsFileError(f"{where}: defaults cannot set {', '.join(bad)}")
    items = _seal_items(doc["seals"], where)
    if not items:
        raise SealsFileError(f"{where}: no seal listed")
    seals = [_make_seal(it, defaults, p.parent, f"{where}: seals[{k}]")
             for k, it in enumerate(items)]
    seen: dict[str, int] = {}
    for k, s in enumerate(seals):
        if s.seal_id in seen:
            raise SealsFileError(f"{where}: seal id {s.seal_id} is listed twice")
        seen[s.seal_id] = k
    topics: dict[tuple[str, tuple[str, ...]], str] = {}
    for s in seals:
        key = (s.axial_topic, s.bag_globs)
        if key in topics:
            raise SealsFileError(f"{where}: seals {topics[key]} and {s.seal_id} both read "
                                 f"{s.axial_topic} in the same bags")
        topics[key] = s.seal_id
    if check_models:
        _check_models(seals, where)
    return seals


def _check_models(seals: Iterable[Seal], where: str) -> None:
    from ..twin.monitor import load_spec

    for s in seals:
        try:
            load_spec(s.preset if not s.seal_file else "", s.seal_file)
        except (ValueError, OSError, KeyError) as err:
            what = s.seal_file or f"preset {s.preset}"
            raise SealsFileError(f"{where}: seal {s.seal_id}: {what}: {err}") from None


def find_bags(paths: Sequence[str | os.PathLike[str]]) -> tuple[list[Path], list[Path]]:
    """The bags under ``paths``, in a stable order, and the paths that do not exist.

    A path is a bag when it is a folder holding ``metadata.yaml`` (a rosbag2 bag) or a file
    ending in ``.mcap``, ``.db3`` or ``.bag``; any other folder is searched recursively (a
    bag's own folder is not searched further). A file named explicitly is taken as a bag
    whatever its suffix (``analyze`` then says what it is). Raises :class:`NoBagsFound` when
    nothing at all is found.
    """
    found: list[Path] = []
    missing: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if not p.exists():
            missing.append(p)
        elif p.is_file() or (p / "metadata.yaml").is_file():
            found.append(p)
        else:
            found.extend(_walk(p))
    unique = list(dict.fromkeys(found))
    if not unique and not missing:
        raise NoBagsFound(f"no bag found in {', '.join(str(p) for p in paths)} (a bag is a "
                          "folder with metadata.yaml, or a .mcap/.db3/.bag file)")
    return unique, missing


def _walk(root: Path) -> list[Path]:
    out: list[Path] = []
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        d = Path(dirpath)
        dirnames.sort()
        keep = []
        for name in dirnames:
            if name.startswith("."):
                continue  # hidden: e.g. a bag being written
            if (d / name / "metadata.yaml").is_file():
                out.append(d / name)
            else:
                keep.append(name)
        dirnames[:] = keep
        out.extend(d / f for f in sorted(filenames)
                   if f.endswith(BAG_SUFFIXES) and not f.startswith("."))
    return out
