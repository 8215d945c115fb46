"""The queue of axial blocks on their way through the monitor: input order (mild
reordering by stamp), the processing backlog, load shedding, and chunk sizing under a
wall-clock budget from the measured processing rate.

Wall-clock times [s] are passed in by the caller (the monitor reads its clock in one place).
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .alarms import AlarmEvent
from .config import MonitorConfig
from .stream import BlockResult

__all__ = ["MIN_CHUNK", "BlockQueue"]

MIN_CHUNK = 32  # [samples] smallest chunk under a time budget


@dataclass(slots=True)
class _Queued:
    """One axial input block on its way through the monitor."""

    t0: float
    fs: float
    raw: np.ndarray
    z: np.ndarray
    frame_id: str
    n: int
    wall_s: float
    reject: str = ""  # whole-block rejection reason ("" = fine)
    valid: np.ndarray | None = None  # per sample: finite and within max_abs
    lohi: tuple[float, float] | None = None  # min and max of the gap of a one-chunk block
    shed: bool = False
    pos: int = 0  # samples processed so far
    gap: list[np.ndarray] = field(default_factory=list)
    lift: list[np.ndarray] = field(default_factory=list)
    results: list[BlockResult] = field(default_factory=list)
    events: list[AlarmEvent] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    rejected: int = 0
    proc_s: float = 0.0
    angle_used: bool = False
    angle_end0: float = -math.inf  # end of the angle history when it arrived [s]
    fresh: bool = True  # arrived after the last time the channel was declared stale
    fault_t: float = math.nan  # stamp [s] of a whole-block rejection's fault (NaN: last_t)

    @property
    def end_s(self) -> float:
        return self.t0 + (self.n - 1) / self.fs if self.n else self.t0

    @property
    def started(self) -> bool:
        return self.pos > 0


class BlockQueue:
    """The axial blocks queued (``items``, in input order), the processing rate measured
    [samples per wall second], and the load-shedding counts."""

    def __init__(self, config: MonitorConfig) -> None:
        self.config = config
        self.items: deque[_Queued] = deque()
        self.proc_rate = 0.0  # [samples/s] of wall time, measured (chunk sizing)
        self.blocks_shed = 0
        self.window_shed = 0  # samples shed since the last diagnostics window reset

    def __len__(self) -> int:
        return len(self.items)

    def insert(self, q: _Queued) -> None:
        """Queue a block: at the end, or (mild reordering) among the blocks not started yet,
        by stamp, when it is a little older than the last one."""
        items_q = self.items
        pos = len(items_q)
        if pos:
            start = 1 if items_q[0].started else 0
            items = list(items_q)[start:]
            if items and not any(i.reject for i in items) and (
                    items[-1].t0 - self.config.reinit_gap_s < q.t0 < items[-1].t0):
                pos = bisect.bisect_right([i.t0 for i in items], q.t0) + start
        items_q.insert(pos, q)

    def has_pending(self) -> bool:
        """Some queued block will be processed (not rejected, not shed)."""
        return any(not q.reject and not q.shed for q in self.items)

    def oldest_pending_s(self) -> float:
        """Stamp [s] of the first axial sample queued and not processed yet (inf: none)."""
        for q in self.items:
            if not (q.reject or q.shed) and math.isfinite(q.t0) and q.fs > 0:
                return q.t0 + q.pos / q.fs
        return math.inf

    def newest_end_s(self, default: float) -> float:
        """Stamp [s] of the newest sample of the blocks queued (not rejected), or default."""
        return max((q.end_s for q in self.items if not q.reject), default=default)

    def chunk_size(self, budget_left_s: float | None) -> int:
        """Samples in the next chunk: chunk_samples, or with a budget [s] of wall time left,
        what the measured processing rate fits into it (at least MIN_CHUNK), so one chunk
        never holds the caller for long."""
        chunk_max = max(int(self.config.chunk_samples), 1)
        if budget_left_s is None or self.proc_rate <= 0:
            return chunk_max
        return int(min(chunk_max, max(MIN_CHUNK, self.proc_rate * max(budget_left_s, 0.0))))

    def measured(self, n: int, wall_s: float) -> None:
        """n samples took wall_s [s] to process: the processing rate, smoothed."""
        if wall_s > 0:
            rate = n / wall_s  # samples per wall second, smoothed
            self.proc_rate = rate if self.proc_rate <= 0 else (
                0.7 * self.proc_rate + 0.3 * rate)

    def backlog_age_s(self, wall_now: float) -> float:
        """Wall-clock age [s] at wall_now of the oldest queued block not started (0 if
        none), whether it waits for the processor or for its angle data: a block that waits
        ages (how long a wait can last is bounded by the monitor's release rules)."""
        for q in self.items:
            if q.reject or q.shed or q.started:
                continue
            return max(wall_now - q.wall_s, 0.0)
        return 0.0

    def shed(self, limit_s: float, wall_now: float,
             covered: Callable[[float, _Queued], bool]) -> int:
        """Load shedding: when the backlog is older than limit_s [s] (wall clock), mark shed
        every queued block not started that arrived more than a quarter of that before
        wall_now [s]. Returns the samples shed."""
        if self.backlog_age_s(wall_now) <= limit_s:
            return 0
        keep_after = wall_now - 0.25 * limit_s
        shed = 0
        for q in self.items:
            if q.started or q.reject or q.shed:
                continue
            if q.wall_s > keep_after or not covered(q.end_s, q):
                break  # newer blocks, or waiting for data rather than for the processor
            q.shed = True
            shed += q.n
            self.blocks_shed += 1
        self.window_shed += shed
        return shed
