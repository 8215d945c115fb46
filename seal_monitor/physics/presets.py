"""Seal presets: data files (YAML, SI units) describing a seal, validated and built into a
:class:`~seal_monitor.physics.chain.ChainModel`.

Model types (the paper's seals as configurations of one chain):

- ``contact_single``: contact seal, stator ring pressed on the rotor face (Table 1).
- ``gas_single``: single-mass dry gas seal, stator ring on springs and O-ring (Fig. 4).
- ``two_mass``: dry gas seal, spring-loaded ring + stator ring via an O-ring (Fig. 5).
- ``three_mass``: dry gas seal with a flexibly mounted rotor ring (Fig. 8).

Every number in a preset file has its source under ``sources:`` (docs/presets.md lists them).
Files are loaded with :func:`.safe_yaml.load_yaml`: PyYAML's safe loader (no tags that execute
code) with aliases and deep nesting refused, read from regular files only (a FIFO or device
never blocks or streams), at most :data:`MAX_SEAL_FILE_BYTES`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

from .chain import (
    ChainModel,
    Contact,
    Friction,
    GasFilmElement,
    Interface,
    Linear,
    Ring,
)
from .errors import PresetError
from .safe_yaml import (
    UntrustedFileError,
    YamlRefused,
    decode_utf8,
    load_yaml,
    read_regular_file,
)

PRESET_DIR = Path(__file__).resolve().parent.parent / "presets"
MODEL_TYPES = ("contact_single", "gas_single", "two_mass", "three_mass")
#: Largest seal file read [bytes] (the shipped ones are 2-8 KB).
MAX_SEAL_FILE_BYTES = 1 << 20


# Physical ranges (SI) used to catch unit slips (um given where m is expected, ...).
RANGES: dict[str, tuple[float, float]] = {
    "_m": (1e-9, 2.0),
    "radius_m": (1e-3, 2.0),
    "mass_kg": (1e-3, 200.0),
    "_n_per_m": (1.0, 1e13),
    "_n_s_per_m": (0.0, 1e9),
    "_n": (0.0, 1e7),
    "_pa": (1e3, 1e9),
    "_k": (150.0, 1500.0),
    "_rpm": (0.0, 2e5),
    "_deg": (0.1, 89.9),
}


def _range_for(key: str) -> tuple[float, float] | None:
    if key.startswith("r_") and key.endswith("_m"):
        return RANGES["radius_m"]
    for suffix in ("_n_s_per_m", "_n_per_m", "mass_kg", "_pa", "_rpm", "_deg"):
        if key.endswith(suffix):
            return RANGES[suffix]
    if key.endswith("_k") and "temperature" in key:
        return RANGES["_k"]
    if key.endswith("_n"):
        return RANGES["_n"]
    if key.endswith("_m"):
        return RANGES["_m"]
    return None


@dataclass(frozen=True)
class SealSpec:
    """A validated seal description (the parsed preset file)."""

    name: str
    model_type: str
    data: dict[str, Any]
    source: str

    def get(self, dotted: str, default: Any = None) -> Any:
        """Value at a dotted key ("rotor_ring.mass_kg"), or default."""
        cur: Any = self.data
        for part in dotted.split("."):
            if not isinstance(cur, dict) or part not in cur:
                return default
            cur = cur[part]
        return cur

    def req(self, dotted: str) -> float:
        """Required finite number at a dotted key, range-checked by its unit suffix."""
        v = self.get(dotted)
        if v is None:
            raise PresetError(dotted, "missing", self.source)
        return _number(dotted, v, self.source)

    def opt(self, dotted: str, default: float) -> float:
        v = self.get(dotted)
        return default if v is None else _number(dotted, v, self.source)


def _number(key: str, v: Any, source: str) -> float:
    if isinstance(v, str):
        # YAML 1.1 reads 5.0e8 (no exponent sign) as a string: accept plain numeric text
        try:
            v = float(v.strip())
        except ValueError:
            raise PresetError(key, f"must be a number in SI units, got {v!r}", source) from None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise PresetError(key, f"must be a number, got {v!r}", source)
    x = float(v)
    if not math.isfinite(x):
        raise PresetError(key, "must be finite", source)
    leaf = key.rsplit(".", 1)[-1]
    if leaf == "restitution" and not 0.0 <= x <= 1.0:
        raise PresetError(key, f"must be between 0 and 1 (a coefficient of restitution), "
                          f"got {x:g}", source)
    rng = _range_for(leaf)
    if rng is not None:
        lo, hi = rng
        if x < 0:
            raise PresetError(key, f"must not be negative (got {x:g})", source)
        if not (lo <= x <= hi) and not (x == 0.0 and lo == 0.0):
            raise PresetError(
                key, f"{x:g} is outside the physical range {lo:g}..{hi:g} (SI units; "
                f"a unit slip such as um or mm given where m is expected?)", source)
    return x


def list_presets() -> list[str]:
    """Names of the shipped presets."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))


def preset_path(name: str) -> Path:
    """Path of a shipped preset file; PresetError for an unknown name."""
    p = PRESET_DIR / f"{name}.yaml"
    if not p.is_file():
        raise PresetError("preset", f"unknown preset {name!r}; known: {', '.join(list_presets())}")
    return p


