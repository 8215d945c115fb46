"""The OPC UA server (asyncua) of the seal monitors: address space, updates, A&C methods.

Runs entirely in one asyncio loop (its own thread when the ROS bridge runs it). Updates from
the ROS side arrive as :mod:`~seal_monitor.opcua.records` through :meth:`SealOpcUaServer.post`
(call it in the loop's thread: ``loop.call_soon_threadsafe(server.post, record)``); the A&C
methods call the node's services through an :class:`~seal_monitor.opcua.records.AlarmBackend`.

Address space (namespace ``namespace_uri``; node ids are strings)::

    Objects/SealMonitor/<seal>/            object per seal, HasCondition -> its conditions
        Namespace, SealId, Model            String
        MinimumGap_m, LiftOff_m, Margin_m,  Double [m] (EngineeringUnits metre), source
        EquilibriumGap_m, ContactLine_m       timestamp = measurement time of the newest block
        GapTime                             DateTime (measurement time)
        TwinStatus, TwinStatusLevel         String, Byte (0 OK, 1 WARN, 2 ERROR, 3 STALE)
        StandingAlarms, StandingAlarmCount, String[], UInt32
        FirstOut, LastAlarmText, AlarmEvents String, String, UInt32
        Alarms/<alarm id>                   AlarmConditionType (see conditions.py)
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

from asyncua import Node, Server, ua

from .conditions import AlarmConditionNode, utc
from .config import OpcUaConfig, SealEntry
from .errors import OpcUaError
from .records import (
    AlarmBackend,
    AlarmEventNote,
    AlarmRecord,
    DiagUpdate,
    GapUpdate,
    ServiceAnswer,
    StateUpdate,
)
from .security import ANONYMOUS_NAME, SealInternalServer, configure_security, current_user

__all__ = ["SealOpcUaServer", "SealObject"]

_log = logging.getLogger("seal_monitor.opcua")
_METRE = ua.EUInformation(NamespaceUri="http://www.opcfoundation.org/UA/units/un/cefact",
                          UnitId=5067858, DisplayName=ua.LocalizedText("m"),
                          Description=ua.LocalizedText("metre"))
_DOUBLES = ("MinimumGap_m", "LiftOff_m", "Margin_m", "EquilibriumGap_m", "ContactLine_m")
_GAP_VARS = (*_DOUBLES, "GapTime")
_VARS: tuple[tuple[str, ua.VariantType, Any], ...] = (
    ("Namespace", ua.VariantType.String, ""), ("SealId", ua.VariantType.String, ""),
    ("Model", ua.VariantType.String, ""),
    *((n, ua.VariantType.Double, math.nan) for n in _DOUBLES),
    ("GapTime", ua.VariantType.DateTime, None),
    ("TwinStatus", ua.VariantType.String, "no data received yet"),
    ("TwinStatusLevel", ua.VariantType.Byte, 3),
    ("StandingAlarms", ua.VariantType.String, []),
    ("StandingAlarmCount", ua.VariantType.UInt32, 0),
    ("FirstOut", ua.VariantType.String, ""), ("LastAlarmText", ua.VariantType.String, ""),
    ("AlarmEvents", ua.VariantType.UInt32, 0),
)


@dataclass
class SealObject:
    """One seal's object, variables and conditions, and when it last heard from its node."""

    entry: SealEntry
    node: Node
    alarms_folder: Node
    vars: dict[str, Node] = field(default_factory=dict)
    conditions: dict[str, AlarmConditionNode] = field(default_factory=dict)
    last_gap_wall_s: float = math.nan
    last_time_s: float = math.nan
    stale: bool = False
    events: int = 0
    state_seen: bool = False


