"""``seal-monitor demo``: the shipped N370 bags replayed over DDS into the live node."""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HELP = """Run the live digital-twin node on the shipped bags, end to end over DDS.

For each of two N370 bags (bags/n370_healthy, then bags/n370_separation_800hz: 800 Hz 150 um
axial, the paper's rotor ring separation case) the demo starts `seal-monitor node` as its own
process (preset n370, use_sim_time:=true), replays the bag into it with `seal-monitor replay
--clock --wait-subscribers 1`, and prints what the node publishes as it arrives: one line per
second of measurement time with the predicted gap statistics, one line per alarm event. The
node is restarted between the two bags (each bag starts at the same stamps, and a fresh node
shows each case on its own). It ends with a summary: blocks, samples, alarms by kind, gap
range. Everything runs on an isolated ROS domain (localhost only); no input is read.

exit status: 0 done; 1 a step failed (the message says which; node log tail printed)."""

PROG = "seal-monitor demo"
BAGS = ("n370_healthy", "n370_separation_800hz")
PRESET = "n370"
NODE_START_TIMEOUT_S = 90.0
NO_PROGRESS_TIMEOUT_S = 120.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``seal-monitor demo``."""
    parser.add_argument("--bags-dir", metavar="DIR", default=None,
                        help="folder holding the shipped bags (default: the repository's bags/)")
    parser.add_argument("--rate", type=float, default=1.0, metavar="R",
                        help="replay rate (default 1: real time)")


class DemoError(RuntimeError):
    """A step of the demo failed; the message says which."""


def _default_bags_dir() -> Path:
    return Path(__file__).resolve().parents[2] / "bags"


def _out(text: str) -> None:
    print(text, flush=True)


def _um(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x * 1e6:.3f} um"


def _wait(cond: Any, timeout_s: float, graph: Any, what: str, alive: Any = None) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if alive is not None and not alive():
            raise DemoError(f"{what}: the process ended")
        if time.monotonic() > deadline:
            raise DemoError(f"{what}: not done after {timeout_s:g} s")
        graph.spin_once(0.05)


def _tail(path: Path, n: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return "(no log)"


def _stop(proc: subprocess.Popen) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return int(proc.returncode)


def _one_bag(bag: Path, env: dict[str, str], tmp: Path, graph: Any,
             rate: float) -> dict[str, Any]:
    from seal_monitor.bags import BagSource
    from seal_monitor.twin.names import AXIAL_TOPIC

    with BagSource(bag) as src:
        desc = src.describe()
        axial = src.check_topics([AXIAL_TOPIC], msgtype="Waveform")[0]
        blocks = src.topics[axial].count or 0
        scenario = desc.scenario
    t0 = scenario.t0_s if scenario is not None else (desc.start_ns or 0) / 1e9
    _out(f"\n== {bag.name}: {scenario.description if scenario else ''}")
    _out(f"   {blocks} blocks on {axial}; starting the node (preset {PRESET}, sim time)")
    node_log = tmp / f"node_{bag.name}.log"
    py = sys.executable
    with open(node_log, "w") as logf:
        proc = subprocess.Popen(
            [py, "-m", "seal_monitor.cli", "node", "--ros-args", "-p", f"preset:={PRESET}",
             "-p", "use_sim_time:=true", "-p", "qos.depth:=2000", "-p", "seal_id:=demo",
             # a fresh alarm state for each bag (no state file carried over), and no load
             # shedding: the separation case is computed slower than real time, the node
             # works through its queue instead of dropping blocks, each axial block waiting
             # for its angle block however far behind it runs (as analyze does)
             "-p", "state_file:=none", "-p", "max_latency_s:=3600.0",
             "-p", "channel_skew_s:=10.0"],
            env=env, stdin=subprocess.DEVNULL, stdout=logf, stderr=subprocess.STDOUT)
    watch = graph.watch(t0)
    replay_proc = None
    try:
        _wait(lambda: graph.node_is_up(watch), NODE_START_TIMEOUT_S, graph, "starting the node",
              alive=lambda: proc.poll() is None)
        _out("   node up; replaying with /clock")
        replay_proc = subprocess.Popen(
            [py, "-m", "seal_monitor.cli", "replay", str(bag), "--clock", "--rate", str(rate),
             "--wait-subscribers", "1", "--wait-timeout", "60", "--quiet"],
            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)
        deadline_rx = time.monotonic() + NO_PROGRESS_TIMEOUT_S
        while watch.blocks < blocks:
            graph.spin_once(0.05)
            if proc.poll() is not None:
                raise DemoError(f"the node ended (status {proc.returncode}) after "
                                f"{watch.blocks} of {blocks} blocks")
            if replay_proc.poll() not in (None, 0):
                said = replay_proc.stdout.read().strip() if replay_proc.stdout else ""
                raise DemoError(f"replay failed (status {replay_proc.returncode}): {said}")
            if watch.last_rx > deadline_rx - NO_PROGRESS_TIMEOUT_S:
                deadline_rx = watch.last_rx + NO_PROGRESS_TIMEOUT_S
            if time.monotonic() > deadline_rx:
                raise DemoError(f"no output from the node for {NO_PROGRESS_TIMEOUT_S:g} s "
                                f"({watch.blocks} of {blocks} blocks)")
        end = time.monotonic() + 1.0  # late alarm events of the last block
        while time.monotonic() < end:
            graph.spin_once(0.05)
        watch.finish()
        out, _ = replay_proc.communicate(timeout=30)
        summary = [ln for ln in out.splitlines() if ln.startswith("replay ")]
        if summary:
            _out(f"   {summary[-1]}")
    except BaseException:
        watch.finish()
        if replay_proc is not None and replay_proc.poll() is None:
            replay_proc.kill()
            replay_proc.wait()
        _stop(proc)
        sys.stderr.write(f"{PROG}: node log ({node_log}):\n{_tail(node_log)}\n")
        raise
    finally:
        graph.unwatch(watch)
    rc = _stop(proc)
    if rc != 0:
        raise DemoError(f"the node exited with status {rc}:\n{_tail(node_log)}")
    return {"bag": bag.name, "blocks": watch.blocks, "samples": watch.samples,
            "alarms": dict(watch.alarms), "gap_min": watch.gap_min, "gap_max": watch.gap_max}


def run(args: argparse.Namespace) -> int:
    """Run the demo; returns the exit status."""
    bags_dir = Path(args.bags_dir) if args.bags_dir else _default_bags_dir()
    bags = [bags_dir / b for b in BAGS]
    missing = [str(b) for b in bags if not b.exists()]
    if missing:
        print(f"{PROG}: error: missing bag(s) {', '.join(missing)}; regenerate them with "
              f"`python scripts/make_bags.py`", file=sys.stderr)
        return 1
    if not args.rate > 0:
        print(f"{PROG}: error: --rate must be > 0", file=sys.stderr)
        return 2
    from seal_monitor.ros.env import claim_domain_id, isolated_dds_env

    tmp = Path(tempfile.mkdtemp(prefix="seal_monitor_demo_"))
    claim = claim_domain_id()
    env = isolated_dds_env(claim.domain_id, tmp / "ros_log")
    for name in list(os.environ):
        if name not in env:
            del os.environ[name]
    os.environ.update(env)
    _out(f"seal-monitor demo: ROS domain {claim.domain_id} (localhost only), logs in {tmp} "
         "(kept only if the demo fails)")
    from seal_monitor.ros.demo import DemoGraph

    graph = DemoGraph()
    results = []
    t_start = time.monotonic()
    try:
        for bag in bags:
            results.append(_one_bag(bag, env, tmp, graph, args.rate))
    except DemoError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    finally:
        graph.close()
        claim.release()
    shutil.rmtree(tmp, ignore_errors=True)
    _out(f"\n== summary ({time.monotonic() - t_start:.1f} s)")
    for r in results:
        alarms = ", ".join(f"{k} x{v}" for k, v in sorted(r["alarms"].items())) or "none"
        _out(f"  {r['bag']:<24} {r['blocks']:4d} blocks, {r['samples']:6d} samples, gap "
             f"{_um(r['gap_min'])} .. {_um(r['gap_max'])}; alarms: {alarms}")
    return 0
