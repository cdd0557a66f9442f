"""Route files: GPX 1.1 routes with weather per waypoint, GeoJSON and CSV; GPX 1.1 sailed tracks.

Every writer is atomic: it writes a temporary file next to the target and moves it into place
with :func:`os.replace`, so a failure never leaves a partial file behind (an existing file is
kept as it was).
"""

from __future__ import annotations

import csv
import json
import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from sailopt.errors import SailoptError
from sailopt.fileio import atomic_path
from sailopt.routing.route import Route
from sailopt.timeutil import format_utc
from sailopt.units import wrap_180

GPX_NS = "http://www.topografix.com/GPX/1/1"
"""GPX 1.1 namespace."""

SAILOPT_NS = "urn:sailopt:gpx-extensions:1"
"""Namespace of the per-waypoint weather and boat values in GPX ``<extensions>`` (prefix ``sailopt``)."""

_XSI_NS = "http://www.w3.org/2001/XMLSchema-instance"
_EXTENSION_FIELDS = ("tws_ms", "twd_deg", "twa_deg", "speed_ms", "course_deg")
_WATER_FIELDS = ("heading_deg", "stw_ms", "current_ms", "current_deg", "motor_s")
"""Per-waypoint values of the boat through the water, the current and the engine, written after
the older ones (so files readers knew keep their columns and elements in place)."""
_CSV_COLUMNS = (
    "index", "name", "time", "elapsed_s", "lat", "lon", "tws_ms", "twd_deg", "twa_deg", "speed_ms",
    "course_deg", "tack", "manoeuvre", "cumulative_m", *_WATER_FIELDS,
)


class UnsupportedFormatError(SailoptError, ValueError):
    """The output file extension names no route format sailopt writes."""