class SealOpcUaServer:
    """The OPC UA server for the seals of ``cfg``; ``backend`` answers the A&C methods."""

    def __init__(self, cfg: OpcUaConfig, backend: AlarmBackend | None = None) -> None:
        self.cfg = cfg
        self.backend = backend
        self.server: Server | None = None
        self.idx = 0
        self.seals: dict[str, SealObject] = {}
        self._queue: asyncio.Queue[object] = asyncio.Queue()
        self._tasks: list[asyncio.Task[None]] = []
        self._first_condition = True
        self.user_manager: Any = None
        self.applied = 0

    # ------------------------------------------------------------------ life cycle
    async def start(self) -> None:
        """Build the address space and listen on the configured endpoint."""
        cfg = self.cfg
        server = Server(iserver=SealInternalServer())
        await server.init()
        server.set_endpoint(cfg.endpoint)
        server.set_server_name(cfg.server_name)
        await server.set_application_uri(cfg.namespace_uri)
        self.user_manager = await configure_security(server, cfg)
        self.idx = await server.register_namespace(cfg.namespace_uri)
        self.server = server
        root = await server.nodes.objects.add_folder(ua.NodeId("SealMonitor", self.idx),
                                                     ua.QualifiedName("SealMonitor", self.idx))
        for entry in cfg.seals:
            self.seals[entry.ns] = await self._add_seal(root, entry)
        self._link_methods()
        try:
            await server.start()
        except OSError as exc:
            raise OpcUaError(f"cannot listen on {cfg.endpoint}: {exc.strerror or exc}") from None
        self._tasks = [asyncio.create_task(self._consume()),
                       asyncio.create_task(self._watch_staleness())]

    async def stop(self) -> None:
        """Stop listening (sessions are closed) and stop the update tasks."""
        for t in self._tasks:
            t.cancel()
        for t in self._tasks:
            try:
                await t
            except asyncio.CancelledError:
                pass
        self._tasks = []
        if self.server is not None:
            await self.server.stop()
            self.server = None

    def post(self, update: object) -> None:
        """Queue an update record (call in the loop's thread)."""
        self._queue.put_nowait(update)

    async def drain(self) -> None:
        """Wait until every update posted so far is applied."""
        await self._queue.join()

    # ------------------------------------------------------------------ address space
    async def _add_seal(self, root: Node, entry: SealEntry) -> SealObject:
        idx, name = self.idx, entry.name
        node = await root.add_object(ua.NodeId(name, idx), ua.QualifiedName(name, idx))
        await node.set_event_notifier([ua.EventNotifier.SubscribeToEvents])
        server_node = self.server.nodes.server  # type: ignore[union-attr]
        await server_node.add_reference(node.nodeid, ua.ObjectIds.HasNotifier, forward=True,
                                        bidirectional=False)
        folder = await node.add_folder(ua.NodeId(f"{name}.Alarms", idx),
                                       ua.QualifiedName("Alarms", idx))
        seal = SealObject(entry, node, folder)
        for vname, vt, default in _VARS:
            var = await node.add_variable(ua.NodeId(f"{name}.{vname}", idx),
                                          ua.QualifiedName(vname, idx), ua.Variant(default, vt))
            if vname in _DOUBLES:
                await var.add_property(ua.NodeId(f"{name}.{vname}.EngineeringUnits", idx),
                                       ua.QualifiedName("EngineeringUnits", 0), _METRE)
            seal.vars[vname] = var
        await self._set(seal, "Namespace", entry.ns, ua.VariantType.String)
        for vname in (*_GAP_VARS, "Model", "SealId"):
            await self._set(seal, vname, None, None, ua.StatusCodes.BadWaitingForInitialData)
        if entry.contact_gap_m is not None:
            await self._set(seal, "ContactLine_m", entry.contact_gap_m, ua.VariantType.Double)
        return seal

    async def _set(self, seal: SealObject, name: str, value: Any, vt: ua.VariantType | None,
                   status: int = ua.StatusCodes.Good, source_s: float = math.nan) -> None:
        assert self.server is not None
        var = seal.vars[name]
        if vt is None:  # the variable's initial value, with ``status``
            _, vt, value = next(v for v in _VARS if v[0] == name)
        variant = ua.Variant(value, vt)
        dv = ua.DataValue(variant, StatusCode=ua.StatusCode(status),
                          SourceTimestamp=utc(source_s))
        await self.server.write_attribute_value(var.nodeid, dv)

    # ------------------------------------------------------------------ updates
    async def _consume(self) -> None:
        while True:
            upd = await self._queue.get()
            try:
                await self._apply(upd)
                self.applied += 1
            except Exception:  # one bad record must not stop the updates
                _log.exception("OPC UA update %r failed", type(upd).__name__)
            finally:
                self._queue.task_done()

    async def _apply(self, upd: object) -> None:
        seal = self.seals.get(getattr(upd, "ns", ""))
        if seal is None:
            return
        if isinstance(upd, GapUpdate):
            await self._apply_gap(seal, upd)
        elif isinstance(upd, StateUpdate):
            await self._apply_state(seal, upd)
        elif isinstance(upd, DiagUpdate):
            await self._set(seal, "TwinStatus", upd.message, ua.VariantType.String,
                            source_s=upd.t_s)
            await self._set(seal, "TwinStatusLevel", int(upd.level), ua.VariantType.Byte,
                            source_s=upd.t_s)
        elif isinstance(upd, AlarmEventNote):
            seal.events += 1
            await self._set(seal, "LastAlarmText", upd.text, ua.VariantType.String,
                            source_s=upd.t_s)
            await self._set(seal, "AlarmEvents", seal.events, ua.VariantType.UInt32)

    async def _apply_gap(self, seal: SealObject, g: GapUpdate) -> None:
        seal.last_gap_wall_s = time.monotonic()
        seal.last_time_s = max(g.t_s, seal.last_time_s) if math.isfinite(
            seal.last_time_s) else g.t_s
        seal.stale = False
        d = ua.VariantType.Double
        for name, value in (("MinimumGap_m", g.gap_min_m), ("LiftOff_m", g.liftoff_max_m),
                            ("Margin_m", g.margin_m), ("EquilibriumGap_m", g.gap_equilibrium_m),
                            ("ContactLine_m", g.contact_gap_m)):
            status = ua.StatusCodes.Good if math.isfinite(value) else ua.StatusCodes.BadNoData
            await self._set(seal, name, float(value), d, status, g.t_s)
        await self._set(seal, "GapTime", utc(g.t_s), ua.VariantType.DateTime, source_s=g.t_s)
        await self._set(seal, "Model", g.model, ua.VariantType.String)
        await self._set(seal, "SealId", g.seal_id, ua.VariantType.String)

    async def _apply_state(self, seal: SealObject, st: StateUpdate) -> None:
        seal.state_seen = True
        if math.isfinite(st.t_s) and st.t_s > 0:
            seal.last_time_s = max(st.t_s, seal.last_time_s) if math.isfinite(
                seal.last_time_s) else st.t_s
        ids = [a.alarm_id for a in st.alarms]
        await self._set(seal, "StandingAlarms", ids, ua.VariantType.String, source_s=st.t_s)
        await self._set(seal, "StandingAlarmCount", len(ids), ua.VariantType.UInt32,
                        source_s=st.t_s)
        await self._set(seal, "FirstOut", st.first_out_alarm_id, ua.VariantType.String,
                        source_s=st.t_s)
        if st.seal_id:
            await self._set(seal, "SealId", st.seal_id, ua.VariantType.String)
        for rec in st.alarms:
            cond = await self._condition(seal, rec.alarm_id)
            await cond.update(rec, self._severity(rec), True, seal.last_time_s)
        for aid, cond in seal.conditions.items():
            if aid not in ids and cond.record is not None and cond.view is not None \
                    and cond.view.retain:
                await cond.update(cond.record, cond.view.severity, False, seal.last_time_s)

    def _severity(self, rec: AlarmRecord) -> int:
        return int(self.cfg.severity.get(rec.level, 100))

    async def _condition(self, seal: SealObject, alarm_id: str) -> AlarmConditionNode:
        cond = seal.conditions.get(alarm_id)
        if cond is None:
            assert self.server is not None
            cond = await AlarmConditionNode.create(self.server, self.idx, seal.alarms_folder,
                                                   seal.node, seal.entry.name, alarm_id,
                                                   self._first_condition)
            self._first_condition = False
            seal.conditions[alarm_id] = cond
            self._link_condition(cond)
        return cond

    async def _watch_staleness(self) -> None:
        """Variables turn UncertainLastUsableValue when the node stops sending gaps."""
        while True:
            await asyncio.sleep(min(1.0, self.cfg.stale_s / 2))
            now = time.monotonic()
            for seal in self.seals.values():
                if seal.stale or not math.isfinite(seal.last_gap_wall_s):
                    continue
                if now - seal.last_gap_wall_s > self.cfg.stale_s:
                    seal.stale = True
                    for name in _GAP_VARS:
                        dv = await seal.vars[name].read_data_value()
                        await self.server.write_attribute_value(  # type: ignore[union-attr]
                            seal.vars[name].nodeid, ua.DataValue(
                                dv.Value, StatusCode=ua.StatusCode(
                                    ua.StatusCodes.UncertainLastUsableValue),
                                SourceTimestamp=dv.SourceTimestamp))
                    await self._set(seal, "TwinStatus", f"no data from the node for more than "
                                    f"{self.cfg.stale_s:g} s", ua.VariantType.String)
                    await self._set(seal, "TwinStatusLevel", 3, ua.VariantType.Byte)

    # ------------------------------------------------------------------ A&C methods
    def _link_methods(self) -> None:
        assert self.server is not None
        link = self.server.iserver.isession.add_method_callback
        link(ua.NodeId(ua.ObjectIds.AcknowledgeableConditionType_Acknowledge), self._m_ack)
        link(ua.NodeId(ua.ObjectIds.ShelvedStateMachineType_TimedShelve), self._m_shelve)
        link(ua.NodeId(ua.ObjectIds.ShelvedStateMachineType_Unshelve), self._m_unshelve)
        link(ua.NodeId(ua.ObjectIds.ShelvedStateMachineType_OneShotShelve), self._m_oneshot)

    def _link_condition(self, cond: AlarmConditionNode) -> None:
        """The instance's own copies of the methods (clients that call those)."""
        assert self.server is not None
        link = self.server.iserver.isession.add_method_callback
        cid = cond.condition_id
        for suffix, cb in ((".Acknowledge", self._m_ack),
                           (".ShelvingState.TimedShelve", self._m_shelve),
                           (".ShelvingState.Unshelve", self._m_unshelve),
                           (".ShelvingState.OneShotShelve", self._m_oneshot)):
            nid = ua.NodeId(f"{cid.Identifier}{suffix}", cid.NamespaceIndex)
            try:
                link(nid, cb)
            except KeyError:  # that method is not instantiated
                pass

    def _find(self, object_id: ua.NodeId) -> tuple[SealObject, AlarmConditionNode] | None:
        for seal in self.seals.values():
            for cond in seal.conditions.values():
                if object_id == cond.condition_id or (
                        cond.shelving_node is not None
                        and object_id == cond.shelving_node.nodeid):
                    return seal, cond
        return None

    def _operator(self) -> tuple[str, bool]:
        """(operator name, may act) of the calling session."""
        user = current_user()
        name = getattr(user, "name", None) or ANONYMOUS_NAME
        mgr = self.user_manager
        may = True if mgr is None or name == ANONYMOUS_NAME else mgr.may_act.get(name, False)
        return name, may

    async def _service(self, call: Any) -> ServiceAnswer:
        try:
            fut = call()
            return await asyncio.wait_for(asyncio.wrap_future(fut), self.cfg.service_timeout_s)
        except TimeoutError:
            return ServiceAnswer(False, "", error=f"no answer within "
                                 f"{self.cfg.service_timeout_s:g} s")

    async def _m_ack(self, parent: ua.NodeId, *args: ua.Variant) -> Any:
        """Acknowledge(EventId, Comment) on a condition: the node's acknowledge service."""
        found = self._find(parent)
        if found is None:
            return ua.StatusCode(ua.StatusCodes.BadNodeIdUnknown)
        seal, cond = found
        if len(args) < 2:
            return ua.StatusCode(ua.StatusCodes.BadArgumentsMissing)
        event_id = args[0].Value
        comment = args[1].Value
        comment_text = comment.Text if isinstance(comment, ua.LocalizedText) else str(
            comment or "")
        if event_id is None or bytes(event_id) not in cond.event_ids:
            return ua.StatusCode(ua.StatusCodes.BadEventIdUnknown)
        if cond.view is not None and cond.view.acked:
            return ua.StatusCode(ua.StatusCodes.BadConditionBranchAlreadyAcked)
        operator, may = self._operator()
        if not may:
            return ua.StatusCode(ua.StatusCodes.BadUserAccessDenied)
        if self.backend is None:
            return ua.StatusCode(ua.StatusCodes.BadNotSupported)
        # before the call: the node's new alarm state may arrive before its answer
        cond.pending_comment = (comment_text, operator)
        ans = await self._service(lambda: self.backend.acknowledge(  # type: ignore[union-attr]
            seal.entry.ns, cond.alarm_id, operator))
        return self._answer(cond, ans, "acknowledge")

    def _answer(self, cond: AlarmConditionNode, ans: ServiceAnswer, what: str) -> Any:
        """The method's result from the node's answer."""
        if not (ans.success and not ans.error):
            cond.pending_comment = None
        if ans.error:
            _log.warning("%s %s: %s", what, cond.alarm_id, ans.error)
            return ua.StatusCode(ua.StatusCodes.BadTimeout if "answer" in ans.error
                                 else ua.StatusCodes.BadNoCommunication)
        if not ans.success:
            _log.warning("%s %s refused by the node: %s", what, cond.alarm_id, ans.message)
            return ua.StatusCode(ua.StatusCodes.BadInvalidState)
        return []

    async def _shelve(self, parent: ua.NodeId, duration_s: float) -> Any:
        found = self._find(parent)
        if found is None:
            return ua.StatusCode(ua.StatusCodes.BadNodeIdUnknown)
        seal, cond = found
        operator, may = self._operator()
        if not may:
            return ua.StatusCode(ua.StatusCodes.BadUserAccessDenied)
        if self.backend is None:
            return ua.StatusCode(ua.StatusCodes.BadNotSupported)
        cond.pending_comment = ("", operator)
        ans = await self._service(lambda: self.backend.shelve(  # type: ignore[union-attr]
            seal.entry.ns, cond.alarm_id, duration_s, operator))
        return self._answer(cond, ans, "shelve")

    async def _m_shelve(self, parent: ua.NodeId, *args: ua.Variant) -> Any:
        """TimedShelve(ShelvingTime [ms]): the node's shelve service for that long."""
        if not args or not isinstance(args[0].Value, (int, float)):
            return ua.StatusCode(ua.StatusCodes.BadArgumentsMissing)
        ms = float(args[0].Value)
        if not (math.isfinite(ms) and 0.0 < ms <= 86_400_000.0):
            return ua.StatusCode(ua.StatusCodes.BadShelvingTimeOutOfRange)
        return await self._shelve(parent, ms / 1e3)

    async def _m_unshelve(self, parent: ua.NodeId, *args: ua.Variant) -> Any:
        """Unshelve(): the node's shelve service with duration 0."""
        return await self._shelve(parent, 0.0)

    async def _m_oneshot(self, parent: ua.NodeId, *args: ua.Variant) -> Any:
        """OneShotShelve: the node has no one-shot shelving."""
        return ua.StatusCode(ua.StatusCodes.BadNotSupported)
