"""Benchmark 3: the live node end to end: 20 ms blocks at 20 kHz (axial and angle) published in
real time from another process; latency from a block's publication to its GapPrediction being
received, samples lost (published but neither predicted nor counted as rejected/shed by the
node), node CPU and peak RSS.

Three processes per case on an isolated DDS domain (localhost only, own ROS_LOG_DIR and
ROS_HOME): the node (``seal-monitor node --params-file seal_monitor/params/<preset>.yaml``), a
publisher (this file, hidden ``--publisher`` mode) that sends block k at t0 + k x 20 ms on
CLOCK_MONOTONIC (a fixed schedule: no drift; a late block is sent at once, never skipped), and
this process, which receives seal/gap, seal/alarms and /diagnostics. GapPredictions are
matched to blocks by their stamp (the block's first sample time), not by order.

Latency reference: the publisher's clock just before it publishes the block's first message
(angle, then axial). The node's arrival time is not in GapPrediction, so publish -> receive
is an upper bound of arrival -> receive (it also holds DDS transport in and out). Also shown:
publish -> the node's write of the GapPrediction (the DDS source timestamp: excludes delivery
to this process), and the node's own arrival -> output figures from /diagnostics
(``processing_latency_s`` of the last block per period, ``processing_latency_max_s`` per
period). The first ``--warmup-blocks`` (50) blocks of a case are left out of the latency
and CPU figures (not of the sample accounting).

    .venv/bin/python bench/bench_live_latency.py                    # 4 cases, ~21 s each
    .venv/bin/python bench/bench_live_latency.py --cases n370_healthy --duration 3600  # soak
    .venv/bin/python bench/bench_live_latency.py --cases healthy --duration 5          # quick
"""

from __future__ import annotations

import argparse
import array
import gc
import json
import math
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import common as C
import numpy as np

PERIOD_S = C.BLOCK / C.FS_HZ  # 20 ms
PERIOD_NS = int(round(PERIOD_S * 1e9))
T0_NS = 1_000 * 1_000_000_000  # stamp of block 0 [ns] (measurement time)
RAMP_S = 0.02  # fade-in, as common.signal
PARAMS_DIR = C.REPO / "seal_monitor" / "params"
VENV_BIN = Path(sys.executable).parent


@dataclass(frozen=True)
class Case:
    preset: str
    label: str
    f_hz: float
    amp_m: float


CASES: dict[str, Case] = {
    "n370_healthy": Case("n370", f"healthy {C.HEALTHY[0]:.0f} Hz / {C.HEALTHY[1] * 1e6:.0f} um",
                         *C.HEALTHY),
    **{f"{p}_impacts": Case(p, f"impacts {f:.0f} Hz / {a * 1e6:.0f} um", f, a)
       for p, (f, a) in C.FAILURE.items()},
}
GROUPS = {"healthy": ["n370_healthy"],
          "impacts": [k for k in CASES if k.endswith("_impacts")]}


def use_angle(preset: str) -> bool:
    """The shipped params file's use_angle (contact seals: one probe, axial-only)."""
    for line in (PARAMS_DIR / f"{preset}.yaml").read_text().splitlines():
        s = line.strip()
        if s.startswith("use_angle:"):
            return s.split(":", 1)[1].strip().lower() == "true"
    return True


