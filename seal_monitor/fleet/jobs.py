"""The fleet's tasks: which seals a bag holds (:func:`plan_bag`), and one seal's analysis of one
bag (:func:`analyse_job`), run on the Dask workers.

:func:`analyse_job` calls :func:`seal_monitor.bags.analyze.analyze_bag`, the code
``seal-monitor analyze`` runs, with the options a seal's entry gives, and returns the
document ``analyze --json`` prints (``to_dict()`` plus ``"report": None``). Errors that say
something about the bag or the seal (:class:`seal_monitor.bags.BagError`, ``ValueError`` for a
bad seal, ``OSError``) are returned as an outcome, not raised: retrying them would give the
same answer. Anything else is raised, and the engine retries it.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .seals import Seal

__all__ = ["Job", "Outcome", "plan_bag", "analyse_job", "match_topic"]


@dataclass(frozen=True)
class Job:
    """One task: ``seal``'s analysis of ``bag`` on the bag topic ``axial_topic`` (resolved)."""

    seal: Seal
    bag: str
    axial_topic: str

    @property
    def label(self) -> str:
        """``seal id @ bag`` for messages."""
        return f"{self.seal.seal_id} @ {self.bag}"

    def analyze_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``analyze_bag`` (the seal's options, the resolved topic)."""
        kw = self.seal.analyze_kwargs()
        kw["axial_topic"] = self.axial_topic
        return kw

    def command_line(self) -> str:
        """The equivalent ``seal-monitor analyze ... --json`` command line."""
        return self.seal.command_line(self.bag, self.axial_topic) + " --json"


@dataclass(frozen=True)
class Outcome:
    """What a task found.

    ``doc``: the ``analyze --json`` document (``None`` when nothing was analysed);
    ``error``: why not (``"Type: message"``); ``seal_id``/``bag`` name the row; ``wall_s``,
    ``cpu_s``: the task's wall and CPU time (its worker process) [s]; ``pid``: that process.
    """

    seal_id: str
    bag: str
    doc: dict[str, Any] | None = None
    error: str = ""
    command: str = ""
    wall_s: float = 0.0
    pid: int = 0
    cpu_s: float = 0.0
    skipped: bool = False  # the bag holds none of the seals' topics (not an error)


def match_topic(requested: str, available: Sequence[str]) -> list[str]:
    """The bag topics ``requested`` names, as ``analyze`` resolves them: exact, with a leading
    ``/``, or (relative names) every ``.../requested``. One result: found; several:
    ambiguous; none: absent."""
    if requested in available:
        return [requested]
    if not requested.startswith("/"):
        if f"/{requested}" in available:
            return [f"/{requested}"]
        return sorted(t for t in available if t.endswith(f"/{requested}"))
    return []


def _err(err: BaseException) -> str:
    return f"{type(err).__name__}: {err}"


def plan_bag(bag: str, seals: Sequence[Seal]) -> tuple[list[Job], list[Outcome]]:
    """Which of ``seals`` are recorded in ``bag``: the jobs to run, and rows to report now.

    A seal is in the bag when its axial topic names exactly one of the bag's topics. Reported
    at once: a bag that cannot be opened (one row, seal id ``""``, or one per seal whose
    ``bags`` globs name it), a seal whose topic is ambiguous in the bag, a seal whose ``bags``
    globs name the bag but whose topic is not in it, and a bag holding no seal's topic
    (``skipped``).
    """
    from ..bags import BagError, BagSource

    wanted = [s for s in seals if s.wants(bag)]
    named = [s for s in wanted if s.bag_globs]
    t0 = time.perf_counter()
    src = BagSource([bag])
    try:
        src.open()
        topics = list(src.topics)
    except (BagError, OSError, ValueError) as err:
        ids = [s.seal_id for s in named] or [""]
        return [], [Outcome(sid, bag, error=_err(err), wall_s=time.perf_counter() - t0,
                            pid=os.getpid()) for sid in ids]
    finally:
        src.close()
    jobs: list[Job] = []
    rows: list[Outcome] = []
    for s in wanted:
        found = match_topic(s.axial_topic, topics)
        if len(found) == 1:
            jobs.append(Job(s, bag, found[0]))
        elif found:
            rows.append(Outcome(s.seal_id, bag, error=(
                f"FleetError: topic {s.axial_topic} is ambiguous in {bag}: {', '.join(found)} "
                "(give the seal a namespace or axial_topic in the seals file)"), pid=os.getpid()))
        elif s.bag_globs:
            rows.append(Outcome(s.seal_id, bag, error=(
                f"FleetError: topic {s.axial_topic} is not in {bag} (its bags globs name it); "
                f"it holds: {', '.join(topics) or 'nothing'}"), pid=os.getpid()))
    if not jobs and not rows:
        rows.append(Outcome("", bag, skipped=True, pid=os.getpid(), error=(
            f"no seal of the seals file is recorded in it; it holds: "
            f"{', '.join(topics) or 'nothing'}")))
    return jobs, rows


def analyse_job(job: Job) -> Outcome:
    """Run ``job`` through ``analyze_bag`` (the ``analyze`` code) and return its outcome."""
    from ..bags import BagError
    from ..bags.analyze import analyze_bag

    t0, c0 = time.perf_counter(), time.process_time()
    try:
        result = analyze_bag([job.bag], **job.analyze_kwargs())
    except (BagError, OSError, ValueError) as err:
        return Outcome(job.seal.seal_id, job.bag, error=_err(err), command=job.command_line(),
                       wall_s=time.perf_counter() - t0, cpu_s=time.process_time() - c0,
                       pid=os.getpid())
    doc = result.to_dict()
    doc["report"] = None  # as analyze --json without --report
    return Outcome(job.seal.seal_id, job.bag, doc=doc, command=job.command_line(),
                   wall_s=time.perf_counter() - t0, cpu_s=time.process_time() - c0,
                   pid=os.getpid())
