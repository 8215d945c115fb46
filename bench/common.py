"""Shared pieces of the benchmarks: machine description, timing, scenarios, twins.

Timing: every figure is the best of ``repeat`` runs (the machine is shared, so the best run is
the one least disturbed by other work), in wall time and in this thread's CPU time. Real-time
factor = simulated time / time taken.
"""

from __future__ import annotations

import os

# The twin's compiled loop does no linear algebra; BLAS worker threads spinning after a scipy
# call (the linearisation, the film tables) would only compete with it for the two cores.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import datetime  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

FS_HZ = 20000.0
BLOCK = 400  # 20 ms at 20 kHz, the live node's block

# Healthy operation and the paper's failure cases (preset: (f [Hz], amplitude [m])).
HEALTHY = (60.0, 5e-6)
FAILURE = {
    "n370": (800.0, 150e-6),
    "type28sc_stage2": (500.0, 55e-6),
    "contact_compressor": (2450.0 / (2 * np.pi), 120e-6),  # in its separation band
}
ANGLE_AMP_RAD = 20e-6  # rotor face tilt amplitude where the angle is used


def machine() -> dict[str, str]:
    """nproc, CPU model, load, versions, date: what the figures were measured on."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        load = "n/a"
    import numba
    import scipy

    return {
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "nproc": str(os.cpu_count()),
        "cpu": cpu,
        "load average (1/5/15 min)": load,
        "python": platform.python_version(),
        "numpy / scipy / numba": f"{np.__version__} / {scipy.__version__} / {numba.__version__}",
    }


def print_machine() -> None:
    for k, v in machine().items():
        print(f"  {k}: {v}")


def signal(f_hz: float, amp_m: float, dur_s: float, *, angle: bool = False,
           ramp_s: float = 0.02, fs: float = FS_HZ) -> tuple[np.ndarray, np.ndarray | None]:
    """Rotor face axial displacement (and tilt) samples: a sine faded in over ramp_s."""
    t = np.arange(int(round(dur_s * fs))) / fs
    env = np.where(t < ramp_s, 0.5 * (1 - np.cos(np.pi * t / ramp_s)), 1.0) if ramp_s > 0 else 1
    z = amp_m * env * np.sin(2 * np.pi * f_hz * t)
    a = ANGLE_AMP_RAD * env * np.sin(2 * np.pi * f_hz * t + 0.7) if angle else None
    return z, a


_models: dict[str, object] = {}


def compiled(preset: str):
    """The preset's CompiledChain (cached); raises what the preset raises if it cannot build."""
    if preset not in _models:
        from seal_monitor.physics.chain import compile_chain
        from seal_monitor.physics.presets import build_model, load_preset

        _models[preset] = compile_chain(build_model(load_preset(preset)))
    return _models[preset]


def try_compiled(preset: str):
    """(CompiledChain, None) or (None, why it does not build)."""
    try:
        return compiled(preset), None
    except Exception as exc:  # a benchmark reports, it does not fail
        return None, f"{type(exc).__name__}: {exc}"


@dataclass
class Run:
    """One timed engine run."""

    samples: int
    wall_s: float
    cpu_s: float
    stats: np.ndarray
    gap_m: np.ndarray = field(repr=False)
    gap_axial_m: np.ndarray = field(repr=False)
    liftoff_m: np.ndarray = field(repr=False)
    ok: bool = True

    @property
    def sim_s(self) -> float:
        return self.samples / FS_HZ

    @property
    def rtf_wall(self) -> float:
        return self.sim_s / self.wall_s

    @property
    def rtf_cpu(self) -> float:
        return self.sim_s / self.cpu_s

    @property
    def samples_per_s(self) -> float:
        return self.samples / self.cpu_s

    def per_sample(self, i: int) -> float:
        return float(self.stats[i]) / self.samples