def write_gpx(route: Route, path: str | os.PathLike) -> Path:
    """Write the route as a GPX 1.1 ``<rte>``.

    Each ``<rtept lat lon>`` has ``<time>``, ``<name>`` and ``<extensions>`` with the
    ``sailopt:`` values of the segment leaving it (``tws_ms``, ``twd_deg``, ``twa_deg``,
    ``speed_ms`` over the ground, ``course_deg``, ``tack``, ``manoeuvre``), its ``cumulative_m``,
    then ``heading_deg`` and ``stw_ms`` (heading and speed through the water), ``current_ms`` and
    ``current_deg`` (current speed, m/s, and the direction it flows towards; absent where there is
    no current direction, as in still water) and ``motor_s`` (seconds under engine on the segment).
    Values that are NaN are left out; the arrival point carries only its ``cumulative_m``. The
    metadata description gives the totals, and the engine hours when the boat motors. Longitudes are
    written in [-180, 180) as GPX requires.

    Parameters
    ----------
    route : Route
        The route to write.
    path : str or os.PathLike
        Destination ``.gpx`` (overwritten).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    g = f"{{{GPX_NS}}}"
    s = f"{{{SAILOPT_NS}}}"
    root = _gpx_root()
    metadata = ET.SubElement(root, f"{g}metadata")
    ET.SubElement(metadata, f"{g}name").text = "sailopt route"
    ET.SubElement(metadata, f"{g}desc").text = (
        f"{route.duration_s / 3600:.2f} h, {route.distance_m / 1852:.1f} nm, "
        f"{route.tacks} tacks, {route.gybes} gybes{_engine_text(route)}; departure {format_utc(route.depart)}"
    )
    ET.SubElement(metadata, f"{g}time").text = format_utc(route.depart)
    rte = ET.SubElement(root, f"{g}rte")
    ET.SubElement(rte, f"{g}name").text = "sailopt route"
    names = route.names()
    tacks = route.tack_names()
    lon180 = wrap_180(route.lon)
    for i in range(route.n_waypoints):
        pt = ET.SubElement(rte, f"{g}rtept", {"lat": _num(route.lat[i]), "lon": _num(lon180[i])})
        ET.SubElement(pt, f"{g}time").text = format_utc(route.time[i])
        ET.SubElement(pt, f"{g}name").text = names[i]
        ext = ET.SubElement(pt, f"{g}extensions")
        for name in _EXTENSION_FIELDS:
            value = float(getattr(route, name)[i])
            if math.isfinite(value):
                ET.SubElement(ext, f"{s}{name}").text = _num(value)
        if tacks[i]:
            ET.SubElement(ext, f"{s}tack").text = tacks[i]
        if route.manoeuvres[i]:
            ET.SubElement(ext, f"{s}manoeuvre").text = str(route.manoeuvres[i])
        ET.SubElement(ext, f"{s}cumulative_m").text = _num(route.cumulative_m[i])
        if i < route.n_waypoints - 1:
            for name in _WATER_FIELDS:
                value = float(getattr(route, name)[i])
                if math.isfinite(value):
                    ET.SubElement(ext, f"{s}{name}").text = _num(value)
    return _write_gpx(root, path)


def _engine_text(route: Route) -> str:
    """``", 1.5 h under engine"`` for a route that motors, ``""`` for one that never does."""
    return f", {route.motor_total_s / 3600:.2f} h under engine" if route.motor_total_s > 0 else ""


def write_gpx_track(lat: np.ndarray, lon: np.ndarray, time: np.ndarray, path: str | os.PathLike, *,
                    name: str = "sailopt sailed track") -> Path:
    """Write a sailed track as a GPX 1.1 ``<trk>``: one ``<trkseg>``, one ``<trkpt>`` per point.

    Each ``<trkpt lat lon>`` (degrees to 7 decimals, about 1 cm; longitudes in [-180, 180)) has
    its ``<time>``.

    Parameters
    ----------
    lat, lon : np.ndarray
        Positions, degrees.
    time : np.ndarray of datetime64
        UTC time of each point.
    path : str or os.PathLike
        Destination ``.gpx``.
    name : str
        Track name.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    g = f"{{{GPX_NS}}}"
    root = _gpx_root()
    trk = ET.SubElement(root, f"{g}trk")
    ET.SubElement(trk, f"{g}name").text = name
    seg = ET.SubElement(trk, f"{g}trkseg")
    lon180 = wrap_180(np.asarray(lon, dtype=float))
    for la, lo, t in zip(np.asarray(lat, dtype=float), lon180, np.asarray(time), strict=True):
        pt = ET.SubElement(seg, f"{g}trkpt", {"lat": f"{la:.7f}", "lon": f"{lo:.7f}"})
        ET.SubElement(pt, f"{g}time").text = format_utc(t)
    return _write_gpx(root, path)


def _gpx_root() -> ET.Element:
    """The ``<gpx>`` element of every GPX file sailopt writes (version 1.1, creator, schema location)."""
    ET.register_namespace("", GPX_NS)
    ET.register_namespace("sailopt", SAILOPT_NS)
    ET.register_namespace("xsi", _XSI_NS)
    return ET.Element(
        f"{{{GPX_NS}}}gpx",
        {"version": "1.1", "creator": "sailopt", f"{{{_XSI_NS}}}schemaLocation": f"{GPX_NS} {GPX_NS}/gpx.xsd"},
    )


def _write_gpx(root: ET.Element, path: str | os.PathLike) -> Path:
    """Write the GPX tree ``root`` to ``path`` (indented, UTF-8, atomically)."""
    tree = ET.ElementTree(root)
    ET.indent(tree)
    with atomic_path(path) as tmp:
        tree.write(tmp, encoding="UTF-8", xml_declaration=True)
    return Path(path)


