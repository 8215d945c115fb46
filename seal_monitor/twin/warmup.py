"""Compile the engine's numba kernels into their on-disk cache (``cache=True``), so the node,
the bag tools and the tests start warm. ``python -m seal_monitor.twin.warmup``; the set-up
script runs it after installing. Takes 10-60 s on a cold cache, well under a second warm."""

from __future__ import annotations

import sys
import time

import numpy as np


def warm() -> float:
    """Run a short block through every kernel variant the product uses; returns seconds."""
    from ..physics.presets import build_model, load_preset
    from .stream import StreamingTwin

    t0 = time.perf_counter()
    t = np.arange(200) / 20000.0
    z = 5e-6 * np.sin(2 * np.pi * 60 * t)
    for preset, use_angle in (("n370", True), ("n370", False), ("contact_compressor", False)):
        tw = StreamingTwin(build_model(load_preset(preset)), use_angle=use_angle)
        tw.advance(0.0, 20000.0, z, 1e-5 * z if use_angle else None)
    return time.perf_counter() - t0


def main() -> int:
    """Entry point: prints how long the warm-up took."""
    dt = warm()
    print(f"numba kernels ready in {dt:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
