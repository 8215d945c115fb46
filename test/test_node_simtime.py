"""One live node on sim time (/clock from the test), best-effort subscriptions, axial-only:
/diagnostics follows sim time, a probe that stops goes stale (SENSOR_FAULT) and recovers
(twin re-initialised), a backward jump re-initialises, every sample is accounted for."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from test_node import FS, UM, Driver, NodeProc, stamp_s

pytestmark = pytest.mark.ros

SEAL = "sim_seal"
BLOCK = 1000  # 50 ms


class Sim:
    """Drives sim time and the probe together: each step advances /clock by one block."""

    def __init__(self, drv: Driver, pub) -> None:
        self.drv, self.pub = drv, pub
        self.t = 1000.0  # sim time [s]
        self.k = 0  # sample index of the probe's next block
        self.stamp0 = 1000.0  # stamp of sample 0
        self.sent = 0

    def step(self, n: int = 1, data: bool = True) -> None:
        for _ in range(n):
            if data:
                kk = np.arange(self.k, self.k + BLOCK, dtype=float)
                z = 5 * UM * np.sin(2 * np.pi * 60 * kk / FS)
                self.drv.send(self.pub, self.stamp0 + self.k / FS, FS, z)
                self.sent += 1
                self.k += BLOCK
            self.t += BLOCK / FS
            self.drv.clock(self.t)
            self.drv.spin_for(0.01)

    def jump_to(self, t_s: float) -> None:
        """Stamps (and the clock) continue at t_s: a gap, or a jump back."""
        self.stamp0 = t_s - self.k / FS
        self.t = t_s
        self.drv.clock(self.t)


def test_sim_time_staleness_recovery_and_backward_jump(ros_env, tmp_path):
    node = NodeProc(tmp_path, {"preset": "n370", "seal_id": SEAL, "use_sim_time": True,
                               "qos.reliability": "best_effort", "stale_s": 0.5,
                               "reinit_gap_s": 0.5}, ros_env)
    drv = Driver()
    try:
        drv.watch()
        drv.watch_diagnostics()
        pub = drv.waveform_pub("", "axial", best_effort=True)
        drv.wait_matched([pub])
        assert drv.spin_until(lambda: drv.node.count_subscribers("/clock") >= 1, 30.0)
        sim = Sim(drv, pub)
        drv.clock(sim.t)
        drv.spin_for(0.2)
        # 5 s of sim time in about 1 s of wall time: /diagnostics once per sim second
        n0 = len(drv.diags)
        sim.step(100)
        sim.step(4, data=False)  # time passes: the last blocks stop waiting for an angle
        assert drv.spin_until(lambda: len(drv.gaps[""]) >= sim.sent, 30.0)
        stamps = [stamp_s(d.header.stamp) for d in drv.diags[n0:]]
        assert len(stamps) >= 4, stamps
        assert all(1000.0 <= s <= sim.t + 1e-6 for s in stamps), stamps
        lv, msg, ax = drv.diag(SEAL, "axial")
        assert lv == 0 and ax["accounted"] == "true", msg
        _, tmsg, tw = drv.diag(SEAL, "twin")
        assert tw["mode"] == "axial-only"  # use_angle, but no angle publisher
        assert "axial-only" in drv.diag(SEAL, "angle")[1]
        assert not [a for a in drv.alarms[""] if a.active]
        t_last = 1000.0 + (sim.k - 1) / FS
        # the probe stops; sim time goes on: stale after 0.5 s of sim time
        sim.step(20, data=False)
        assert drv.spin_until(lambda: "SENSOR_FAULT.DANGER.axial" in {
            a.alarm_id for a in drv.alarms[""] if a.active}, 10.0)
        st = [a for a in drv.alarms[""] if a.alarm_id == "SENSOR_FAULT.DANGER.axial"][0]
        assert t_last + 0.5 < stamp_s(st.header.stamp) < t_last + 0.5 + 0.25  # measurement
        assert drv.spin_until(lambda: drv.diag(SEAL, "axial")[2]["stale"] == "true", 10.0)
        lv, msg, _ = drv.diag(SEAL, "axial")
        assert lv == 2 and "no data" in msg
        # the probe comes back 1 s of stamps later: re-initialised, the fault returns
        sim.jump_to(sim.t)
        n_al = len(drv.alarms[""])
        sim.step(30)
        sim.step(4, data=False)
        assert drv.spin_until(lambda: any(
            a.alarm_id == "SENSOR_FAULT.DANGER.axial" and not a.active
            for a in drv.alarms[""][n_al:]), 10.0)
        assert any(a.alarm_id == "MODEL_FAULT.ALERT" and a.active and "re-initialised" in a.text
                   for a in drv.alarms[""][n_al:])
        assert drv.spin_until(lambda: drv.diag(SEAL, "twin")[2]["reinitialisations"] == "1",
                              10.0)
        assert "gap of" in drv.diag(SEAL, "twin")[2]["last_reinit_reason"]
        assert drv.diag(SEAL, "axial")[2]["stale"] == "false"
        # a replay that loops: stamps and clock jump back 4 s
        sim.jump_to(sim.t - 4.0)
        sim.step(30)
        sim.step(4, data=False)
        assert drv.spin_until(lambda: drv.diag(SEAL, "twin")[2]["reinitialisations"] == "2",
                              10.0)
        _, tmsg, tw = drv.diag(SEAL, "twin")
        assert "jumped back" in tw["last_reinit_reason"]
        assert drv.diag(SEAL, "axial")[2]["time_jumps_back"] == "1"
        assert drv.spin_until(lambda: len(drv.gaps[""]) >= sim.sent, 30.0)
        g = np.concatenate([np.frombuffer(m.gap_m, np.float64) for m in drv.gaps[""]])
        assert np.isfinite(g).all()
        sim.step(25, data=False)  # a diagnostics period passes: check the accounting
        assert drv.spin_until(lambda: drv.diag(SEAL, "axial")[2]["samples_received"]
                              == str(sim.k), 10.0), (sim.k, drv.diag(SEAL, "axial"),
                                                     [stamp_s(d.header.stamp)
                                                      for d in drv.diags[-5:]])
        ax = drv.diag(SEAL, "axial")[2]
        assert ax["accounted"] == "true" and ax["samples_processed"] == str(sim.k)
        assert ax["samples_rejected"] == "0"
    finally:
        drv.close()
        rc = node.stop(signal.SIGTERM)
    assert rc == 0, node.output()
    assert "Traceback" not in node.output()
    assert os.path.exists(tmp_path / "ros_home" / "seal_monitor" / f"{SEAL}.json")