def write_geojson(route: Route, path: str | os.PathLike) -> Path:
    """Write the route as a GeoJSON FeatureCollection (RFC 7946).

    The first feature is the track, a LineString (a MultiLineString split at the antimeridian
    when it crosses it) with the route totals as properties (those of :meth:`Route.to_dict`,
    ``motor_s`` the time under engine, s); then one Point per waypoint with its values (NaN as
    null; heading and speed through the water, current and engine seconds among them).
    Coordinates are ``[lon, lat]`` with longitudes in [-180, 180).

    Parameters
    ----------
    route : Route
        The route to write.
    path : str or os.PathLike
        Destination ``.geojson`` or ``.json`` (overwritten).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    info = route.to_dict()
    waypoints = info.pop("waypoints")
    lon180 = wrap_180(route.lon)
    features = [{"type": "Feature", "geometry": _track_geometry(route.lat, route.lon), "properties": info}]
    for i, point in enumerate(waypoints):
        properties = {"index": i, **{k: v for k, v in point.items() if k not in ("lat", "lon")}}
        features.append({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [float(lon180[i]), float(route.lat[i])]},
            "properties": properties,
        })
    text = json.dumps({"type": "FeatureCollection", "features": features}, indent=1, allow_nan=False)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")
    return Path(path)


def write_csv(route: Route, path: str | os.PathLike) -> Path:
    """Write one CSV row per waypoint (header ``index,name,time,...``; empty cells where NaN; lon in [-180, 180)).

    The columns are ``index, name, time, elapsed_s, lat, lon, tws_ms, twd_deg, twa_deg, speed_ms``
    (over the ground)``, course_deg, tack, manoeuvre, cumulative_m``, then ``heading_deg, stw_ms``
    (heading and speed through the water)``, current_ms, current_deg`` (current speed, m/s, and the
    direction it flows towards, degrees) and ``motor_s`` (seconds under engine on the segment), each
    the route's value at the waypoint (units as the :class:`Route` fields').

    Parameters
    ----------
    route : Route
        The route to write.
    path : str or os.PathLike
        Destination ``.csv`` (overwritten).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    names = route.names()
    tacks = route.tack_names()
    lon180 = wrap_180(route.lon)
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(_CSV_COLUMNS)
        for i in range(route.n_waypoints):
            writer.writerow([
                i, names[i], format_utc(route.time[i]), _num(route.elapsed_s[i]), _num(route.lat[i]),
                _num(lon180[i]), *(_num(getattr(route, f)[i]) for f in _EXTENSION_FIELDS),
                tacks[i], str(route.manoeuvres[i]), _num(route.cumulative_m[i]),
                *(_num(getattr(route, f)[i]) for f in _WATER_FIELDS),
            ])
    return Path(path)


_WRITERS = {".gpx": write_gpx, ".geojson": write_geojson, ".json": write_geojson, ".csv": write_csv}


def write_route(route: Route, path: str | os.PathLike) -> Path:
    """Write the route in the format named by the extension: ``.gpx``, ``.geojson``/``.json`` or ``.csv``.

    Parameters
    ----------
    route : Route
        The route to write.
    path : str or os.PathLike
        The file to write (overwritten); its extension (any case) selects the format.

    Returns
    -------
    pathlib.Path
        The written file.

    Raises
    ------
    UnsupportedFormatError
        For any other extension.
    """
    suffix = Path(path).suffix.lower()
    try:
        writer = _WRITERS[suffix]
    except KeyError:
        raise UnsupportedFormatError(
            f"cannot write a route to {os.fspath(path)!r}: unknown extension {suffix or '(none)'!r} "
            f"(use {', '.join(sorted(_WRITERS))})"
        ) from None
    return writer(route, path)


def _num(value: float) -> str:
    """Shortest round-trip text of a finite float, '' for NaN."""
    value = float(value)
    return repr(value) if math.isfinite(value) else ""


def _track_geometry(lat: np.ndarray, lon: np.ndarray) -> dict:
    """LineString in [-180, 180), or a MultiLineString cut where the track crosses the antimeridian."""
    parts = [[[float(wrap_180(lon[0])), float(lat[0])]]]
    for i in range(1, lat.size):
        a, b = float(wrap_180(lon[i - 1])), float(wrap_180(lon[i]))
        step = float(lon[i] - lon[i - 1])
        if abs(b - a) > 180.0 and abs(step) < 180.0:
            edge = 180.0 if step > 0 else -180.0
            frac = (edge - a) / step if step else 0.0
            cross_lat = float(lat[i - 1] + frac * (lat[i] - lat[i - 1]))
            parts[-1].append([edge, cross_lat])
            parts.append([[-edge, cross_lat]])
        parts[-1].append([b, float(lat[i])])
    if len(parts) == 1:
        return {"type": "LineString", "coordinates": parts[0]}
    return {"type": "MultiLineString", "coordinates": parts}
