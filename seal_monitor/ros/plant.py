"""Many seals, one process: ``seal-monitor node --seals plant.yaml``.

A compressor carries two to four seals. The plant file lists them; each becomes a
:class:`~seal_monitor.ros.node.SealMonitorNode` in its own namespace, with its own parameters
(preset or seal file, probes, setpoints, state file), and all of them spin in one
single-threaded executor (:func:`~seal_monitor.ros.node.run_nodes`, the same loop as one
node: SIGINT/SIGTERM stop them all, each writing its state file, exit 0).

The file (``seal_monitor/params/tandem_example.yaml`` is a complete example)::

    defaults:                 # parameters every seal takes unless its own entry says otherwise
      preset: n370
      axial: {nominal_rate_hz: 20000.0}
    seals:
      - namespace: /k1/de     # required, distinct per seal
        params_file: n370.yaml   # optional: a ROS parameter file ("/**: ros__parameters:")
        parameters:           # the node's parameters (docs/node.md), nested or dotted
          seal_id: k1_de
          alarms: {LOW_GAP: {DANGER: {setpoint: 0.3}}}

Per seal the values come from, lowest first: the ``--ros-args`` of the command line (they
apply to every seal), ``defaults``, the seal's ``params_file``, its ``parameters``. Relative
paths (``params_file``, and the parameters ``seal_file`` and ``state_file``) are taken from
the plant file's folder; a ``params_file`` that is not found there is looked up among the
shipped ones. Every value goes through the node's own checks (:func:`.params.checked_value`,
then the node's start-up), and a bad one refuses the start with one line naming the seal and
the key (exit 2), as a bad parameter of one node does.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rclpy.parameter import Parameter

from ..physics.safe_yaml import UntrustedFileError, read_yaml_file
from ..twin.names import NODE_NAME
from .errors import StartupError
from .node import (
    EXIT_BAD_CONFIG,
    STARTUP_ERRORS,
    NodeBuilder,
    SealMonitorNode,
    run_nodes,
    startup_message,
)
from .params import SEAL_ID_RE, checked_value

__all__ = ["SealEntry", "load_plant", "build_plant", "main", "PLANT_KEYS", "SEAL_KEYS",
           "SHIPPED_PARAMS_DIR"]

#: Keys of the plant file's top level and of one seal's entry.
PLANT_KEYS = ("defaults", "seals")
SEAL_KEYS = ("namespace", "params_file", "parameters")
#: Where the shipped parameter files are (a ``params_file`` not found beside the plant file).
SHIPPED_PARAMS_DIR = Path(__file__).resolve().parents[1] / "params"
_PATH_PARAMS = ("seal_file", "state_file")


@dataclass
class SealEntry:
    """One seal of the plant: its namespace and its parameters (flat names, checked
    values)."""

    namespace: str
    parameters: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """How messages name the seal: its seal_id and namespace."""
        sid = self.parameters.get("seal_id")
        return f"{sid} ({self.namespace})" if sid else self.namespace


def _flatten(d: Any, where: str, prefix: str = "") -> dict[str, Any]:
    """Nested parameter mappings as dotted names (``axial: {scale: 1e-6}`` ->
    ``axial.scale``)."""
    if not isinstance(d, dict):
        raise StartupError(f"{where}: expected a mapping of parameters, got {d!r}")
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, where, name + "."))
        else:
            out[name] = v
    return out


def _read_yaml(path: Path, what: str) -> Any:
    try:
        return read_yaml_file(path, what=what)
    except UntrustedFileError as exc:
        raise StartupError(f"{what} {path}: {exc}") from None
    except OSError as exc:
        raise StartupError(f"{what} {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" line {mark.line + 1}" if mark is not None else ""
        raise StartupError(f"{what} {path}:{at} not valid YAML") from None


def _params_file(value: Any, folder: Path, namespace: str, where: str) -> dict[str, Any]:
    """The parameters a ROS parameter file gives this seal's node: its ``/**`` section,
    then the sections named for the node (``seal_monitor``, ``<ns>/seal_monitor``)."""
    if not isinstance(value, str) or not value:
        raise StartupError(f"{where}: params_file: expected a file name, got {value!r}")
    path = folder / value
    if not path.is_file() and (SHIPPED_PARAMS_DIR / value).is_file():
        path = SHIPPED_PARAMS_DIR / value
    doc = _read_yaml(path, f"{where}: params_file")
    if not isinstance(doc, dict):
        raise StartupError(f"{where}: params_file {path}: not a ROS parameter file")
    fqn = f"{namespace.rstrip('/')}/{NODE_NAME}"
    out: dict[str, Any] = {}
    for section in ("/**", NODE_NAME, fqn.lstrip("/"), fqn):
        body = doc.get(section)
        if isinstance(body, dict) and "ros__parameters" in body:
            out.update(_flatten(body["ros__parameters"], f"{where}: params_file {path}"))
    return out


def _check_namespace(ns: Any, where: str) -> str:
    if not isinstance(ns, str) or not ns.startswith("/") or ns == "/" or ns.endswith("/"):
        raise StartupError(f"{where}: namespace: expected an absolute ROS namespace such as "
                           f"/train_a/k1_de, got {ns!r}")
    for part in ns[1:].split("/"):
        if not part or not (part[0].isalpha() or part[0] == "_") or not all(
                c.isalnum() or c == "_" for c in part):
            raise StartupError(f"{where}: namespace {ns!r}: each part must be letters, "
                               "digits and _, not starting with a digit")
    return ns


def _checked(params: dict[str, Any], folder: Path, where: str) -> dict[str, Any]:
    out = {}
    for name, v in params.items():
        try:
            v = checked_value(name, v)
        except StartupError as exc:
            raise StartupError(f"{where}: {exc}") from None
        if name in _PATH_PARAMS and v and v != "none" and not os.path.isabs(v):
            v = str(folder / v) + ("/" if v.endswith("/") else "")
        out[name] = v
    return out


def load_plant(path: str | os.PathLike[str]) -> list[SealEntry]:
    """The seals of plant file ``path``, every value checked; :class:`StartupError` (one
    line naming the seal and the key) when anything is wrong."""
    path = Path(path)
    doc = _read_yaml(path, "--seals")
    top = f"--seals {path}"
    if not isinstance(doc, dict):
        raise StartupError(f"{top}: expected a mapping with 'seals' (a list of seals)")
    unknown = sorted(set(doc) - set(PLANT_KEYS))
    if unknown:
        raise StartupError(f"{top}: unknown key {unknown[0]!r} (keys: {', '.join(PLANT_KEYS)})")
    folder = path.resolve().parent
    defaults = _checked(_flatten(doc.get("defaults") or {}, f"{top}: defaults"), folder,
                        f"{top}: defaults")
    seals = doc.get("seals")
    if not isinstance(seals, list) or not seals:
        raise StartupError(f"{top}: seals: expected a list of one or more seals")
    entries: list[SealEntry] = []
    for i, raw in enumerate(seals):
        where = f"{top}: seal #{i + 1}"
        if not isinstance(raw, dict):
            raise StartupError(f"{where}: expected a mapping with namespace and parameters")
        own = raw.get("parameters") or {}
        if isinstance(own, dict) and isinstance(own.get("seal_id"), str):
            where = f"{top}: seal {own['seal_id']}"
        unknown = sorted(set(raw) - set(SEAL_KEYS))
        if unknown:
            raise StartupError(f"{where}: unknown key {unknown[0]!r} (keys: "
                               f"{', '.join(SEAL_KEYS)}; the node's parameters go under "
                               "'parameters')")
        ns = _check_namespace(raw.get("namespace"), where)
        params = dict(defaults)
        if raw.get("params_file") is not None:
            params.update(_checked(_params_file(raw["params_file"], folder, ns, where), folder,
                                   where))
        params.update(_checked(_flatten(own, f"{where}: parameters"), folder, where))
        sid = params.get("seal_id", "seal")
        if not SEAL_ID_RE.match(sid):
            raise StartupError(f"{where}: parameter seal_id {sid!r}: use 1-64 letters, "
                               "digits, _ or -")
        entry = SealEntry(ns, params)
        for other in entries:
            if other.namespace == ns:
                raise StartupError(f"{where}: namespace {ns} is also seal "
                                   f"{other.label}'s (one namespace per seal)")
            if other.parameters.get("seal_id", "seal") == sid:
                raise StartupError(f"{where}: parameter seal_id {sid!r} is also seal "
                                   f"{other.label}'s (one seal_id per seal)")
        entries.append(entry)
    return entries


def _build_one(entry: SealEntry) -> SealMonitorNode:
    overrides = [Parameter(k, value=v) for k, v in entry.parameters.items()]
    node = SealMonitorNode(namespace=entry.namespace, parameter_overrides=overrides)
    undeclared = [k for k in entry.parameters if not node.has_parameter(k)]
    if undeclared:
        node.destroy_node()
        raise StartupError(f"parameter {undeclared[0]}: not a parameter of this seal's node "
                           "(alarm setpoints: alarms.<KIND>.<LEVEL>.<field>, see "
                           "seal-monitor presets --show)")
    return node


def build_plant(entries: list[SealEntry], label: str = "--seals") -> NodeBuilder:
    """The builder :func:`run_nodes` takes: one node per entry, in order; a seal that cannot
    start raises :class:`StartupError` naming it (and its key)."""
    def build(nodes: list[SealMonitorNode]) -> None:
        for entry in entries:
            try:
                nodes.append(_build_one(entry))
            except STARTUP_ERRORS as exc:
                raise StartupError(f"{label}: seal {entry.label}: "
                                   f"{startup_message(exc)}") from None
    return build


def _global_namespace(ros_args: list[str]) -> str | None:
    """A ``__ns`` remap on the command line (it would put every seal in one namespace)."""
    for a in ros_args:
        if a.startswith("__ns:=") or a.startswith(f"{NODE_NAME}:__ns:="):
            return a
    return None


def main(seals_file: str, ros_args: list[str] | None = None) -> int:
    """Run every seal of ``seals_file`` in one process until SIGINT/SIGTERM (exit 0, every
    state file written); a bad plant file: one line on stderr, exit 2."""
    ros_args = list(ros_args or [])
    remap = _global_namespace(ros_args)
    if remap:
        print(f"seal_monitor: cannot start: --seals gives each seal its namespace: drop "
              f"'-r {remap}' from the ROS arguments", file=sys.stderr)
        return EXIT_BAD_CONFIG
    try:
        entries = load_plant(seals_file)
    except StartupError as exc:
        print(f"seal_monitor: cannot start: {exc}", file=sys.stderr)
        return EXIT_BAD_CONFIG
    return run_nodes(ros_args, build_plant(entries, f"--seals {seals_file}"))
