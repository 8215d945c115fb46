"""One seal alarm as an OPC UA Alarms & Conditions condition (AlarmConditionType).

Each alarm id of a seal (``LOW_GAP.DANGER``, ``SENSOR_FAULT.ALERT.axial``, ...) is a condition
object under the seal's ``Alarms`` folder, with a ``ShelvingState`` (ShelvedStateMachineType).
Its state follows the node's ``seal/alarm_state`` (the authority): ActiveState = active,
AckedState = acknowledged, LatchedState = latched, ShelvingState = TimedShelved while shelved,
Retain while the alarm stands, Severity from the level, Message the alarm text, Time the
measurement time of the alarm's last event. Every change is an event (notified by the Server
object, SourceNode the seal object) and is written to the condition's variables too.
"""

from __future__ import annotations

import datetime as dt
import math
from collections import deque
from dataclasses import dataclass, replace

from asyncua import Node, Server, ua
from asyncua.common.event_objects import AlarmCondition
from asyncua.server.event_generator import EventGenerator

from .records import AlarmRecord

__all__ = ["AlarmConditionNode", "ConditionView", "utc", "SHELVED_STATE_IDS"]

#: ShelvedStateMachineType state -> its state node id (ns 0).
SHELVED_STATE_IDS = {"Unshelved": ua.ObjectIds.ShelvedStateMachineType_Unshelved,
                     "TimedShelved": ua.ObjectIds.ShelvedStateMachineType_TimedShelved,
                     "OneShotShelved": ua.ObjectIds.ShelvedStateMachineType_OneShotShelved}
_EVENT_IDS_KEPT = 32


def utc(t_s: float) -> dt.datetime | None:
    """Seconds since the epoch as an aware UTC datetime (None for NaN / 0)."""
    if not math.isfinite(t_s) or t_s <= 0.0:
        return None
    return dt.datetime.fromtimestamp(t_s, tz=dt.UTC)


@dataclass(frozen=True)
class ConditionView:
    """What a condition shows; two equal views mean no event."""

    active: bool
    acked: bool
    latched: bool
    shelved: bool
    retain: bool
    severity: int
    text: str

    @staticmethod
    def of(rec: AlarmRecord, severity: int, standing: bool = True) -> ConditionView:
        """The view of a standing record (``standing`` False: the alarm has left the list)."""
        if not standing:
            return ConditionView(False, True, False, False, False, severity, rec.text)
        return ConditionView(rec.active, rec.acknowledged, rec.latched, rec.shelved, True,
                             severity, rec.text)


