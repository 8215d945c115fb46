"""The solve_ivp reference (physics/reference.py) on the paper's grazing-contact cases.

At its default tolerance (rtol 1e-10) the reference must resolve contacts that only graze:
after an event it restarts just past the root, where the switching function has crossed, so
that a contact it closes is not re-opened at once by round-off (which missed a re-contact
and left it 250 nm to 2 um off the engine). The engine at gap_tol 1e-13 m is the yardstick.
"""

from __future__ import annotations

import numpy as np
import pytest

from seal_monitor.physics.chain import compile_chain
from seal_monitor.physics.presets import build_model, load_preset
from seal_monitor.physics.reference import reference_run
from seal_monitor.twin.stream import StreamingTwin

FS = 20000.0


@pytest.mark.parametrize(
    ("preset", "w_rad_s", "amp_m", "dur_s"),
    [
        # in its separation band (paper Fig. 3): the stator ring re-contacts the face briefly
        ("contact_compressor", 2450.0, 120e-6, 0.0125),
        # the paper's measured case: the stop bounce near grazing
        ("type28sc_stage2", 2 * np.pi * 500.0, 55e-6, 0.01),
    ],
)
def test_reference_at_default_tolerance_resolves_grazing_contacts(preset, w_rad_s, amp_m, dur_s):
    cc = compile_chain(build_model(load_preset(preset)))
    t = np.arange(int(round(dur_s * FS))) / FS
    z = amp_m * np.sin(w_rad_s * t)
    r = StreamingTwin(cc, use_angle=False, gap_tol_m=1e-13).advance(0.0, FS, z)
    assert r.ok and r.events >= 4  # contacts open and close: the test means something
    ref = reference_run(cc, FS, z, None, use_tilt=False)
    gap_err = np.max(np.abs(ref["gap_axial_m"] - r.gap_axial_m))
    lift_err = np.max(np.abs(ref["liftoff_m"] - r.rotor_ring_liftoff_m))
    assert gap_err < 2e-9, f"gap {gap_err * 1e9:.3g} nm off the engine"
    assert lift_err < 2e-9, f"lift-off {lift_err * 1e9:.3g} nm off the engine"
