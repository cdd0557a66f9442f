"""sailopt's router against the isochrone router ``weatherrouting`` (PyPI 0.2.3) on the same passages.

Both routers get the same GRIB (through sailopt's WindField: bilinear in space, linear in time),
the same polar file, start, goal, departure and the same land mask (global_land_mask, checked
along whole segments). Manoeuvre times are 0 for sailopt, because weatherrouting has none.

weatherrouting (``LinearBestIsoRouter``) steps isochrones of ``--dt`` hours, tries headings every
5° off the wind, keeps a point only if it is closer to the goal than its parent (so it cannot
detour), and calls the goal reached when an isochrone point is within 10 nm of it; its ETA is
that isochrone's time, short of the goal, on its own clock. Both routers' paths are therefore
timed in one physics: the independent fine-step check (:mod:`sailopt.routing.sailcheck`), the
peer's path closed by a last leg to the goal.

Needs ``pip install weatherrouting==0.2.3`` (a benchmark-only dependency). The second passage
uses the shared real data (../shared/data or $SAILOPT_SHARED_DATA) and is skipped without it.

Run: ``python benchmarks/bench_route_peer.py [--nodes 3000] [--dt 1.0] [--markdown docs/tables/route_peer.md]``
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from report import emit_table

from sailopt.boat import read_polar
from sailopt.geo import distance_m
from sailopt.routing.land import LandMask
from sailopt.routing.planner import plan_route
from sailopt.routing.sailcheck import sail_check
from sailopt.weather import open_forecast

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SAILOPT_SHARED_DATA", REPO.parent / "shared" / "data"))
NM = 1852.0

PASSAGES = [
    # name, grib, polar, start, goal, departure (None: first forecast time)
    ("sample Brittany->Galicia, robotic polar", REPO / "weather_samples" / "gfs-synthetic-biscay-0p25.grb2",
     REPO / "sailopt" / "data" / "robotic_sailboat.pol", (47.3, -3.6), (43.7, -8.3), None),
    ("GFS 2026-03-04 06z Biscay, Class 40", SHARED / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2",
     SHARED / "polars" / "opencpn" / "Class_40.pol", (47.0, -5.5), (43.8, -8.5), None),
    ("GFS 2026-03-04 06z western approaches, Class 40", SHARED / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2",
     SHARED / "polars" / "opencpn" / "Class_40.pol", (49.0, -6.0), (46.0, -12.0), "2026-03-05T06:00"),
    # ocean passages
    ("GFS 2026-03-04 06z Lisbon->Madeira, Class 40", SHARED / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2",
     SHARED / "polars" / "opencpn" / "Class_40.pol", (38.6, -9.7), (32.9, -16.5), None),
    ("GFS 2026-03-04 06z Finisterre->Sao Miguel, Class 40", SHARED / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2",
     SHARED / "polars" / "opencpn" / "Class_40.pol", (43.3, -9.6), (37.6, -25.0), None),
    ("GFS 2026-03-04 06z Ushant->Madeira, Class 40", SHARED / "grib" / "gfs-0p25-ne-atlantic-2026030406.grb2",
     SHARED / "polars" / "opencpn" / "Class_40.pol", (48.4, -5.6), (32.9, -16.5), None),
]


class _Grib:
    """weatherrouting's Grib interface on a sailopt WindField: ``get_wind_at(t, lat, lon) -> (twd, tws)``."""

    def __init__(self, wind):
        from weatherrouting.grib import Grib  # noqa: F401  (only to fail early without the package)

        self.wind = wind
        self.calls = 0

    def get_wind_at(self, t, lat, lon):
        self.calls += 1
        when = np.datetime64(t.replace(tzinfo=None), "s")
        s = self.wind.sample(when, lat, lon, mask=True)
        if not bool(s.inside):
            return None
        return float(s.twd), float(s.tws)


def _plain_polar_file(path: Path) -> Path:
    """A copy without comment lines (weatherrouting's reader expects the header first)."""
    lines = [ln for ln in path.read_text(encoding="utf-8", errors="replace").splitlines() if not ln.startswith("#")]
    with tempfile.NamedTemporaryFile("w", suffix=".pol", delete=False) as handle:
        handle.write("\n".join(lines) + "\n")
    return Path(handle.name)