class AlarmConditionNode:
    """The condition node, its event and its state, for one alarm id of one seal."""

    def __init__(self, server: Server, node: Node, source: Node, seal_name: str,
                 alarm_id: str, gen: EventGenerator) -> None:
        self.server = server
        self.node = node
        self.source = source
        self.seal_name = seal_name
        self.alarm_id = alarm_id
        self.gen = gen
        self.record: AlarmRecord | None = None
        self.view: ConditionView | None = None
        self.event_ids: deque[bytes] = deque(maxlen=_EVENT_IDS_KEPT)
        self.shelving_node: Node | None = None
        self._vars: dict[str, Node] = {}
        #: comment and user of the last OPC UA acknowledgement, shown in the next event
        self.pending_comment: tuple[str, str] | None = None

    @classmethod
    async def create(cls, server: Server, idx: int, folder: Node, source: Node,
                     seal_name: str, alarm_id: str, first: bool) -> AlarmConditionNode:
        """Instantiate the condition under ``folder`` (HasCondition from ``source``)."""
        cid = ua.NodeId(f"{seal_name}.{alarm_id}", idx)
        node = await folder.add_object(cid, ua.QualifiedName(alarm_id, idx),
                                       objecttype=ua.ObjectIds.AlarmConditionType,
                                       instantiate_optional=False)
        shelving = await node.add_object(ua.NodeId(f"{cid.Identifier}.ShelvingState", idx),
                                         ua.QualifiedName("ShelvingState", 0),
                                         objecttype=ua.ObjectIds.ShelvedStateMachineType,
                                         instantiate_optional=False)
        await source.add_reference(cid, ua.ObjectIds.HasCondition, forward=True,
                                   bidirectional=False)
        ev = AlarmCondition(sourcenode=source.nodeid, severity=1)
        ev.add_property("NodeId", cid, ua.VariantType.NodeId)
        for name in ("ActiveState/TransitionTime", "AckedState/TransitionTime",
                     "LatchedState/TransitionTime"):
            ev.data_types[name] = ua.VariantType.DateTime
        ev.add_variable("ShelvingState/CurrentState", ua.LocalizedText("Unshelved"),
                        ua.VariantType.LocalizedText)
        ev.add_property("ShelvingState/CurrentState/Id",
                        ua.NodeId(SHELVED_STATE_IDS["Unshelved"]), ua.VariantType.NodeId)
        ev.add_variable("ShelvingState/UnshelveTime", 0.0, ua.VariantType.Double)
        ev.SourceName = seal_name
        ev.ConditionName = alarm_id
        ev.ConditionClassId = ua.NodeId(ua.ObjectIds.ProcessConditionClassType)
        ev.ConditionClassName = ua.LocalizedText("Process")
        ev.BranchId = ua.NodeId()
        gen = EventGenerator(server.iserver.isession)
        await gen.init(ev, emitting_node=ua.ObjectIds.Server, add_generates_event=first)
        self = cls(server, node, source, seal_name, alarm_id, gen)
        self.shelving_node = shelving
        for path in ("ConditionName", "Retain", "Severity", "Message", "Time", "SourceName",
                     "SourceNode", "EnabledState", "EnabledState/Id", "ActiveState",
                     "ActiveState/Id", "AckedState", "AckedState/Id", "SuppressedOrShelved",
                     "Quality", "LastSeverity", "Comment", "ClientUserId"):
            try:
                self._vars[path] = await node.get_child(
                    [f"0:{p}" for p in path.split("/")])
            except ua.UaError:
                pass
        for path in ("CurrentState", "CurrentState/Id", "UnshelveTime"):
            try:
                self._vars["ShelvingState/" + path] = await shelving.get_child(
                    [f"0:{p}" for p in path.split("/")])
            except ua.UaError:
                pass
        await self._write("ConditionName", alarm_id, ua.VariantType.String)
        await self._write("SourceName", seal_name, ua.VariantType.String)
        await self._write("SourceNode", source.nodeid, ua.VariantType.NodeId)
        await self._write("EnabledState", ua.LocalizedText("Enabled"),
                          ua.VariantType.LocalizedText)
        await self._write("EnabledState/Id", True, ua.VariantType.Boolean)
        await self._write("Quality", ua.StatusCode(ua.StatusCodes.Good), ua.VariantType.StatusCode)
        return self

    @property
    def condition_id(self) -> ua.NodeId:
        """The ConditionId (the condition object's node id)."""
        return self.node.nodeid

    async def _write(self, path: str, value: object, vt: ua.VariantType) -> None:
        node = self._vars.get(path)
        if node is not None:
            await self.server.write_attribute_value(node.nodeid,
                                                    ua.DataValue(ua.Variant(value, vt)))

    async def update(self, rec: AlarmRecord, severity: int, standing: bool,
                     now_s: float) -> bool:
        """Show ``rec`` (``standing`` False: it left the standing list); an event when the
        view changed. ``now_s``: the node's latest known time [s] (for UnshelveTime)."""
        view = ConditionView.of(rec, severity, standing)
        if view == self.view:
            self.record = rec if standing else self.record
            return False
        old = self.view
        self.view = view
        self.record = rec if standing else replace(rec, active=False, acknowledged=True,
                                                   latched=False, shelved=False)
        await self._fire(old, now_s)
        return True

    async def _fire(self, old: ConditionView | None, now_s: float) -> None:
        v, rec, ev = self.view, self.record, self.gen.event
        assert v is not None and rec is not None
        t = utc(rec.stamp_s) or dt.datetime.now(dt.UTC)
        ev.Severity = v.severity
        ev.LastSeverity = old.severity if old else v.severity
        ev.Message = ua.LocalizedText(v.text)
        ev.Retain = v.retain
        ev.Quality = ua.StatusCode(ua.StatusCodes.Good)
        ev.SuppressedOrShelved = v.shelved
        ev.EnabledState = ua.LocalizedText("Enabled")
        setattr(ev, "EnabledState/Id", True)
        ev.ActiveState = ua.LocalizedText("Active" if v.active else "Inactive")
        setattr(ev, "ActiveState/Id", v.active)
        ev.AckedState = ua.LocalizedText("Acknowledged" if v.acked else "Unacknowledged")
        setattr(ev, "AckedState/Id", v.acked)
        ev.LatchedState = ua.LocalizedText("Latched" if v.latched else "Unlatched")
        setattr(ev, "LatchedState/Id", v.latched)
        if old is None or old.active != v.active:
            setattr(ev, "ActiveState/TransitionTime", t)
        if old is None or old.acked != v.acked:
            setattr(ev, "AckedState/TransitionTime", t)
        shelf = "TimedShelved" if v.shelved else "Unshelved"
        remaining_ms = 0.0
        if v.shelved and math.isfinite(rec.shelved_until_s) and math.isfinite(now_s):
            remaining_ms = max(0.0, (rec.shelved_until_s - now_s) * 1e3)
        setattr(ev, "ShelvingState/CurrentState", ua.LocalizedText(shelf))
        setattr(ev, "ShelvingState/CurrentState/Id", ua.NodeId(SHELVED_STATE_IDS[shelf]))
        setattr(ev, "ShelvingState/UnshelveTime", remaining_ms)
        comment, user = self.pending_comment or ("", "")
        self.pending_comment = None
        ev.Comment = ua.LocalizedText(comment)
        ev.ClientUserId = user
        await self.gen.trigger(time_attr=t, message=v.text or self.alarm_id)
        self.event_ids.append(bytes(ev.EventId.Value if isinstance(ev.EventId, ua.Variant)
                                    else ev.EventId))
        # the condition's own variables, for clients that read rather than subscribe
        vt = ua.VariantType
        for path, value, typ in (
                ("Retain", v.retain, vt.Boolean), ("Severity", v.severity, vt.UInt16),
                ("LastSeverity", ev.LastSeverity, vt.UInt16),
                ("Message", ua.LocalizedText(v.text), vt.LocalizedText),
                ("Time", t, vt.DateTime), ("ActiveState", ev.ActiveState, vt.LocalizedText),
                ("ActiveState/Id", v.active, vt.Boolean),
                ("AckedState", ev.AckedState, vt.LocalizedText),
                ("AckedState/Id", v.acked, vt.Boolean),
                ("SuppressedOrShelved", v.shelved, vt.Boolean),
                ("Comment", ev.Comment, vt.LocalizedText), ("ClientUserId", user, vt.String),
                ("ShelvingState/CurrentState", ua.LocalizedText(shelf), vt.LocalizedText),
                ("ShelvingState/CurrentState/Id", ua.NodeId(SHELVED_STATE_IDS[shelf]),
                 vt.NodeId),
                ("ShelvingState/UnshelveTime", remaining_ms, vt.Double)):
            await self._write(path, value, typ)