def run_twin(cc, z: np.ndarray, a: np.ndarray | None, *, use_angle: bool, block: int = BLOCK,
             repeat: int = 3, twin_cls=None, **twin_kw) -> Run:
    """Best of `repeat` runs of a fresh twin over z (and a) in blocks of `block` samples.
    The twin is built and its compiled code loaded before the clock starts. twin_cls: a
    module with another StreamingTwin (the baseline)."""
    if twin_cls is None:
        from seal_monitor.twin.stream import StreamingTwin
    else:
        StreamingTwin = twin_cls.StreamingTwin

    best: Run | None = None
    for _ in range(repeat):
        tw = StreamingTwin(cc, use_angle=use_angle, **twin_kw)
        tw.advance(0.0, FS_HZ, z[:1], None if a is None else a[:1])  # initialise + warm up
        tw.stats[:] = 0
        outs = []
        w0, c0 = time.perf_counter(), time.thread_time()
        for i in range(1, z.size, block):
            outs.append(tw.advance(i / FS_HZ, FS_HZ, z[i:i + block],
                                   None if a is None else a[i:i + block]))
        w1, c1 = time.perf_counter(), time.thread_time()
        stats = np.zeros(9, dtype=np.int64)
        stats[:tw.stats.size] = tw.stats
        r = Run(z.size - 1, w1 - w0, c1 - c0, stats,
                np.concatenate([o.gap_m for o in outs]),
                np.concatenate([o.gap_axial_m for o in outs]),
                np.concatenate([o.rotor_ring_liftoff_m for o in outs]),
                all(o.ok for o in outs))
        if best is None or r.cpu_s < best.cpu_s:
            best = r
    assert best is not None
    return best


def table(rows: list[list[str]], header: list[str]) -> str:
    """A plain text table (also valid Markdown)."""
    cols = [header] + rows
    w = [max(len(str(r[i])) for r in cols) for i in range(len(header))]
    line = lambda r: "| " + " | ".join(str(c).ljust(w[i]) for i, c in enumerate(r)) + " |"  # noqa: E731
    out = [line(header), "|" + "|".join("-" * (x + 2) for x in w) + "|"]
    out += [line(r) for r in rows]
    return "\n".join(out)


def baseline(commit: str):
    """The engine as it was at `commit`: the physics package, the presets and the streaming
    twin (twin/stream.py, or physics/twin.py before the twin package) read with ``git show``
    and written to ``/tmp/seal_monitor_base-<commit>`` as the package ``seal_monitor_base``
    (written once, so numba's disk cache of a second run is reused). The whole physics
    package comes from the commit, so the base side does not depend on work in progress in
    the working tree. Returns (twin module, build function) or raises RuntimeError."""
    import importlib
    import subprocess

    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", "-C", str(REPO), *args], check=True,
                                  capture_output=True, text=True).stdout
        except (OSError, subprocess.CalledProcessError) as exc:
            raise RuntimeError(f"git {' '.join(args)}: {exc}") from exc

    sha = git("rev-parse", "--short", commit).strip()
    root = Path(f"/tmp/seal_monitor_base-{sha}")
    pkg = root / "seal_monitor_base"
    names = git("ls-tree", "-r", "--name-only", sha, "seal_monitor/physics",
                "seal_monitor/presets", "seal_monitor/twin/stream.py").split()
    if not (pkg / "__init__.py").exists():
        for name in names:
            rel = Path(name).relative_to("seal_monitor")
            dest = pkg / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            text = git("show", f"{sha}:{name}")
            dest.write_text(text.replace("seal_monitor.physics", "seal_monitor_base.physics"))
        for sub in ("", "twin"):
            init = pkg / sub / "__init__.py"
            init.parent.mkdir(parents=True, exist_ok=True)
            init.write_text("")
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    twin_mod = ("seal_monitor_base.twin.stream" if "seal_monitor/twin/stream.py" in names
                else "seal_monitor_base.physics.twin")
    twin = importlib.import_module(twin_mod)
    chain = importlib.import_module("seal_monitor_base.physics.chain")
    presets = importlib.import_module("seal_monitor_base.physics.presets")

    def build(preset: str):
        return chain.compile_chain(presets.build_model(presets.load_preset(preset)))

    return twin, build