def block_samples(f_hz: float, amp_m: float, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Block k of common.signal(f_hz, amp_m, ..., angle=True), computed on its own."""
    t = (k * C.BLOCK + np.arange(C.BLOCK)) / C.FS_HZ
    env = np.where(t < RAMP_S, 0.5 * (1 - np.cos(np.pi * t / RAMP_S)), 1.0)
    w = 2 * np.pi * f_hz * t
    return amp_m * env * np.sin(w), C.ANGLE_AMP_RAD * env * np.sin(w + 0.7)


# ------------------------------------------------------------------------------ publisher
def publisher(cfg: dict) -> int:
    """The publisher process: waits for the node's subscriptions, then publishes
    cfg["blocks"] blocks paced at one per 20 ms; writes its timings to cfg["out"]."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from seal_monitor_msgs.msg import Waveform

    n, ns, angle = int(cfg["blocks"]), cfg["ns"], bool(cfg["angle"])
    rclpy.init()
    node = rclpy.create_node("bench_live_publisher")
    qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE)
    pub_z = node.create_publisher(Waveform, f"{ns}/rotor/axial_displacement", qos)
    pub_a = node.create_publisher(Waveform, f"{ns}/rotor/angle", qos) if angle else None
    pubs = [p for p in (pub_z, pub_a) if p is not None]
    gc.collect()
    gc.freeze()  # no full-collection pauses in the paced loop (as the node does)
    deadline = time.monotonic() + float(cfg["timeout_s"])
    while not all(p.get_subscription_count() >= 1 for p in pubs):
        if time.monotonic() > deadline:
            print("publisher: the node's subscriptions never matched", flush=True)
            return 1
        time.sleep(0.01)  # discovery runs in DDS threads; nothing to spin here

    def msg_of(k: int, x: np.ndarray) -> Waveform:
        m = Waveform()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(T0_NS + k * PERIOD_NS,
                                                            1_000_000_000)
        m.header.frame_id = "bench_probe"
        m.sample_rate_hz = C.FS_HZ
        m.samples = array.array("d", x.tobytes())
        return m

    target = np.zeros(n)
    t_mono = np.zeros(n)
    t_real = np.zeros(n, dtype=np.int64)
    t_done = np.zeros(n)
    ru0 = resource.getrusage(resource.RUSAGE_SELF)
    start = time.monotonic() + 0.05
    print(f"publisher: matched, {n} blocks from monotonic {start:.6f}", flush=True)
    for k in range(n):
        z, a = block_samples(cfg["f_hz"], cfg["amp_m"], k)
        mz = msg_of(k, z)
        ma = msg_of(k, a) if pub_a is not None else None
        target[k] = start + k * PERIOD_S
        while (d := target[k] - time.monotonic()) > 0:
            time.sleep(d)
        t_mono[k] = time.monotonic()
        t_real[k] = time.time_ns()
        if pub_a is not None:
            pub_a.publish(ma)
        pub_z.publish(mz)
        t_done[k] = time.monotonic()
    ru1 = resource.getrusage(resource.RUSAGE_SELF)
    acked = all(p.wait_for_all_acked(Duration(seconds=30)) for p in pubs)
    np.savez(cfg["out"], target=target, t_mono=t_mono, t_real=t_real, t_done=t_done,
             cpu_s=(ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime),
             wall_s=t_done[-1] - t_mono[0] if n else 0.0, acked=acked)
    node.destroy_node()
    rclpy.try_shutdown()
    print(f"publisher: done, all acknowledged: {acked}", flush=True)
    return 0


# ------------------------------------------------------------------------------ helpers
def sleeper(out: str) -> int:
    """The machine's own latency floor, in a process of its own: sleep 1 ms again and again
    until SIGTERM/SIGINT and record how late each wake-up was; written to ``out`` (npz)."""
    late: list[float] = []
    stop: list[int] = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    while not stop:
        t = time.monotonic()
        time.sleep(0.001)
        late.append(time.monotonic() - t - 0.001)
    np.savez(out, late=np.array(late))
    return 0


def proc_cpu_s(pid: int) -> float:
    """utime + stime of a process (all its threads) [s] from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def proc_runq_wait_s(pid: int) -> float:
    """Time the process's threads spent runnable but waiting for a CPU [s] (schedstat,
    summed over its threads): how much the machine's other work held the node back."""
    total = 0
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            total += int((task / "schedstat").read_text().split()[1])
        except (OSError, IndexError, ValueError):
            continue  # a thread that just ended
    return total * 1e-9


