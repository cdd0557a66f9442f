"""How often the search's FIFO assumption fails on real forecasts, and what waiting would gain.

The time-dependent Dijkstra is exact when leaving a node later never arrives earlier (FIFO).
For every passage of ``bench_route_fidelity.py`` this prints:

* the share of (roadmap edge, departure time) pairs, drawn at random over the passage's
  roadmap and the first 72 h of the forecast, where leaving 10 min, 1 h or 3 h later arrives
  earlier (each edge sailed by ``kernels.segment_time``, the route physics);
* on the route found, the time a boat could save by waiting at its waypoints: leg by leg, the
  best wait among 0, 10, 20, 30 min, 1, 2 and 3 h (greedy, so a lower bound on what a search
  with waiting would find along that path).

Run: ``python benchmarks/bench_route_fifo.py [--pairs 20000] [--markdown docs/tables/route_fifo.md]``
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_route_fidelity import PASSAGES
from report import emit_table

from sailopt.boat import read_polar
from sailopt.errors import NoRouteError
from sailopt.routing import kernels
from sailopt.routing.evaluate import epoch_seconds
from sailopt.routing.planner import plan_route
from sailopt.weather import open_forecast

DELAYS_S = (600.0, 3600.0, 3 * 3600.0)
WAITS_S = (0.0, 600.0, 1200.0, 1800.0, 3600.0, 7200.0, 10800.0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=20000)
    parser.add_argument("--nodes", type=int, default=3000)
    parser.add_argument("--markdown", type=Path, help="also write the table to this file")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    lines = [f"FIFO on the fidelity passages ({args.pairs} random edge departures each; `bench_route_fifo.py`):", "",
             "| passage | leaving later arrives earlier: 10 min / 1 h / 3 h later | route time waiting would save |",
             "|---|---|---|"]
    for name, grib, polar_path, points, offset_h, manoeuvre_s in PASSAGES:
        if not (Path(grib).is_file() and Path(polar_path).is_file()):
            continue
        wind = open_forecast(grib)
        polar = read_polar(polar_path)
        depart = wind.time[0] + np.timedelta64(int(offset_h * 3600), "s")
        try:
            plan = plan_route(wind, polar, points, depart, nodes=args.nodes,
                              tack_time_s=manoeuvre_s, gybe_time_s=manoeuvre_s, refine=False)
        except NoRouteError:
            continue
        graph = plan.roadmap.graph
        env = kernels.sailing_env(wind, polar)
        pieces = kernels.piece_limits(wind)
        t0 = epoch_seconds(depart)
        t_end = min(float(env[0][2][-1]), t0 + 72 * 3600.0) - 4 * 3600.0
        src = graph.src()
        edges = rng.integers(0, graph.n_edges, args.pairs)
        starts = rng.uniform(t0, t_end, args.pairs)
        lat, lon = graph.lat, graph.lon
        fails = []
        for delay in DELAYS_S:
            n_bad = n_ok = 0
            for e, t in zip(edges, starts, strict=True):
                a, b = int(src[e]), int(graph.dst[e])
                leg = (lat[a], lon[a], lat[b], lon[b], *pieces, env)
                now = t + kernels.segment_time(t, *leg)
                later = t + delay + kernels.segment_time(t + delay, *leg)
                if np.isfinite(now) and np.isfinite(later):
                    n_ok += 1
                    n_bad += later < now
            fails.append(100.0 * n_bad / max(n_ok, 1))
        route = plan.route
        waiting = no_wait = t0  # both without manoeuvre times (segment_time has none): like with like
        for k in range(route.n_waypoints - 1):
            leg = (route.lat[k], route.lon[k], route.lat[k + 1], route.lon[k + 1], *pieces, env)
            waiting = min(waiting + w + kernels.segment_time(waiting + w, *leg) for w in WAITS_S)
            no_wait += kernels.segment_time(no_wait, *leg)
        gain_text = f"{100.0 * (no_wait - waiting) / (no_wait - t0):.3f}%"
        lines.append(f"| {name} | {fails[0]:.2f}% / {fails[1]:.2f}% / {fails[2]:.2f}% | {gain_text} |")
        print(lines[-1], file=sys.stderr)
    text = "\n".join(lines) + "\n"
    emit_table(text, args.markdown)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
