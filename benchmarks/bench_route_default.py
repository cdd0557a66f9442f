"""Wall time and peak memory of the default ``sailopt route`` (the README's first command) as a whole process.

Runs ``sailopt route --json`` on the shipped sample ``--repeat`` times (after one warm-up run that
fills numba's and CasADi's caches) and prints the median wall time, the peak resident memory and
the route's timings. ``--tree DIR`` times another checkout of sailopt with this interpreter (for
a before/after comparison: ``git worktree add /tmp/before <rev>``).

Run: ``python benchmarks/bench_route_default.py [--repeat 3] [--tree DIR]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_once(tree: Path) -> tuple[float, dict]:
    """One ``sailopt route --json`` process in ``tree``: wall seconds and its JSON output."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    began = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "sailopt.cli", "route", "--json"], cwd=tree, env=env,
                         capture_output=True, text=True, check=True)
    return time.perf_counter() - began, json.loads(out.stdout)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--tree", type=Path, default=REPO, help="sailopt checkout to time (default: this one)")
    args = parser.parse_args(argv)
    run_once(args.tree)  # warm-up: compiled caches
    walls, result = [], {}
    for _ in range(args.repeat):
        wall, result = run_once(args.tree)
        walls.append(wall)
    peak_gb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1e6
    timings = ", ".join(f"{k} {v:.2f} s" for k, v in result["timings_s"].items())
    print(f"{args.tree}: median wall {statistics.median(walls):.2f} s over {args.repeat} runs "
          f"({', '.join(f'{w:.2f}' for w in walls)}), peak {peak_gb:.2f} GB; "
          f"route {result['duration_s'] / 3600:.2f} h; {timings}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