def proc_hwm_mb(pid: int) -> float:
    """Peak resident set size (VmHWM) of a process [MB]."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return math.nan


def child_cmd(cmd: list[str]) -> list[str]:
    """``cmd`` so that the child gets SIGTERM if this process dies without cleaning up
    (SIGKILL): ``setpriv --pdeathsig`` where util-linux has it (it execs, same pid)."""
    sp = shutil.which("setpriv")
    return [sp, "--pdeathsig", "TERM", "--", *cmd] if sp else cmd


def stop_proc(proc: subprocess.Popen | None, sig: int = signal.SIGINT,
              timeout: float = 30.0) -> int | None:
    """Signal a child and wait for it; SIGKILL after ``timeout``."""
    if proc is None:
        return None
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    return proc.returncode


def tail(path: Path, n: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return ""


def pct(x: np.ndarray, q: float) -> float:
    return float(np.percentile(x, q)) if x.size else math.nan


def ms(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    return f"{x * 1e3:.1f}" if x < 1.0 else f"{x * 1e3:,.0f}"


@dataclass
class Result:
    name: str
    case: Case
    angle: bool
    blocks: int = 0
    warmup: int = 0
    lat_cb: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    lat_cb_processed: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    lat_src: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    warmup_max_s: float = math.nan
    pub_late_max_s: float = math.nan
    pub_late_5ms: int = 0
    spikes_near_late: int = 0
    pub_cpu_pct: float = math.nan
    sleep_late: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    published: int = 0
    published_angle: int = 0
    answered_blocks: int = 0
    duplicate_answers: int = 0
    unknown_answers: int = 0
    answered_samples: int = 0
    predicted: int = 0
    rejected_gp: int = 0
    diag: dict = field(default_factory=dict)
    diag_final: bool = False
    twin_message: str = ""
    shedding_windows: int = 0
    windows: int = 0
    node_lat_last: list = field(default_factory=list)
    node_lat_max: list = field(default_factory=list)
    node_rtf: list = field(default_factory=list)
    callback_max: list = field(default_factory=list)
    alarms: dict = field(default_factory=dict)
    cpu_pct: float = math.nan
    runq_pct: float = math.nan
    rss_mb: float = math.nan
    window_s: float = math.nan
    node_rc: int | None = None
    error: str = ""
    notes: list = field(default_factory=list)

    @property
    def shed(self) -> int:
        return int(self.diag.get("axial", {}).get("samples_shed", -1))

    @property
    def lost(self) -> int:
        """Published axial samples with no GapPrediction sample accounting for them
        (neither predicted nor counted rejected)."""
        return self.published - self.predicted - self.rejected_gp


TWIN_KEYS = ("processing_latency_s", "processing_latency_max_s", "real_time_factor",
             "callback_max_s", "load_shedding", "_message")


def parse_diag(arr, seal_id: str) -> dict[str, dict[str, str]]:
    out = {}
    for s in arr.status:
        if s.hardware_id != seal_id:
            continue
        for key in ("axial", "angle", "twin"):
            if s.name.endswith(": twin" if key == "twin" else f": {key} input"):
                out[key] = {kv.key: kv.value for kv in s.values}
                out[key]["_message"] = s.message
    return out


def num(d: dict, key: str, default: float = math.nan) -> float:
    try:
        return float(d[key])
    except (KeyError, ValueError):
        return default


def progress_line(name: str, pub_log: Path, t_cb: np.ndarray, seen: np.ndarray,
                  warmup: int, counts: dict, blocks: int) -> None:
    """One line of progress for long runs; latency here is against the publisher's
    schedule (its start time from its log), so it includes the publisher's own lateness."""
    start = math.nan
    for line in tail(pub_log, 5).splitlines():
        if " from monotonic " in line:
            start = float(line.rsplit(" ", 1)[1])
    k = np.nonzero(seen[warmup:])[0] + warmup
    lat = t_cb[k] - (start + k * PERIOD_S)
    print(f"    [{name}] {counts['answered']:,} of {blocks:,} blocks answered; vs schedule "
          f"p50 {ms(pct(lat, 50))} / p99 {ms(pct(lat, 99))} / max "
          f"{ms(float(lat.max()) if lat.size else math.nan)} ms; samples rejected "
          f"{counts['rejected']:,}", flush=True)