def load_seal_file(path: str | Path) -> SealSpec:
    """Parse and validate a seal file (YAML, safe loader)."""
    p = Path(path)
    try:
        raw = read_regular_file(p, MAX_SEAL_FILE_BYTES, what="seal file")
        text = decode_utf8(raw, what="seal file")
    except UntrustedFileError as exc:
        raise PresetError("seal_file", f"cannot read {p}: {exc}") from None
    except OSError as exc:
        raise PresetError("seal_file", f"cannot read {p}: {exc.strerror or exc}") from None
    try:
        data = load_yaml(text)
    except YamlRefused as exc:
        raise PresetError(exc.key or "seal_file", f"not accepted: {exc}", str(p)) from None
    except yaml.YAMLError as exc:
        raise PresetError("seal_file", f"not valid (safe) YAML: {exc}", str(p)) from exc
    return parse_spec(data, str(p))


@lru_cache(maxsize=32)
def load_preset(name: str) -> SealSpec:
    """A shipped preset by name (see list_presets())."""
    return load_seal_file(preset_path(name))


def parse_spec(data: Any, source: str = "") -> SealSpec:
    """Validate a parsed seal description and return a SealSpec."""
    if not isinstance(data, dict):
        raise PresetError("(top level)", "a seal file must be a mapping", source)
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise PresetError("name", "missing or not a string", source)
    mt = data.get("model")
    if mt not in MODEL_TYPES:
        raise PresetError("model", f"must be one of {', '.join(MODEL_TYPES)}, got {mt!r}", source)
    spec = SealSpec(name, mt, data, source)
    build_model(spec)  # validates every key the model needs
    return spec


def _tilt_inertia(m: float, ro: float, ri: float) -> float:
    return m * (ro**2 + ri**2) / 4.0


def film_for(spec: SealSpec):
    """The GasFilm (narrow groove theory) of a gas seal spec."""
    from .film import FaceGeometry, GrooveBand, OperatingPoint

    bands_raw = spec.get("face.groove_bands")
    if not isinstance(bands_raw, list) or not bands_raw:
        raise PresetError("face.groove_bands", "a gas seal needs a list of groove bands",
                          spec.source)
    bands = []
    for i, b in enumerate(bands_raw):
        k = f"face.groove_bands.{i}"
        if not isinstance(b, dict):
            raise PresetError(k, "must be a mapping", spec.source)
        sub = SealSpec(spec.name, spec.model_type, {"b": b}, spec.source)
        ratio = sub.req("b.ridge_to_groove")
        bands.append(GrooveBand(
            r_inner_m=sub.req("b.r_inner_m"), r_outer_m=sub.req("b.r_outer_m"),
            angle_rad=math.radians(sub.req("b.angle_deg")), depth_m=sub.req("b.depth_m"),
            groove_fraction=1.0 / (1.0 + ratio),
        ))
    try:
        geom = FaceGeometry(
            r_inner_m=spec.req("face.r_inner_m"), r_outer_m=spec.req("face.r_outer_m"),
            r_balance_m=spec.req("face.r_balance_m"), bands=tuple(bands),
            n_grooves=int(spec.opt("face.n_grooves", 0)),
        )
        op = OperatingPoint(
            p_outer_pa=spec.req("operating_point.p_outer_pa"),
            p_inner_pa=spec.req("operating_point.p_inner_pa"),
            temperature_k=spec.req("operating_point.temperature_k"),
            speed_rad_s=spec.req("operating_point.speed_rpm") * 2 * math.pi / 60.0,
            gas=str(spec.get("operating_point.gas", "air")),
        )
    except (ValueError, TypeError) as exc:
        if isinstance(exc, PresetError):
            raise
        raise PresetError("face/operating_point", str(exc), spec.source) from exc
    return _cached_film(geom, op)


@lru_cache(maxsize=16)
def _cached_film(geom, op):
    from .film import GasFilm

    return GasFilm(geom, op)


def closing_force_for(spec: SealSpec) -> float:
    """Closing force [N]: the file's value, or computed from pressures and radii + springs."""
    v = spec.get("closing_force_n")
    if v is not None and v != "computed":
        return spec.req("closing_force_n")
    from .film import closing_force_n

    film = film_for(spec)
    return float(closing_force_n(film.geometry, film.operating_point,
                                 spec.opt("springs.force_n", 0.0)))


def _gas_face(spec: SealSpec) -> GasFilmElement:
    film = film_for(spec)
    ro = spec.req("face.r_outer_m")
    ri = spec.req("face.r_inner_m")
    ra_s = spec.req("face.stator_ra_m")
    ra_r = spec.req("face.rotor_ra_m")
    sigma = 1.25 * math.hypot(ra_s, ra_r)  # Rq ~ 1.25 Ra (Gaussian surfaces)
    return GasFilmElement(
        film=film, closing_force_n=closing_force_for(spec), r_outer_m=ro, r_inner_m=ri,
        roughness_rms_m=sigma, contact_coefficient_pa=spec.req("face.contact_coefficient_pa"),
        name="film",
    )


