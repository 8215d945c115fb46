"""Running the fleet on Dask distributed: an embedded ``LocalCluster`` or an existing cluster,
one task per bag to find its seals (:func:`~seal_monitor.fleet.jobs.plan_bag`) and one per
(bag, seal) to analyse it (:func:`~seal_monitor.fleet.jobs.analyse_job`).

Nothing here schedules: tasks are ``client.submit`` futures with ``retries``, collected with
``as_completed``, watched with the engine's ``progress`` bar on a terminal. A task that raises
is retried up to ``retries`` times by the engine; a task whose worker dies under it is
re-run by the scheduler on another worker (up to ``distributed.scheduler.allowed-failures``
times, default 3, then ``KilledWorker``). How often each happened is read back from the
scheduler's own task records (``suspicious`` and the retries left) and goes into the table.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .jobs import Job, Outcome, analyse_job, plan_bag
from .seals import Seal
from .table import error_row, row_from_doc

__all__ = ["FleetRun", "fleet_client", "run_fleet", "DEFAULT_RETRIES"]

#: Retries of a task that raised (``client.submit(..., retries=...)``).
DEFAULT_RETRIES = 2


@dataclass
class FleetRun:
    """What :func:`run_fleet` produced.

    ``rows``: the fleet table (dicts in :data:`~seal_monitor.fleet.table.FLEET_SCHEMA` order);
    ``outcomes``: per row the task's :class:`~seal_monitor.fleet.jobs.Outcome` (with its
    ``analyze --json`` document); ``wall_s``: wall time of the whole job [s]; ``workers``:
    workers of the cluster at the start; ``tasks``: analysis tasks submitted.
    """

    rows: list[dict[str, Any]]
    outcomes: list[Outcome]
    wall_s: float
    workers: int
    tasks: int
    seals_without_bag: list[str] = field(default_factory=list)


@contextlib.contextmanager
def fleet_client(scheduler: str | None = None, workers: int | None = None,
                 *, quiet: bool = True) -> Iterator[Any]:
    """A ``distributed.Client``: connected to ``scheduler`` (``tcp://HOST:PORT``), or to an
    embedded ``LocalCluster`` of ``workers`` processes (default: the machine's cores), one
    thread each, no dashboard. Closed (and the embedded cluster shut down) on exit."""
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, timeout="30s")
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None,
                           silence_logs=logging.ERROR if quiet else logging.WARNING)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def _scheduler_attempts(keys: list[str], retries: int) -> Callable[..., dict[str, Any]]:
    """A function for ``client.run_on_scheduler``: per key, (workers lost under the task,
    retries used). A closure, so it is pickled by value (the scheduler need not import us)."""

    def query(dask_scheduler: Any = None) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k in keys:
            ts = dask_scheduler.tasks.get(k)
            if ts is not None:
                out[k] = (int(ts.suspicious), max(int(retries) - int(ts.retries), 0))
        return out

    return query


def _attempt_info(client: Any, keys: list[str], retries: int) -> dict[str, tuple[int, int]]:
    if not keys:
        return {}
    try:
        return client.run_on_scheduler(_scheduler_attempts(keys, retries))
    except Exception as err:  # a scheduler refusing run_on_scheduler: attempts unknown
        logging.getLogger(__name__).warning("attempts not available from the scheduler: %s",
                                            err)
        return {}


def _size(path: str) -> int:
    p = Path(path)
    try:
        if p.is_dir():
            return sum(f.stat().st_size for f in p.iterdir() if f.is_file())
        return p.stat().st_size
    except OSError:
        return 0


def _row(o: Outcome, attempts: tuple[int, int] | None) -> dict[str, Any]:
    if o.doc is not None:
        row = row_from_doc(o.seal_id, o.bag, o.doc)
    else:
        row = error_row(o.seal_id, o.bag, o.error,
                        status="skipped" if o.skipped else "error")
    row["wall_s"] = o.wall_s or None
    row["analyze_command"] = o.command or None
    if attempts is None:  # the scheduler did not say (run_on_scheduler refused)
        row["attempts"] = None
        row["retry_note"] = "attempts not known"
    else:
        lost, raised = attempts
        row["attempts"] = 1 + lost + raised
        notes = ([f"worker lost {lost}x"] if lost else []) + ([f"raised {raised}x"]
                                                              if raised else [])
        row["retry_note"] = "; ".join(notes)
    return row


def _failed(fut: Any, seal_id: str, bag: str, command: str = "") -> Outcome:
    """The outcome of a future that erred after the engine's retries."""
    try:
        exc = fut.exception()
    except Exception as err:  # cancelled
        exc = err
    return Outcome(seal_id, bag, error=f"{type(exc).__name__}: {exc}", command=command)


def _sort_key(row: dict[str, Any]) -> tuple[Any, ...]:
    t = row["start_time_s"]
    return (row["seal_id"] == "", row["seal_id"], t if t is not None else float("inf"),
            row["bag"])


def run_fleet(
    client: Any,
    bags: Sequence[str | os.PathLike[str]],
    seals: Sequence[Seal],
    *,
    task: Callable[[Job], Outcome] = analyse_job,
    retries: int = DEFAULT_RETRIES,
    log: Callable[[str], None] | None = None,
    progress_bar: bool = False,
) -> FleetRun:
    """Analyse every seal of ``seals`` in every bag of ``bags`` on ``client``'s cluster.

    ``task``: the per-(bag, seal) function (default :func:`analyse_job`; any picklable
    callable taking a :class:`Job` and returning an :class:`Outcome`). ``retries``: engine
    retries of a task that raised. ``log(line)``: a line per finished analysis (when no
    ``progress_bar``). ``progress_bar``: show the engine's progress bar (on stderr). Bag paths
    must be readable at the same path on the workers (a shared file system).
    """
    from distributed import as_completed
    from distributed.diagnostics.progressbar import progress

    t0 = time.perf_counter()
    tok = uuid.uuid4().hex[:8]
    workers = len(client.scheduler_info(n_workers=-1).get("workers", {}))
    bag_list = [str(b) for b in bags]
    seal_list = list(seals)
    plan_keys = {f"fleet-plan-{tok}-{i}": b for i, b in enumerate(bag_list)}
    plan_futs = [client.submit(plan_bag, b, seal_list, key=k, retries=retries)
                 for k, b in plan_keys.items()]
    outcomes: dict[str, Outcome] = {}
    jobs: dict[str, Job] = {}
    job_futs = []
    for fut in as_completed(plan_futs):
        bag = plan_keys[fut.key]
        if fut.status != "finished":
            outcomes[fut.key] = _failed(fut, "", bag)
            continue
        found, rows = fut.result()
        for k, o in enumerate(rows):
            outcomes[f"{fut.key}-row{k}"] = o
        size = _size(bag)
        for job in found:
            key = f"fleet-analyse-{tok}-{len(jobs)}"
            jobs[key] = job
            # larger bags first: the engine's priority, so the last task is a short one
            job_futs.append(client.submit(task, job, key=key, retries=retries,
                                          priority=size))
    total = len(job_futs)
    if progress_bar and job_futs:
        with contextlib.redirect_stdout(sys.stderr):
            progress(job_futs)
    done = 0
    for fut in as_completed(job_futs):
        job = jobs[fut.key]
        if fut.status == "finished":
            outcomes[fut.key] = fut.result()
        else:
            outcomes[fut.key] = _failed(fut, job.seal.seal_id, job.bag, job.command_line())
        done += 1
        if log is not None and not progress_bar:
            o = outcomes[fut.key]
            what = ("error: " + o.error.splitlines()[0][:160]) if o.doc is None else (
                "partial (damaged bag)" if o.doc.get("damaged") else "ok")
            log(f"[{done}/{total}] {job.label}: {what}")
    info = _attempt_info(client, [f.key for f in plan_futs + job_futs], retries)
    plan_rows = {k: v for k, v in outcomes.items() if k.startswith("fleet-plan-")}
    rows_out: list[tuple[dict[str, Any], Outcome]] = []
    for key, o in outcomes.items():
        base = key.split("-row")[0] if key in plan_rows else key
        rows_out.append((_row(o, info.get(base)), o))
    rows_out.sort(key=lambda ro: _sort_key(ro[0]))
    found_ids = {j.seal.seal_id for j in jobs.values()} | {
        o.seal_id for o in outcomes.values() if o.seal_id}
    del plan_futs, job_futs
    return FleetRun(rows=[r for r, _ in rows_out], outcomes=[o for _, o in rows_out],
                    wall_s=time.perf_counter() - t0, workers=workers, tasks=total,
                    seals_without_bag=[s.seal_id for s in seal_list
                                       if s.seal_id not in found_ids])