# ------------------------------------------------------------------------------ one case
def run_case(name: str, case: Case, blocks: int, warmup: int, env: dict[str, str],
             tmp: Path, progress_s: float) -> Result:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from seal_monitor_msgs.msg import GapPrediction, SealAlarm

    angle = use_angle(case.preset)
    res = Result(name, case, angle, blocks=blocks, warmup=warmup)
    ns = f"/bench_{name}"
    seal_id = f"bench_{name}"
    cdir = tmp / name
    cdir.mkdir(parents=True, exist_ok=True)
    node_log = cdir / "node.log"
    pub_log = cdir / "publisher.log"
    pub_out = cdir / "publisher.npz"
    sleep_out = cdir / "sleeper.npz"

    # per-block records, indexed by block number (from the stamp)
    t_cb = np.full(blocks, math.nan)
    src_ns = np.zeros(blocks, dtype=np.int64)
    seen = np.zeros(blocks, dtype=bool)
    nan_block = np.zeros(blocks, dtype=bool)  # a GapPrediction with no finite gap (shed...)
    counts = {"measured": 0, "answered_samples": 0, "predicted": 0, "rejected": 0, "dup": 0,
              "unknown": 0, "answered": 0}
    diag_log: list[tuple[float, dict]] = []  # (receipt time, the twin's values we use)
    last_diag: list[tuple[float, dict]] = []
    alarms: dict[str, int] = {}
    alarm_text: dict[str, str] = {}

    def on_gap(msg, info) -> None:
        now = time.monotonic()
        st = msg.header.stamp
        k_f = (st.sec * 1_000_000_000 + st.nanosec - T0_NS) / PERIOD_NS
        k = int(round(k_f))
        g = np.frombuffer(msg.gap_m, np.float64) if len(msg.gap_m) else np.zeros(0)
        if not (0 <= k < blocks) or abs(k_f - k) > 1e-3:
            counts["unknown"] += 1
            return
        if seen[k]:
            counts["dup"] += 1
            return
        seen[k] = True
        t_cb[k] = now
        src_ns[k] = info.get("source_timestamp", 0) if isinstance(info, dict) else 0
        counts["answered"] += 1
        counts["measured"] += k >= warmup
        counts["answered_samples"] += g.size
        fin = int(np.isfinite(g).sum())
        nan_block[k] = fin == 0
        counts["predicted"] += fin
        counts["rejected"] += int(msg.samples_rejected)

    t_end_ns = T0_NS + blocks * PERIOD_NS  # measurement time of the end of the stream

    def on_alarm(msg) -> None:
        if msg.active:  # raised while the stream ran, or after it (stale input at the end)
            st = msg.header.stamp
            late = st.sec * 1_000_000_000 + st.nanosec > t_end_ns
            key = msg.alarm_id + (" (after the stream ended)" if late else "")
            alarms[key] = alarms.get(key, 0) + 1
            if "FAULT" in msg.alarm_id and key not in alarm_text:
                alarm_text[key] = msg.text  # faults: not the scenario's physics; say why

    def on_diag(msg) -> None:
        d = parse_diag(msg, seal_id)
        if d:
            now = time.monotonic()
            last_diag[:] = [(now, d)]
            tw = d.get("twin", {})
            diag_log.append((now, {k: tw.get(k, "") for k in TWIN_KEYS}))

    node_env = dict(env)
    node_env["ROS_HOME"] = str(cdir / "ros_home")
    node_cmd = [str(VENV_BIN / "seal-monitor"), "node", "--ros-args", "--params-file",
                str(PARAMS_DIR / f"{case.preset}.yaml"), "-p", f"seal_id:={seal_id}",
                "-r", f"__ns:={ns}"]
    cfg = {"blocks": blocks, "ns": ns, "angle": angle, "f_hz": case.f_hz,
           "amp_m": case.amp_m, "out": str(pub_out), "timeout_s": 60.0}
    pub_cmd = [sys.executable, str(Path(__file__).resolve()), "--publisher", json.dumps(cfg)]

    node_proc = pub_proc = sleep_proc = None
    node_f = pub_f = None
    mnode = executor = None
    try:
        node_f = node_log.open("w")
        node_proc = subprocess.Popen(child_cmd(node_cmd), env=node_env, stdout=node_f,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        mnode = rclpy.create_node(f"bench_live_{name}")
        qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
        sub_gap = mnode.create_subscription(GapPrediction, f"{ns}/seal/gap", on_gap, qos)
        mnode.create_subscription(SealAlarm, f"{ns}/seal/alarms", on_alarm, qos)
        mnode.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
        executor = SingleThreadedExecutor()
        executor.add_node(mnode)
        gc.collect()
        gc.freeze()  # no full-collection pauses while receiving (as the node does)

        def spin_until(cond, timeout: float) -> bool:
            end = time.monotonic() + timeout
            while not cond():
                if time.monotonic() > end:
                    return False
                if node_proc.poll() is not None:
                    raise RuntimeError(f"node exited with {node_proc.returncode}:\n"
                                       f"{tail(node_log)}")
                executor.spin_once(timeout_sec=0.01)
            return True

        t_launch = time.monotonic()
        if not spin_until(lambda: sub_gap.get_publisher_count() >= 1, 180.0):
            raise RuntimeError(f"node's seal/gap never matched:\n{tail(node_log)}")
        res.notes.append(f"node up (seal/gap matched) {time.monotonic() - t_launch:.1f} s "
                         "after launch")
        pub_f = pub_log.open("w")
        sleep_proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--sleeper", str(sleep_out)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)
        pub_proc = subprocess.Popen(child_cmd(pub_cmd), env=env, stdout=pub_f,
                                    stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    cwd=str(C.REPO))
        cpu_a = cpu_b = None  # (monotonic, node CPU [s], node run-queue wait [s])
        t_pub_exit = None
        next_progress = time.monotonic() + progress_s if progress_s > 0 else math.inf
        while True:
            if node_proc.poll() is not None:
                raise RuntimeError(f"node exited with {node_proc.returncode} during the run:"
                                   f"\n{tail(node_log)}")
            executor.spin_once(timeout_sec=0.005)
            now = time.monotonic()
            if cpu_a is None and counts["measured"]:
                cpu_a = (now, proc_cpu_s(node_proc.pid), proc_runq_wait_s(node_proc.pid))
            if cpu_b is None and seen[-1]:
                cpu_b = (now, proc_cpu_s(node_proc.pid), proc_runq_wait_s(node_proc.pid))
            if counts["answered"] >= blocks:
                break
            if t_pub_exit is None and pub_proc.poll() is not None:
                t_pub_exit = now
                if pub_proc.returncode != 0:
                    raise RuntimeError(f"publisher failed ({pub_proc.returncode}):\n"
                                       f"{tail(pub_log)}")
            if t_pub_exit is not None and now - t_pub_exit > 30.0:
                res.notes.append(f"gave up waiting: {blocks - counts['answered']} blocks "
                                 "unanswered 30 s after the last publish")
                break
            if now >= next_progress:
                next_progress += progress_s
                progress_line(name, pub_log, t_cb, seen, warmup, counts, blocks)
        if cpu_b is None:
            cpu_b = (time.monotonic(), proc_cpu_s(node_proc.pid),
                     proc_runq_wait_s(node_proc.pid))
        if pub_proc.wait(timeout=60) != 0:
            raise RuntimeError(f"publisher failed ({pub_proc.returncode}):\n{tail(pub_log)}")
        stop_proc(sleep_proc, signal.SIGTERM, timeout=10)
        if sleep_out.exists():
            res.sleep_late = np.load(sleep_out)["late"]
        # final accounting: a /diagnostics message that has seen every published sample
        pub = np.load(pub_out)
        n_pub = blocks * C.BLOCK

        def settled() -> bool:
            if not last_diag or last_diag[0][0] < cpu_b[0]:
                return False
            d = last_diag[0][1]
            ax, an = d.get("axial", {}), d.get("angle", {})
            return (num(ax, "samples_received") >= n_pub and num(ax, "samples_queued") == 0
                    and (not angle or num(an, "samples_received") >= n_pub))

        res.diag_final = spin_until(settled, 5.0)
        res.diag = last_diag[0][1] if last_diag else {}
        during = [d for t, d in diag_log if t <= cpu_b[0]]  # before the stream's end
        if during:
            res.twin_message = during[-1].get("_message", "")
        res.rss_mb = proc_hwm_mb(node_proc.pid)
        if cpu_a is not None and cpu_b[0] > cpu_a[0]:
            res.window_s = cpu_b[0] - cpu_a[0]
            res.cpu_pct = 100 * (cpu_b[1] - cpu_a[1]) / res.window_s
            res.runq_pct = 100 * (cpu_b[2] - cpu_a[2]) / res.window_s
        # per-block latencies (measured window: blocks >= warmup)
        sl = slice(warmup, blocks)
        ok = seen[sl]
        res.lat_cb = (t_cb[sl] - pub["t_mono"][sl])[ok]
        res.lat_cb_processed = (t_cb[sl] - pub["t_mono"][sl])[ok & ~nan_block[sl]]
        src_ok = ok & (src_ns[sl] > 0)
        res.lat_src = (src_ns[sl] - pub["t_real"][sl])[src_ok] * 1e-9
        w = seen[:warmup]
        if w.any():
            res.warmup_max_s = float(np.max(t_cb[:warmup][w] - pub["t_mono"][:warmup][w]))
        late = pub["t_mono"] - pub["target"]
        res.pub_late_max_s = float(late.max())
        res.pub_late_5ms = int((late > 0.005).sum())
        # latency spikes within 2 blocks of a late publication: the machine stalled both
        near = np.convolve(late > 0.005, np.ones(5), mode="same")[sl][ok] > 0
        res.spikes_near_late = int(((res.lat_cb > 0.010) & near).sum())
        if float(pub["wall_s"]) > 0:
            res.pub_cpu_pct = 100 * float(pub["cpu_s"]) / float(pub["wall_s"])
        if not bool(pub["acked"]):
            res.notes.append("publisher: not every block acknowledged by the node")
        res.published = n_pub
        res.published_angle = n_pub if angle else 0
        res.answered_blocks = counts["answered"]
        res.duplicate_answers = counts["dup"]
        res.unknown_answers = counts["unknown"]
        res.answered_samples = counts["answered_samples"]
        res.predicted = counts["predicted"]
        res.rejected_gp = counts["rejected"]
        t_from = cpu_a[0] + 1.1 if cpu_a is not None else math.inf  # windows after warm-up
        for t, tw in diag_log:
            if t_from <= t <= cpu_b[0] + 0.5:
                res.node_lat_last.append(num(tw, "processing_latency_s"))
                res.node_lat_max.append(num(tw, "processing_latency_max_s"))
                res.node_rtf.append(num(tw, "real_time_factor"))
                res.callback_max.append(num(tw, "callback_max_s"))
                res.windows += 1
                res.shedding_windows += tw.get("load_shedding") == "true"
        res.alarms = {k: (v, alarm_text.get(k, "")) for k, v in alarms.items()}
        ax = res.diag.get("axial", {})
        if (num(ax, "samples_processed") != res.predicted
                or num(ax, "samples_rejected") != res.rejected_gp):
            res.notes.append(
                f"node's /diagnostics disagree with the GapPredictions: processed "
                f"{ax.get('samples_processed')} vs {res.predicted} finite, rejected "
                f"{ax.get('samples_rejected')} vs {res.rejected_gp}")
    except Exception as exc:  # a benchmark reports, it does not fail
        res.error = f"{type(exc).__name__}: {exc}"
    finally:
        if pub_proc is not None and pub_proc.poll() is None:
            stop_proc(pub_proc, timeout=10)
        if sleep_proc is not None and sleep_proc.poll() is None:
            stop_proc(sleep_proc, signal.SIGTERM, timeout=10)
        if mnode is not None:
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            mnode.destroy_node()
        res.node_rc = stop_proc(node_proc)
        for f in (node_f, pub_f):
            if f is not None:
                f.close()
    out = tail(node_log, 400)
    if "Traceback" in out:
        res.notes.append(f"node log has a traceback ({node_log})")
    if res.node_rc not in (0, None):
        res.notes.append(f"node exit status {res.node_rc}")
    return res


# ------------------------------------------------------------------------------ report
def report(results: list[Result]) -> None:
    if not results:
        print("  no case completed")
        return
    main_rows, lat_rows, acc_rows = [], [], []
    for r in results:
        name = f"{r.name} ({r.case.label}{', +angle' if r.angle else ', axial only'})"
        if r.error:
            main_rows.append([name, "failed: " + r.error.splitlines()[0]] + [""] * 9)
            continue
        lc = r.lat_cb
        main_rows.append([
            name, f"{lc.size:,}", ms(pct(lc, 50)), ms(pct(lc, 99)),
            ms(float(lc.max()) if lc.size else math.nan), f"{r.published:,}",
            f"{r.predicted:,}", f"{r.shed:,}", f"{r.lost:,}",
            f"{r.cpu_pct:.0f}", f"{r.rss_mb:.0f}"])
        nl = np.array([x for x in r.node_lat_last if math.isfinite(x)])
        nm = np.array([x for x in r.node_lat_max if math.isfinite(x)])
        rtf = np.array([x for x in r.node_rtf if math.isfinite(x)])
        cbm = np.array([x for x in r.callback_max if math.isfinite(x)])
        ls = r.lat_src
        lp = r.lat_cb_processed
        lat_rows.append([
            r.name, f"{ms(pct(ls, 50))} / {ms(pct(ls, 99))} / "
                    f"{ms(float(ls.max()) if ls.size else math.nan)}",
            f"{ms(pct(nl, 50))} / {ms(float(nm.max()) if nm.size else math.nan)}",
            f"{ms(pct(lp, 50))} / {ms(pct(lp, 99))} / "
            f"{ms(float(lp.max()) if lp.size else math.nan)} ({lp.size:,})",
            f"{int((lc > 0.010).sum())} / {int((lc > PERIOD_S).sum())} "
            f"({r.spikes_near_late})",
            f"{ms(r.pub_late_max_s)} ({r.pub_late_5ms})",
            f"{np.median(rtf):.1f}" if rtf.size else "-",
            ms(float(cbm.max()) if cbm.size else math.nan),
            f"{r.runq_pct:.1f}",
        ])
        ax, an = r.diag.get("axial", {}), r.diag.get("angle", {})
        rej_other = r.rejected_gp - max(r.shed, 0)
        acc_rows.append([
            r.name, f"{r.answered_blocks:,} / {r.blocks:,}"
            + (f" (+{r.duplicate_answers} dup)" if r.duplicate_answers else "")
            + (f" (+{r.unknown_answers} unknown)" if r.unknown_answers else ""),
            ax.get("samples_received", "?"), ax.get("samples_processed", "?"),
            f"{r.rejected_gp:,} ({rej_other:,} not shed)", ax.get("samples_missing", "?"),
            (f"{an.get('samples_received', '?')} of {r.published_angle:,}, "
             f"{an.get('samples_rejected', '?')} rejected") if r.angle else "not used",
            ("yes" if ax.get("accounted") == "true" else "NO")
            + ("" if r.diag_final else " (not final)"),
        ])
    print(C.table(main_rows, [
        "case", "blocks", "median [ms]", "p99 [ms]", "max [ms]", "samples published",
        "samples predicted", "shed", "lost", "node CPU [% of a core]", "node RSS [MB]"]))
    print()
    print("Latency detail (measured window; publish -> GapPrediction received above):")
    print(C.table(lat_rows, [
        "case", "publish -> node's write p50 / p99 / max [ms]",
        "node arrival -> output (diag) p50 / max [ms]",
        "processed blocks only p50 / p99 / max [ms] (blocks)",
        "blocks > 10 / > 20 ms (> 10 ms near a late publish)",
        "publisher late max [ms] (> 5 ms)", "node RTF (diag)", "node callback max [ms]",
        "node run-queue wait [%]"]))
    print()
    print("Sample accounting (all blocks, warm-up included; node figures from its last "
          "/diagnostics):")
    print(C.table(acc_rows, [
        "case", "GapPredictions / blocks", "axial received by node", "processed",
        "rejected in GapPredictions", "missing (stamp gaps)", "angle received", "accounted"]))
    for r in results:
        extra = []
        if r.alarms:
            extra.append("alarms raised: " + ", ".join(
                f"{k} x{v}" + (f" ({text!r})" if text else "")
                for k, (v, text) in sorted(r.alarms.items())))
        if math.isfinite(r.warmup_max_s):
            extra.append(f"warm-up blocks' latency max {ms(r.warmup_max_s)} ms")
        if math.isfinite(r.window_s):
            extra.append(f"CPU window {r.window_s:.1f} s")
        if math.isfinite(r.pub_cpu_pct):
            extra.append(f"publisher CPU {r.pub_cpu_pct:.0f} %")
        if r.windows:
            extra.append(f"load shedding in {r.shedding_windows} of {r.windows} "
                         "/diagnostics periods")
        if r.twin_message:
            extra.append(f"last twin status during the stream: {r.twin_message}")
        if r.sleep_late.size:
            sl = r.sleep_late
            extra.append(
                f"machine floor (a 1 ms sleep in a process of its own, {sl.size:,} times): "
                f"late p50 / p99 / p99.9 / max {ms(pct(sl, 50))} / {ms(pct(sl, 99))} / "
                f"{ms(pct(sl, 99.9))} / {ms(float(sl.max()))} ms, > 10 ms "
                f"{int((sl > 0.010).sum())} times")
        print(f"  {r.name}: " + "; ".join(r.notes + extra))


# ------------------------------------------------------------------------------ main
def main(argv: list[str] | None = None) -> list[Result]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="cases: " + ", ".join(CASES)
                                 + "; groups: healthy, impacts, all\n\n"
                                 + __doc__.rsplit("\n\n", 1)[1])
    ap.add_argument("--cases", default="all",
                    help="comma-separated case names or groups (default: all)")
    ap.add_argument("--duration", type=float, default=21.0, metavar="SECONDS",
                    help="publishing time per case, warm-up included (default 21 s: 1,050 "
                         "blocks, 1,000 measured); 3600 for the hour-long soak")
    ap.add_argument("--warmup-blocks", type=int, default=50,
                    help="blocks left out of the latency and CPU figures (default 50)")
    ap.add_argument("--progress", type=float, default=None, metavar="SECONDS",
                    help="print progress this often (default: every 60 s for runs over 2 min)")
    ap.add_argument("--keep", action="store_true", help="keep the logs' temporary folder")
    ap.add_argument("--publisher", help=argparse.SUPPRESS)  # the publisher process
    ap.add_argument("--sleeper", help=argparse.SUPPRESS)  # the machine's latency floor
    args = ap.parse_args(argv)
    if args.publisher:
        sys.exit(publisher(json.loads(args.publisher)))
    if args.sleeper:
        sys.exit(sleeper(args.sleeper))
    names: list[str] = []
    for item in (x.strip() for x in args.cases.split(",")):
        if not item:
            continue
        add = list(CASES) if item == "all" else GROUPS.get(item, [item])
        for n in add:
            if n not in CASES:
                ap.error(f"unknown case {n!r}; known: {', '.join(CASES)}")
            if n not in names:
                names.append(n)
    blocks = int(round(args.duration / PERIOD_S))
    if blocks <= args.warmup_blocks:
        ap.error(f"--duration {args.duration} s is {blocks} blocks: not more than the "
                 f"{args.warmup_blocks} warm-up blocks")
    progress = args.progress if args.progress is not None else (
        60.0 if args.duration > 120 else 0.0)
    if argv is None:  # run as a script (run_all.py prints the machine itself)
        print("seal_monitor benchmark 3 (issue 6)")
        C.print_machine()
    print(f"Benchmark 3: live node latency ({blocks:,} blocks of {C.BLOCK} samples / "
          f"{PERIOD_S * 1e3:.0f} ms per case at {C.FS_HZ / 1e3:.0f} kHz, real time, the first "
          f"{args.warmup_blocks} left out of latency and CPU)")
    try:
        import rclpy

        from seal_monitor.ros.env import claim_domain_id, isolated_dds_env
    except ImportError as exc:
        print(f"  skipped (ROS 2 not importable: {exc})")
        return []
    tmp = Path(tempfile.mkdtemp(prefix="seal_monitor-bench-live-"))
    claim = claim_domain_id()
    env = isolated_dds_env(claim.domain_id, tmp / "ros_log")
    env["ROS_HOME"] = str(tmp / "ros_home")
    saved = dict(os.environ)
    os.environ.update(env)
    print(f"  ROS_DOMAIN_ID {claim.domain_id}, localhost only; logs in {tmp}")
    results: list[Result] = []
    t_all = time.monotonic()

    def on_term(_sig, _frame):
        raise KeyboardInterrupt  # SIGTERM: stop the case's processes like Ctrl-C does

    try:
        old_term = signal.signal(signal.SIGTERM, on_term)
    except ValueError:  # not the main thread
        old_term = None
    try:
        from rclpy.signals import SignalHandlerOptions

        # no rclpy signal handlers: Ctrl-C is a KeyboardInterrupt, and every case's finally
        # stops its processes on the way out
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        for n in names:
            t0 = time.monotonic()
            load = os.getloadavg()[0]
            try:
                r = run_case(n, CASES[n], blocks, args.warmup_blocks, env, tmp, progress)
            except KeyboardInterrupt:
                print(f"  interrupted during {n}: its processes are stopped; the cases done "
                      "so far follow")
                break
            r.notes.append(f"load average {load:.2f} at start, {os.getloadavg()[0]:.2f} at "
                           f"end; case took {time.monotonic() - t0:.0f} s")
            results.append(r)
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
        rclpy.try_shutdown()
        claim.release()
        os.environ.clear()
        os.environ.update(saved)
    report(results)
    print("  latency = publish (publisher's CLOCK_MONOTONIC just before the block's first "
          "message) -> GapPrediction callback here: an upper bound of the node's arrival -> "
          "receive; 'node's write' = the GapPrediction's DDS source timestamp (CLOCK_REALTIME)")
    print("  near a late publish: within 2 blocks of one the publisher sent > 5 ms late "
          "(both held up at once: the machine, not the node)")
    print("  node run-queue wait: time the node's threads were runnable but waiting for a "
          "CPU (schedstat), in % of the window: what other work on the machine cost it")
    print(f"  lost = published - predicted - rejected (NaN in GapPredictions, shed included); "
          f"total {time.monotonic() - t_all:.0f} s")
    if args.keep or any(r.error for r in results):
        print(f"  logs kept in {tmp}")
    else:
        shutil.rmtree(tmp, ignore_errors=True)
    return results


if __name__ == "__main__":
    main()
