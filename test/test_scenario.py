"""Tests of seal_monitor.scenario: reproducibility, block invariance, components, validation."""

from __future__ import annotations

import json
import math
import time
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from seal_monitor.bags.scenario import (
    DEFAULT_T0_S,
    FRAME_SAMPLES,
    AngularComponent,
    AxialComponent,
    AxialRunout,
    Scenario,
    generate_blocks,
    generate_samples,
    load_scenario,
    save_scenario,
)


def full(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    blocks = list(generate_blocks(scenario))
    return np.concatenate([b.z0_m for b in blocks]), np.concatenate([b.a0_rad for b in blocks])


def rich(**changes) -> Scenario:
    base = dict(
        duration_s=2.0,
        axial=[AxialComponent(120.0, 50e-6, 0.3), {"freq_hz": 700.0, "amplitude_m": 5e-6}],
        angular=[AngularComponent(120.0, 1e-4)],
        speed_rpm=9000.0,
        runout_axial=[AxialRunout(1, 3e-6), {"order": 2, "amplitude_m": 1e-6, "phase_rad": 1.0}],
        runout_angular=[{"order": 1, "amplitude_rad": 2e-5}],
        noise_axial_m=2e-7,
        noise_angle_rad=3e-6,
        drift_axial_m_s=1e-7,
        drift_angle_rad_s=-1e-6,
        offset_axial_m=1e-6,
        offset_angle_rad=-2e-5,
        ramp_s=0.25,
        seed=42,
        description="test",
    )
    base.update(changes)
    return Scenario(**base)


def test_reproducible_for_a_seed():
    z1, a1 = full(rich())
    z2, a2 = full(rich())
    assert np.array_equal(z1, z2)
    assert np.array_equal(a1, a2)
    z3, a3 = full(rich(seed=43))
    assert not np.array_equal(z1, z3)
    assert not np.array_equal(a1, a3)
    # only the noise depends on the seed
    assert np.std(z1 - z3) == pytest.approx(math.sqrt(2) * 2e-7, rel=0.05)


@pytest.mark.parametrize("block_s", [0.02, 0.0333, 0.001, 0.00005, 0.5, 2.0])
def test_identical_whatever_the_block_length(block_s):
    ref_z, ref_a = full(rich())
    z, a = full(rich(block_s=block_s))
    assert np.array_equal(z, ref_z)
    assert np.array_equal(a, ref_a)


@settings(max_examples=25, deadline=None)
@given(
    block=st.integers(min_value=1, max_value=3 * FRAME_SAMPLES),
    start=st.integers(min_value=0, max_value=3 * FRAME_SAMPLES),
    length=st.integers(min_value=0, max_value=2 * FRAME_SAMPLES),
)
def test_sample_values_do_not_depend_on_how_they_are_cut(block, start, length):
    sc = rich(duration_s=3.0, block_s=block / 20000.0)
    z, a = full(sc)
    zs, as_ = generate_samples(sc, start, start + length)
    n = sc.n_samples
    stop = min(start + length, n)
    if start < n:
        assert np.array_equal(zs[: stop - start], z[start:stop])
        assert np.array_equal(as_[: stop - start], a[start:stop])


def test_extending_the_duration_keeps_earlier_samples():
    z1, a1 = full(rich(duration_s=1.0))
    z2, a2 = full(rich(duration_s=2.0))
    assert np.array_equal(z2[: len(z1)], z1)
    assert np.array_equal(a2[: len(a1)], a1)


def test_blocks_times_and_lengths():
    sc = Scenario(duration_s=1.0, block_s=0.03, t0_s=1000.5)
    blocks = list(generate_blocks(sc))
    assert sc.block_samples == 600
    assert len(blocks) == sc.n_blocks == 34
    assert [len(b.z0_m) for b in blocks[:-1]] == [600] * 33
    assert len(blocks[-1].z0_m) == 20000 - 33 * 600
    for i, b in enumerate(blocks):
        assert b.t0_s == pytest.approx(1000.5 + i * 0.03, abs=1e-9)
        assert b.z0_m.dtype == np.float64 and b.a0_rad.dtype == np.float64
    t0, z, a = blocks[0]  # a block unpacks as (t0_s, z0, a0)
    assert t0 == 1000.5 and len(z) == len(a) == 600
    assert sc.t0_ns == 1000_500_000_000
    assert sc.sample_time_ns(20000) == 1001_500_000_000
    assert Scenario(duration_s=1).t0_s == DEFAULT_T0_S


def test_components_follow_their_formulas():
    rate = 10000.0
    sc = Scenario(
        duration_s=1.0,
        sample_rate_hz=rate,
        axial=[AxialComponent(50.0, 2e-5, 0.5)],
        angular=[AngularComponent(30.0, 1e-4, -0.2)],
        speed_rpm=6000.0,
        runout_axial=[AxialRunout(2, 1e-6, 0.1)],
        drift_axial_m_s=3e-6,
        offset_axial_m=4e-6,
        offset_angle_rad=1e-5,
    )
    z, a = full(sc)
    t = np.arange(sc.n_samples) / rate
    expect_z = (
        4e-6
        + 3e-6 * t
        + 2e-5 * np.sin(2 * np.pi * 50 * t + 0.5)
        + 1e-6 * np.sin(2 * np.pi * 200 * t + 0.1)
    )
    expect_a = 1e-5 + 1e-4 * np.sin(2 * np.pi * 30 * t - 0.2)
    np.testing.assert_allclose(z, expect_z, rtol=0, atol=1e-15)
    np.testing.assert_allclose(a, expect_a, rtol=0, atol=1e-15)


def test_ramp_starts_the_vibration_smoothly():
    sc = Scenario(duration_s=1.0, axial=[AxialComponent(100.0, 1e-5, math.pi / 2)], ramp_s=0.5)
    z, _ = full(sc)
    assert z[0] == 0.0
    assert np.max(np.abs(z[:100])) < 1e-8  # first 5 ms: almost nothing
    assert np.max(np.abs(np.diff(z[:2000]))) < 1e-6  # no step anywhere
    assert np.max(np.abs(z[10000:])) == pytest.approx(1e-5, rel=1e-6)  # full after ramp_s


def test_noise_rms_and_whiteness():
    sc = Scenario(duration_s=2.0, noise_axial_m=1e-6, noise_angle_rad=1e-5, seed=1)
    z, a = full(sc)
    assert np.std(z) == pytest.approx(1e-6, rel=0.02)
    assert np.std(a) == pytest.approx(1e-5, rel=0.02)
    assert abs(np.corrcoef(z[:-1], z[1:])[0, 1]) < 0.02
    assert abs(np.corrcoef(z, a)[0, 1]) < 0.02  # channels independent


def test_long_scenarios_are_streamed_in_bounded_memory():
    sc = Scenario(duration_s=10 * 3600.0, noise_axial_m=1e-7)  # 720 M samples if built whole
    start = time.monotonic()
    gen = generate_blocks(sc)
    first = next(gen)
    assert time.monotonic() - start < 2.0
    assert len(first.z0_m) == 400
    tracemalloc.start()
    for _ in range(500):
        next(gen)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 4 * 2**20


@pytest.mark.parametrize(
    "changes, text",
    [
        ({"duration_s": 0}, "duration_s must be > 0"),
        ({"duration_s": -1}, "duration_s must be > 0"),
        ({"duration_s": float("nan")}, "duration_s must be finite"),
        ({"sample_rate_hz": 0}, "sample_rate_hz must be > 0"),
        ({"sample_rate_hz": -5}, "sample_rate_hz must be > 0"),
        ({"block_s": 0}, "block_s must be > 0"),
        ({"block_s": 2.0}, "longer than duration_s"),
        ({"block_s": 1e-6}, "shorter than one sample"),
        ({"axial": [{"freq_hz": 100, "amplitude_m": -1e-6}]}, "amplitude_m must be >= 0"),
        ({"angular": [{"freq_hz": 100, "amplitude_rad": -1}]}, "amplitude_rad must be >= 0"),
        ({"axial": [{"freq_hz": -1, "amplitude_m": 1e-6}]}, "freq_hz must be >= 0"),
        ({"axial": [{"freq_hz": 10000, "amplitude_m": 1e-6}]}, "Nyquist"),
        ({"angular": [{"freq_hz": 15000, "amplitude_rad": 1e-6}]}, "angular[0]"),
        (
            {"speed_rpm": 60000, "runout_axial": [{"order": 11, "amplitude_m": 1e-6}]},
            "runout_axial[0] (order 11): 11000 Hz is at or above the Nyquist",
        ),
        ({"runout_axial": [{"order": 1, "amplitude_m": 1e-6}]}, "need speed_rpm > 0"),
        (
            {"speed_rpm": 3000, "runout_angular": [{"order": 1.5, "amplitude_rad": 1e-6}]},
            "whole number",
        ),
        ({"speed_rpm": 3000, "runout_axial": [{"order": 0, "amplitude_m": 1}]}, "order must be"),
        ({"noise_axial_m": -1e-9}, "noise_axial_m must be >= 0"),
        ({"noise_angle_rad": float("inf")}, "noise_angle_rad must be finite"),
        ({"ramp_s": -1}, "ramp_s must be >= 0"),
        ({"seed": -1}, "seed must be >= 0"),
        ({"seed": 1.5}, "seed must be a whole number"),
        ({"t0_s": -1}, "t0_s must be >= 0"),
        ({"axial": [{"freq_hz": 1, "amp": 1}]}, "unknown key(s) 'amp'"),
        ({"axial": "120:5e-6"}, "must be a list"),
    ],
)
def test_invalid_scenarios_are_refused_with_a_clear_message(changes, text):
    base = {"duration_s": 1.0}
    base.update(changes)
    with pytest.raises(ValueError) as info:
        Scenario.from_dict(base)
    assert text in str(info.value)


def test_from_dict_refuses_unknown_and_missing_keys():
    with pytest.raises(ValueError, match="unknown key"):
        Scenario.from_dict({"duration_s": 1, "durration": 2})
    with pytest.raises(ValueError, match="missing key duration_s"):
        Scenario.from_dict({"seed": 1})


def test_serialisation_round_trips(tmp_path):
    sc = rich()
    assert Scenario.from_dict(sc.to_dict()) == sc
    assert Scenario.from_json(sc.to_json()) == sc
    assert Scenario.from_yaml(sc.to_yaml()) == sc
    json.loads(sc.to_json())  # plain JSON
    for name in ("s.yaml", "s.json"):
        save_scenario(sc, tmp_path / name)
        assert load_scenario(tmp_path / name) == sc
    assert hash(sc) == hash(Scenario.from_json(sc.to_json()))
    assert sc.replace(seed=1).seed == 1


def test_yaml_is_loaded_safely(tmp_path):
    path = tmp_path / "evil.yaml"
    path.write_text("!!python/object/apply:os.system ['echo hacked']\n")
    with pytest.raises(ValueError, match="evil.yaml"):
        load_scenario(path)
    with pytest.raises(ValueError, match="cannot read scenario file"):
        load_scenario(tmp_path / "missing.yaml")
    (tmp_path / "empty.yaml").write_text("")
    with pytest.raises(ValueError, match="empty"):
        load_scenario(tmp_path / "empty.yaml")


def test_summary_names_the_components():
    text = rich().summary()
    assert "120 Hz 50 um" in text and "9000 rpm" in text and "seed 42" in text
