"""``seal-monitor opcua``: the control room's OPC UA server against a live node.

The node and the OPC UA server run as processes of their own (DDS isolated by conftest); the
shipped failure bag ``bags/n370_separation_800hz`` is replayed into the node with /clock. A
real asyncua client connects over loopback: wrong passwords and anonymous sessions are
refused, it reads the seal's variables, subscribes to the Server's events, sees the
ROTOR_RING_SEPARATION alarm as an A&C condition, acknowledges it with the Acknowledge method,
and the acknowledgement shows on ``seal/alarm_state`` (ROS) and as AckedState (OPC UA).
Everything is waited for with timeouts, never slept through.
"""

from __future__ import annotations

import asyncio
import math
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from seal_monitor.opcua import ConfigError, hash_password, parse_config, verify_password

pytestmark = pytest.mark.ros

VENV_BIN = Path(sys.executable).parent
EXE = str(VENV_BIN / "seal-monitor")
BAG = Path(__file__).resolve().parent.parent / "bags" / "n370_separation_800hz"
NS = "/k1"
PASSWORD = "correct horse"
ALERT = "ROTOR_RING_SEPARATION.ALERT"
NODE_PARAMS = ["-p", "preset:=n370", "-p", "use_sim_time:=true", "-p", "qos.depth:=2000",
               "-p", "state_file:=none", "-p", "max_latency_s:=3600.0",
               "-p", "channel_skew_s:=10.0", "-p", "seal_id:=k1_de", "-r", f"__ns:={NS}"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def config(port: int, **security) -> dict:
    return {"opcua": {"endpoint": f"opc.tcp://127.0.0.1:{port}/seal_monitor/",
                      "update_period_s": 0.1,
                      "seals": [{"ns": NS, "name": "k1_de"}],
                      "security": {"users": [{"name": "jo", "password_hash": hash_password(
                          PASSWORD)}], **security}}}


# ---------------------------------------------------------------------------- offline
def test_password_hashes_and_config_checks(tmp_path):
    """Hashes are salted and verify; plain passwords, an unusable security set-up and a
    remote endpoint without message security are refused with the key named."""
    h1, h2 = hash_password("pw"), hash_password("pw")
    assert h1 != h2 and h1.startswith("scrypt$") and "pw" not in h1
    assert verify_password("pw", h1) and not verify_password("pW", h1)
    hp = hash_password("pw", "pbkdf2_sha256")
    assert verify_password("pw", hp) and not verify_password("", hp)
    cfg = parse_config(config(4840))
    assert not cfg.security.allow_anonymous and cfg.loopback and cfg.seals[0].name == "k1_de"
    bad = config(4840)
    bad["opcua"]["security"]["users"][0] = {"name": "jo", "password": "plain"}
    with pytest.raises(ConfigError, match="plain passwords"):
        parse_config(bad)
    bad["opcua"]["security"]["users"][0] = {"name": "jo", "password_hash": "plain"}
    with pytest.raises(ConfigError, match="password_hash"):
        parse_config(bad)
    with pytest.raises(ConfigError, match="nobody could connect"):
        parse_config({"opcua": {"seals": [NS], "security": {}}})
    remote = config(4840)
    remote["opcua"]["endpoint"] = "opc.tcp://0.0.0.0:4840/"
    with pytest.raises(ConfigError, match="not on loopback"):
        parse_config(remote)
    with pytest.raises(ConfigError, match="need the server's certificate"):
        parse_config(config(4840, policies=["Basic256Sha256_SignAndEncrypt"]))
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(config(4840)))
    res = subprocess.run([EXE, "opcua", "--check", "--config", str(path)], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0 and "anonymous refused" in res.stdout, res.stderr


# ---------------------------------------------------------------------------- live
class StateWatcher:
    """seal/alarm_state of the node (latched QoS), spun in a thread of its own."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from seal_monitor_msgs.msg import AlarmState

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("opcua_test_state", context=self.ctx)
        self.states: list = []
        self.node.create_subscription(
            AlarmState, f"{NS}/seal/alarm_state", self.states.append,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        while self.ctx.ok():
            try:
                self.ex.spin_once(timeout_sec=0.05)
            except Exception:  # the context was shut down under us
                return

    def acked(self, alarm_id: str) -> bool:
        return any(a.alarm_id == alarm_id and a.acknowledged
                   for st in list(self.states) for a in st.alarms)

    def shelved(self, alarm_id: str) -> bool:
        return any(a.alarm_id == alarm_id and a.shelved
                   for st in list(self.states) for a in st.alarms)

    def close(self) -> None:
        import rclpy

        rclpy.try_shutdown(context=self.ctx)
        self.thread.join(5)
        self.ex.shutdown()
        self.node.destroy_node()


def stop(proc: subprocess.Popen, sig: int = signal.SIGINT) -> tuple[int, str]:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return proc.returncode, out or ""


def wait_line(proc: subprocess.Popen, text: str, timeout_s: float) -> list[str]:
    """Lines of ``proc``'s output until one holds ``text`` (fails after ``timeout_s``)."""
    lines: list[str] = []
    found = threading.Event()

    def read() -> None:
        for line in proc.stdout:  # type: ignore[union-attr]
            lines.append(line)
            if text in line:
                found.set()
                return

    threading.Thread(target=read, daemon=True).start()
    assert found.wait(timeout_s), "".join(lines)
    return lines


class Events:
    """asyncua subscription handler: the events received."""

    def __init__(self) -> None:
        self.events: list = []

    def event_notification(self, event) -> None:
        self.events.append(event)

    def find(self, **fields) -> list:
        return [e for e in self.events
                if all(getattr(e, k.replace("__", "/"), None) == v for k, v in fields.items())]


async def until(cond, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        await asyncio.sleep(0.05)


async def client_session(url: str, state: StateWatcher, replay_started) -> dict:
    from asyncua import Client, ua
    from asyncua.ua.uaerrors import BadIdentityTokenRejected, BadUserAccessDenied

    wrong = Client(url, timeout=10)
    wrong.set_user("jo")
    wrong.set_password("wrong horse")
    with pytest.raises(BadUserAccessDenied):
        await wrong.connect()
    anon = Client(url, timeout=10)
    with pytest.raises(BadIdentityTokenRejected):
        await anon.connect()

    client = Client(url, timeout=10)
    client.set_user("jo")
    client.set_password(PASSWORD)
    out: dict = {}
    async with client:
        idx = await client.get_namespace_index("urn:seal_monitor:opcua")

        def var(name: str):
            return client.get_node(ua.NodeId(f"k1_de.{name}", idx))

        assert await var("Namespace").read_value() == NS
        handler = Events()
        sub = await client.create_subscription(50, handler)
        await sub.subscribe_events(client.nodes.server, ua.ObjectIds.AlarmConditionType)
        replay_started()
        await until(lambda: handler.find(ConditionName=ALERT, ActiveState__Id=True), 60.0,
                    f"the {ALERT} condition to turn active")
        ev = handler.find(ConditionName=ALERT, ActiveState__Id=True)[0]
        out["raised"] = ev
        # the variables, once the gap flows
        deadline = time.monotonic() + 30
        while (await var("MinimumGap_m").read_data_value()).StatusCode.value != 0:
            assert time.monotonic() < deadline, "MinimumGap_m never became good"
            await asyncio.sleep(0.05)
        for name in ("MinimumGap_m", "LiftOff_m", "Margin_m", "ContactLine_m",
                     "EquilibriumGap_m", "TwinStatus", "TwinStatusLevel", "StandingAlarms",
                     "FirstOut", "Model", "SealId"):
            out[name] = await var(name).read_value()
        gap_dv = await var("MinimumGap_m").read_data_value()
        out["gap_source_time"] = gap_dv.SourceTimestamp
        # acknowledge through A&C
        cond = client.get_node(ev.NodeId)
        await cond.call_method(
            ua.NodeId(ua.ObjectIds.AcknowledgeableConditionType_Acknowledge),
            ua.Variant(ev.EventId, ua.VariantType.ByteString),
            ua.Variant(ua.LocalizedText("seen in the control room"),
                       ua.VariantType.LocalizedText))
        await until(lambda: state.acked(ALERT), 20.0, "the ack on seal/alarm_state")
        await until(lambda: handler.find(ConditionName=ALERT, AckedState__Id=True), 20.0,
                    "AckedState true on the condition")
        out["acked"] = handler.find(ConditionName=ALERT, AckedState__Id=True)[0]
        out["acked_var"] = await client.get_node(
            ua.NodeId(f"k1_de.{ALERT}.AckedState.Id", idx)).read_value()
        # a second acknowledgement of the same event is refused, as A&C says
        with pytest.raises(ua.UaStatusCodeError, match="AlreadyAcked"):
            await cond.call_method(
                ua.NodeId(ua.ObjectIds.AcknowledgeableConditionType_Acknowledge),
                ua.Variant(ev.EventId, ua.VariantType.ByteString),
                ua.Variant(ua.LocalizedText(""), ua.VariantType.LocalizedText))
        # ConditionRefresh re-sends the retained conditions (DANGER latches)
        n = len(handler.events)
        await client.nodes.server.call_method(
            ua.NodeId(ua.ObjectIds.ConditionType_ConditionRefresh),
            ua.Variant(sub.subscription_id, ua.VariantType.UInt32))
        await until(lambda: any(getattr(e, "ConditionName", None) ==
                                "ROTOR_RING_SEPARATION.DANGER" for e in handler.events[n:]),
                    10.0, "the DANGER condition in ConditionRefresh")
        out["refreshed"] = [e for e in handler.events[n:] if getattr(e, "ConditionName", None)]
        # TimedShelve on the condition's ShelvingState: the node's shelve service
        shelving = await cond.get_child(["0:ShelvingState"])
        await shelving.call_method(ua.NodeId(ua.ObjectIds.ShelvedStateMachineType_TimedShelve),
                                   ua.Variant(600_000.0, ua.VariantType.Double))
        await until(lambda: state.shelved(ALERT), 20.0, "the shelving on seal/alarm_state")
        await until(lambda: [e for e in handler.find(ConditionName=ALERT, SuppressedOrShelved=True)
                             if getattr(e, "ShelvingState/CurrentState").Text == "TimedShelved"],
                    20.0, "ShelvingState TimedShelved on the condition")
        with pytest.raises(ua.UaStatusCodeError, match="NotSupported"):
            await shelving.call_method(
                ua.NodeId(ua.ObjectIds.ShelvedStateMachineType_OneShotShelve))
    return out


def test_opcua_alarm_raised_by_replayed_bag_is_acknowledged_through_ac(ros_env, tmp_path):
    """The full path: bag -> node -> OPC UA condition -> Acknowledge -> node -> both views."""
    port = free_port()
    cfg_path = tmp_path / "opcua.yaml"
    cfg_path.write_text(yaml.safe_dump(config(port)))
    env = dict(ros_env, ROS_HOME=str(tmp_path / "ros_home"))
    node = subprocess.Popen([EXE, "node", "--ros-args", *NODE_PARAMS], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    server = subprocess.Popen([EXE, "opcua", "--config", str(cfg_path)], env=env,
                              stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    replay: list[subprocess.Popen] = []
    state = None
    try:
        lines = wait_line(server, "serving 1 seal(s)", 60.0)
        state = StateWatcher()

        def start_replay() -> None:
            replay.append(subprocess.Popen(
                [EXE, "replay", str(BAG), "--clock", "--namespace", NS.strip("/"),
                 "--wait-subscribers", "1", "--wait-timeout", "60", "--quiet"], env=env,
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                text=True))

        out = asyncio.run(asyncio.wait_for(client_session(
            f"opc.tcp://127.0.0.1:{port}/seal_monitor/", state, start_replay), 80.0))
        rout = replay[0].communicate(timeout=60)[0]
        assert replay[0].returncode == 0, rout
    finally:
        for p in replay:
            if p.poll() is None:
                p.kill()
                p.communicate()
        if state is not None:
            state.close()
        rc_server, server_out = stop(server, signal.SIGTERM)
        rc_node, node_out = stop(node)
    assert rc_server == 0, "".join(lines) + server_out
    assert "stopped (SIGTERM)" in server_out and "Traceback" not in server_out, server_out
    assert rc_node == 0, node_out
    ev = out["raised"]
    assert ev.Severity == 500 and ev.Retain is True and ev.SourceName == "k1_de"
    assert getattr(ev, "AckedState/Id") is False
    assert ev.Message.Text and "separation" in ev.Message.Text.lower(), ev.Message
    assert getattr(ev, "ShelvingState/CurrentState").Text == "Unshelved"
    assert ev.Time.year == 2023  # the bag's measurement time (1.7e9 s), not the wall clock
    acked = out["acked"]
    assert acked.ClientUserId == "jo" and acked.Comment.Text == "seen in the control room"
    assert out["acked_var"] is True
    # the variables
    gap, lift, margin, line = (out[k] for k in ("MinimumGap_m", "LiftOff_m", "Margin_m",
                                                "ContactLine_m"))
    assert 0.5e-6 < gap < 10e-6 and lift > 1e-6, (gap, lift)
    assert line == pytest.approx(2.5e-7) and margin == pytest.approx(gap - line, abs=1e-12)
    assert math.isfinite(out["EquilibriumGap_m"]) and out["EquilibriumGap_m"] > gap
    assert out["gap_source_time"].year == 2023
    assert ALERT in out["StandingAlarms"] and out["FirstOut"] == ALERT
    assert out["SealId"] == "k1_de" and out["Model"].startswith("n370")
    assert out["TwinStatus"] and out["TwinStatusLevel"] in (0, 1, 2)
    refreshed = {e.ConditionName for e in out["refreshed"]}
    assert "ROTOR_RING_SEPARATION.DANGER" in refreshed
