"""Property-based reliability tests of the twin's input handling (no ROS): random and hostile
Waveform streams and seal files. Invariants: no exception escapes, every received sample is
processed or counted rejected (or still queued), outputs are finite where the input was good.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from seal_monitor.physics.presets import PresetError, parse_spec
from seal_monitor.twin.monitor import ANGLE, AXIAL, MonitorConfig, SealMonitor, load_spec

FS = 20000.0
T0 = 500.0
SETTINGS = settings(max_examples=40, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SPECIALS = [math.nan, math.inf, -math.inf, 1.0, -1.0, 1e300, 5e-3, -5e-3, 0.0]


@pytest.fixture(scope="module")
def specs():
    return {p: load_spec(p) for p in ("n370", "contact_compressor")}


@st.composite
def block(draw, channel: str):
    """One hostile-or-not block: (kind, t0 offset in samples, rate, samples)."""
    n = draw(st.integers(0, 160))
    kind = draw(st.sampled_from(["good", "good", "good", "specials", "rate", "stamp",
                                 "dup", "back", "gap", "huge"]))
    amp = draw(st.sampled_from([1e-6, 5e-6, 2e-5])) if channel == AXIAL else 2e-5
    f = draw(st.sampled_from([60.0, 130.0, 870.0]))
    x = amp * np.sin(2 * np.pi * f * np.arange(n) / FS + draw(st.floats(0, 6.28)))
    rate = FS
    if kind == "specials" and n:
        idx = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=5))
        for i in idx:
            x[i] = draw(st.sampled_from(SPECIALS))
    elif kind == "rate":
        rate = draw(st.sampled_from([0.0, -FS, math.nan, math.inf, 2 * FS, 1e-300]))
    elif kind == "huge":
        x = np.zeros(2001)
    return kind, n, rate, x


def drive(m: SealMonitor, ops, use_angle: bool):
    """Feed the ops; track what was good to check finiteness. Returns outputs and the
    stamps of samples that were good, in sequence, and fed in order."""
    outs = []
    pos = {AXIAL: 0, ANGLE: 0}
    stamp_ofs = {AXIAL: 0.0, ANGLE: 0.0}
    clock = 0.0
    for channel, (kind, n, rate, x) in ops:
        if channel == ANGLE and not use_angle:
            continue
        k0 = pos[channel]
        t0 = T0 + stamp_ofs[channel] + k0 / FS
        if kind == "stamp":
            t0 = math.nan
        elif kind == "dup":
            t0 = T0 + stamp_ofs[channel] + max(k0 - n, 0) / FS
        elif kind == "back":
            stamp_ofs[channel] -= 0.7
            t0 = T0 + stamp_ofs[channel] + k0 / FS
        elif kind == "gap":
            stamp_ofs[channel] += 0.01
            t0 = T0 + stamp_ofs[channel] + k0 / FS
        clock += 0.01
        if channel == AXIAL:
            outs += m.push_axial(t0, rate, x, clock_s=clock, defer=bool(n % 2))
        else:
            outs += m.push_angle(t0, rate, x, clock_s=clock, defer=bool(n % 2))
        if kind not in ("dup",) and math.isfinite(rate) and rate == FS:
            pos[channel] = k0 + len(x)
        if n % 3 == 0:
            m.tick(T0 + stamp_ofs[AXIAL] + pos[AXIAL] / FS, clock_s=clock)
            outs += m.process(max_wall_s=0.01)
    outs += m.flush()
    return outs


def check_invariants(m: SealMonitor, outs, n_axial_blocks: int) -> None:
    assert m.internal_errors == 0, list(m.notes)
    d = m.diagnostics()
    for ch in (AXIAL, ANGLE):
        c = d[ch]
        assert c["accounted"], (ch, c)
        assert c["samples_queued"] == 0  # flushed
    assert len(outs) == n_axial_blocks  # one output per axial input block
    proc = 0
    for o in outs:
        good = np.isfinite(o.gap_m)
        # processed <=> a finite prediction; everything else is counted rejected
        assert int(good.sum()) == o.samples_in - o.samples_rejected
        proc += int(good.sum())
        # one value per input sample (an oversize block, refused whole, gets none)
        assert o.gap_m.size == (o.samples_in if o.samples_in <= 2000 else 0)
    assert proc == d[AXIAL]["samples_processed"]
    for k in ("equilibrium_gap_m", "reinitialisations", "model_faults"):
        assert d["twin"][k] is not None


@SETTINGS
@given(ops=st.lists(st.tuples(st.sampled_from([AXIAL, AXIAL, ANGLE]),
                              st.deferred(lambda: block(AXIAL))), min_size=1, max_size=10),
       preset=st.sampled_from(["n370", "contact_compressor"]),
       use_angle=st.booleans(), chunk=st.sampled_from([17, 64, 2048]))
def test_hostile_streams_never_break_the_monitor(specs, ops, preset, use_angle, chunk):
    m = SealMonitor(specs[preset], MonitorConfig(use_angle=use_angle, chunk_samples=chunk,
                                                 max_block_samples=2000, stale_s=0.05))
    outs = drive(m, ops, use_angle)
    n_axial = sum(1 for ch, _ in ops if ch == AXIAL)
    check_invariants(m, outs, n_axial)


@SETTINGS
@given(sizes=st.lists(st.integers(1, 300), min_size=1, max_size=8),
       amp=st.sampled_from([1e-6, 1e-5, 4e-5]), preset=st.sampled_from(["n370",
                                                                       "contact_compressor"]))
def test_good_streams_give_finite_outputs_whatever_the_blocks(specs, sizes, amp, preset):
    """Good input in arbitrary blocks: every sample processed, finite, no alarm of the
    input channels, and the same gap as one single block."""
    n = sum(sizes)
    k = np.arange(n, dtype=float)
    z = amp * np.sin(2 * np.pi * 130 * k / FS) + 0.2 * amp * np.sin(2 * np.pi * 870 * k / FS)
    m = SealMonitor(specs[preset], MonitorConfig(use_angle=False))
    outs, i = [], 0
    for s in sizes:
        outs += m.push_axial(T0 + i / FS, FS, z[i:i + s])
        i += s
    outs += m.flush()
    g = np.concatenate([o.gap_m for o in outs])
    assert np.isfinite(g).all()
    ref = SealMonitor(specs[preset], MonitorConfig(use_angle=False))
    g1 = np.concatenate([o.gap_m for o in ref.push_axial(T0, FS, z) + ref.flush()])
    np.testing.assert_array_equal(g, g1)
    ev = [e.alarm_id for o in outs for e in o.events] + [e.alarm_id for e in m.take_events()]
    assert not [a for a in ev if a.startswith(("SENSOR_FAULT", "MODEL_FAULT"))], ev
    check_invariants(m, outs, len(sizes))


# ---------------------------------------------------------------------------- seal files
MUTATIONS = ("drop", "negative", "times_1e6", "times_1e-6", "string", "none", "list", "nan")


def _leaves(d, prefix=""):
    for k, v in d.items():
        key = f"{prefix}{k}"
        if k in ("sources", "description"):
            continue
        if isinstance(v, dict):
            yield from _leaves(v, key + ".")
        else:
            yield key


def _mutate(data: dict, key: str, how: str) -> None:
    parts = key.split(".")
    cur = data
    for p in parts[:-1]:
        cur = cur[p]
    leaf = parts[-1]
    v = cur[leaf]
    if how == "drop":
        del cur[leaf]
    elif how == "string":
        cur[leaf] = "twelve"
    elif how == "none":
        cur[leaf] = None
    elif how == "list":
        cur[leaf] = [1, 2]
    elif isinstance(v, (int, float)) and not isinstance(v, bool):
        cur[leaf] = {"negative": -abs(v) - 1.0, "times_1e6": v * 1e6, "times_1e-6": v * 1e-6,
                     "nan": math.nan}[how]
    else:
        cur[leaf] = -1.0


@SETTINGS
@given(preset=st.sampled_from(["n370", "nc63", "contact_compressor"]), data=st.data())
def test_mutated_seal_files_are_refused_naming_the_key_or_work(specs, preset, data):
    """A seal file with a key dropped, negative, off by a unit factor, of the wrong type:
    either refused with a PresetError that names a key, or a monitor that runs."""
    raw = copy.deepcopy(load_spec(preset).data)
    keys = sorted(_leaves(raw))
    muts = data.draw(st.lists(st.tuples(st.sampled_from(keys), st.sampled_from(MUTATIONS)),
                              min_size=1, max_size=2, unique_by=lambda t: t[0]))
    for key, how in muts:
        try:
            _mutate(raw, key, how)
        except (KeyError, TypeError):
            pass  # an earlier mutation removed the parent
    try:
        spec = parse_spec(raw, "fuzzed.yaml")
        m = SealMonitor(spec, MonitorConfig(use_angle=False))
    except PresetError as exc:
        assert exc.key and str(exc).startswith("fuzzed.yaml: ")
        return
    z = 2e-6 * np.sin(2 * np.pi * 100 * np.arange(200) / FS)
    out = m.push_axial(T0, FS, z)[0]
    assert m.internal_errors == 0
    assert np.isfinite(out.gap_m).sum() == out.samples_in - out.samples_rejected


@pytest.mark.parametrize("text, key", [
    ("name: x\nmodel: three_mass\n", "face"),
    ("!!python/object/apply:os.system ['touch /tmp/seal_monitor_pwned']\n", "seal_file"),
    ("name: x\nmodel: warp_drive\n", "model"),
    ("- just\n- a list\n", "(top level)"),
])
def test_bad_seal_files_are_refused_with_the_key(tmp_path, text, key):
    from seal_monitor.physics.presets import load_seal_file

    p = tmp_path / "seal.yaml"
    p.write_text(text)
    with pytest.raises(PresetError) as exc:
        load_seal_file(p)
    assert exc.value.key.startswith(key), exc.value
    assert not (tmp_path / "seal_monitor_pwned").exists()


def test_unit_slip_and_negative_mass_name_the_key(tmp_path):
    from seal_monitor.physics.presets import load_seal_file

    data = copy.deepcopy(load_spec("n370").data)
    data["rotor_ring"]["mass_kg"] = -3.82
    (tmp_path / "neg.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(PresetError, match="rotor_ring.mass_kg"):
        load_seal_file(tmp_path / "neg.yaml")
    data["rotor_ring"]["mass_kg"] = 3.82
    data["face"]["r_outer_m"] = 112.5  # mm given where m is expected
    (tmp_path / "mm.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(PresetError, match="face.r_outer_m"):
        load_seal_file(tmp_path / "mm.yaml")