def run_peer(wind, polar_path: Path, start, goal, depart: np.datetime64, dt_h: float, land: LandMask):
    import weatherrouting as wr
    from weatherrouting.routers.linearbestisorouter import LinearBestIsoRouter

    polar = wr.Polar(str(_plain_polar_file(polar_path)))
    grib = _Grib(wind)

    def lines_validity(latlons):
        a = np.asarray(latlons, dtype=float).reshape(-1, 4)
        if a.size == 0:
            return []
        return list(~land.segments_on_land(a[:, 0], a[:, 1], a[:, 2], a[:, 3]))

    def points_validity(latlons):
        a = np.asarray(latlons, dtype=float).reshape(-1, 2)
        return list(~land.is_land(a[:, 0], a[:, 1])) if a.size else []

    t0_dt = datetime.datetime.fromisoformat(str(np.datetime64(depart, "s")))
    routing = wr.Routing(LinearBestIsoRouter, polar, [start, goal], grib, t0_dt,
                         points_validity=points_validity, lines_validity=lines_validity)
    t0 = time.perf_counter()
    steps = 0
    res = None
    max_steps = int(24 * 10 / dt_h)
    while not routing.end and steps < max_steps:
        res = routing.step(dt_h)
        steps += 1
        if res.path:
            break
    wall = time.perf_counter() - t0
    if res is None or not res.path:
        return None
    last = res.path[-1]
    eta_h = (res.time - t0_dt).total_seconds() / 3600.0
    rest_nm = float(distance_m(last.pos[0], last.pos[1], *goal)) / NM
    lat = np.array([p.pos[0] for p in res.path])
    lon = np.array([p.pos[1] for p in res.path])
    sailed_nm = float(np.sum(distance_m(lat[:-1], lon[:-1], lat[1:], lon[1:]))) / NM
    return {"eta_h": eta_h, "rest_nm": rest_nm, "speed_kn": float(last.speed), "steps": steps, "wall_s": wall,
            "sailed_nm": sailed_nm, "wind_calls": grib.calls, "lat": lat, "lon": lon}


def sailed_h(lat, lon, wind, polar, depart) -> tuple[float, bool]:
    """Hours the fine-step check takes to sail the waypoints (no manoeuvre cost), and whether it made way throughout."""
    check = sail_check(np.asarray(lat), np.asarray(lon), wind, polar, depart)
    return check.duration_s / 3600.0, check.sailable


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=3000, help="sailopt roadmap nodes (default 3000)")
    parser.add_argument("--dt", type=float, default=1.0, help="weatherrouting isochrone step, hours (default 1)")
    parser.add_argument("--markdown", type=Path, help="also write the table to this file")
    args = parser.parse_args(argv)
    try:
        from importlib.metadata import version

        import weatherrouting  # noqa: F401
        wr_version = version("weatherrouting")
    except ImportError:
        print("weatherrouting is not installed: pip install weatherrouting==0.2.3", file=sys.stderr)
        return 1
    lines = [
        (f"sailopt ({args.nodes} nodes, tack/gybe 0 s) against weatherrouting {wr_version} (LinearBestIsoRouter, "
         f"{args.dt:g} h step); same GRIB, polar and land mask. Both paths sailed by the same fine-step check "
         "(`sailcheck.sail_check`, 30 s steps); the peer's path is closed with a leg from its last point to the "
         "goal (it stops within 10 nm). `bench_route_peer.py`:"),
        "",
        ("| passage | great circle | ours claimed | ours sailed | our wall | peer's own ETA | peer's path sailed "
         "| peer wall | ours / peer, sailed |"),
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, grib, polar_path, start, goal, depart in PASSAGES:
        if not (grib.is_file() and polar_path.is_file()):
            print(f"{name}: skipped, {grib if not grib.is_file() else polar_path} not found", file=sys.stderr)
            continue
        wind = open_forecast([grib])
        depart = wind.time[0] if depart is None else np.datetime64(depart)
        polar = read_polar(polar_path)
        t0 = time.perf_counter()
        plan = plan_route(wind, polar, [start, goal], depart, nodes=args.nodes, tack_time_s=0.0, gybe_time_s=0.0)
        ours_wall = time.perf_counter() - t0
        route = plan.route
        ours_sailed, ours_ok = sailed_h(route.lat, route.lon, wind, polar, depart)
        b = plan.roadmap.stats.bounds
        lon_lo, lon_hi = ((b[2] + 180) % 360 - 180), ((b[3] + 180) % 360 - 180)
        land = LandMask.from_globe(b[0] - 1, b[1] + 1, lon_lo - 2, lon_hi + 2)
        peer = run_peer(wind, polar_path, start, goal, depart, args.dt, land)
        gc_nm = route.great_circle_m / NM
        if peer is None:
            lines.append(f"| {name} | {gc_nm:.0f} nm | {route.duration_s / 3600:.2f} h | {ours_sailed:.2f} h | "
                         f"{ours_wall:.1f} s | no route | | | |")
            continue
        peer_lat = np.append(peer["lat"], goal[0])
        peer_lon = np.append(peer["lon"], goal[1])
        peer_sailed, peer_ok = sailed_h(peer_lat, peer_lon, wind, polar, depart)
        lines.append(
            f"| {name} | {gc_nm:.0f} nm | {route.duration_s / 3600:.2f} h | {ours_sailed:.2f} h{'' if ours_ok else ' (stalls)'} | "
            f"{ours_wall:.1f} s | {peer['eta_h']:.2f} h (+{peer['rest_nm']:.1f} nm left) | "
            f"{peer_sailed:.2f} h{'' if peer_ok else ' (stalls)'} | {peer['wall_s']:.1f} s | "
            f"{ours_sailed / peer_sailed:.3f} |"
        )
        print(lines[-1], file=sys.stderr)
    text = "\n".join(lines) + "\n"
    emit_table(text, args.markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
