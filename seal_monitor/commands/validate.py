"""``seal-monitor validate``: regenerate docs/validation.md, docs/presets.md and their figures
from the paper's cases."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = """Run every validation case of the paper (Tables 1-3: contact seal separation band and
its boundary against eq. 3, NC-6.3 two-mass, N370 three-mass at 800 Hz / 150 um, the two- vs
three-mass safe frequency, Type 28SC stage 2 at 500 Hz / 55 um, frequency responses) through
the same monitor as the live node, and write validation.md, presets.md and figures/ into
--out (default: docs/ of this repository). Takes about a minute."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--out DIR, --no-figures."""
    default = Path(__file__).resolve().parents[2] / "docs"
    parser.add_argument("--out", type=Path, default=default, help="output folder")
    parser.add_argument("--no-figures", action="store_true", help="tables only")


def run(args: argparse.Namespace) -> int:
    """0 when every case ran (whatever its verdict)."""
    from ..twin.validation import run_all

    args.out.mkdir(parents=True, exist_ok=True)
    cases = run_all(args.out, figures=not args.no_figures)
    for c in cases:
        print(f"{c.verdict:>15}  {c.name}")
    print(f"wrote {args.out / 'validation.md'} and {args.out / 'presets.md'}", file=sys.stderr)
    return 0