def _oring(spec: SealSpec, key: str, rg: float, preload: float) -> tuple:
    k = spec.req(f"{key}.stiffness_n_per_m")
    d = spec.req(f"{key}.damping_n_s_per_m")
    els: list = [Linear.from_geometry(k, d, rg, preload, name="o_ring")]
    fr = spec.opt(f"{key}.friction_n", 0.0)
    if fr > 0:
        els.append(Friction(fr, spec.req(f"{key}.preslip_stiffness_n_per_m"), name="friction"))
    return tuple(els)


def build_model(spec: SealSpec) -> ChainModel:
    """Build the ring chain of a seal spec (SI units); PresetError names a bad key."""
    mt = spec.model_type
    ro = spec.req("face.r_outer_m")
    ri = spec.req("face.r_inner_m")
    if not ro > ri:
        raise PresetError("face.r_outer_m", "must be larger than face.r_inner_m", spec.source)
    rg = math.sqrt((ro**2 + ri**2) / 4.0)  # radius of gyration of the face annulus

    def ring(key: str, label: str) -> Ring:
        m = spec.req(f"{key}.mass_kg")
        return Ring(label, m, _tilt_inertia(m, ro, ri))

    ksp = spec.req("springs.stiffness_n_per_m")
    fsp = spec.opt("springs.force_n", 0.0)
    dsp = spec.opt("springs.damping_n_s_per_m", 0.0)
    springs = Linear.from_geometry(ksp, dsp, rg, fsp, name="springs")
    if mt == "contact_single":
        fcl = spec.req("closing_force_n")
        face = Contact("seat", spec.req("face_contact.stiffness_n_per_m"),
                       spec.opt("face_contact.restitution", 0.3), preload_n=fcl,
                       name="face_contact")
        oring = _oring(spec, "secondary_seal", rg, 0.0)
        # the springs and O-ring share the housing interface; the face carries F_cls
        return ChainModel(
            spec.name, (ring("stator_ring", "stator_ring"),),
            (Interface("face", (face,)), Interface("housing", (springs,) + oring)),
            description=str(spec.get("description", "")),
        )
    face_el = _gas_face(spec)
    fcl = face_el.closing_force_n
    if mt == "gas_single":
        return ChainModel(
            spec.name, (ring("stator_ring", "stator_ring"),),
            (Interface("face", (face_el,)),
             Interface("housing", (springs,) + _oring(spec, "secondary_seal", rg, 0.0))),
            description=str(spec.get("description", "")),
        )
    rings = [ring("stator_ring", "stator_ring"), ring("spring_ring", "spring_ring")]
    ifaces = [
        Interface("face", (face_el,)),
        Interface("o_ring", _oring(spec, "secondary_seal", rg, fsp)),
        Interface("springs", (springs,)),
    ]
    if mt == "two_mass":
        return ChainModel(spec.name, tuple(rings), tuple(ifaces),
                          description=str(spec.get("description", "")))
    # three_mass: rotor ring flexibly mounted between its seat and a second stop
    k0 = spec.req("rotor_ring.mount_stiffness_n_per_m")
    d0 = spec.req("rotor_ring.mount_damping_n_s_per_m")
    hold = spec.req("rotor_ring.hold_force_n")
    if hold <= 0:
        raise PresetError("rotor_ring.hold_force_n", "must be > 0", spec.source)
    if hold >= fcl:
        raise PresetError("rotor_ring.hold_force_n", "must be below the closing force",
                          spec.source)
    mount: list = [
        Linear.from_geometry(k0, d0, rg, 0.0, name="mount"),
        Contact("seat", spec.req("rotor_ring.seat_stiffness_n_per_m"),
                spec.opt("rotor_ring.restitution", 0.5), preload_n=hold, name="seat"),
        Contact("stop", spec.req("rotor_ring.stop_stiffness_n_per_m"),
                spec.opt("rotor_ring.restitution", 0.5),
                clearance_m=spec.req("rotor_ring.stop_clearance_m"), name="stop"),
    ]
    fr0 = spec.opt("rotor_ring.friction_n", 0.0)
    if fr0 > 0:
        mount.append(Friction(fr0, spec.req("rotor_ring.preslip_stiffness_n_per_m"),
                              name="friction"))
    return ChainModel(
        spec.name, (ring("rotor_ring", "rotor_ring"), *rings),
        (Interface("rotor_mount", tuple(mount)), *ifaces),
        description=str(spec.get("description", "")),
    )


def alarm_setpoints(spec: SealSpec) -> dict[str, Any]:
    """The preset's alarm setpoint overrides (mapping as in the file's ``alarms:``)."""
    a = spec.get("alarms", {})
    return dict(a) if isinstance(a, dict) else {}


def describe(spec: SealSpec) -> str:
    """One line: name, model type and the ring masses."""
    model = build_model(spec)
    masses = ", ".join(f"{r.name} {r.mass_kg:g} kg" for r in model.rings)
    return f"{spec.name} ({spec.model_type}): {masses}"
