"""The route map with currents and the engine: current arrows equal the field at their points (at the
departure time), none over land or gaps; segments under engine drawn apart, only when there are some;
the matplotlib backend never switched."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
from matplotlib._pylab_helpers import Gcf
from matplotlib.collections import LineCollection
from matplotlib.quiver import Quiver, QuiverKey

from sailopt.geo import distance_m, initial_bearing_rad
from sailopt.plotting import plot_route_map
from sailopt.plotting.route_map import CURRENT_ARROWS
from sailopt.routing.route import Route
from sailopt.units import KNOT_MS, wrap_180
from sailopt.weather import CurrentField, WindField, open_currents

DEPART = np.datetime64("2026-03-04T06:00:00")
OTHER_BACKEND = "svg"
FLOAT32 = float(np.finfo(np.float32).eps)

# the synthetic field: 0.05° grid from 42N, 354E (0-360 storage, the map is drawn in -180..180)
LAT0, LON0, STEP = 42.0, 354.0, 0.05
NAN_ROWS, NAN_COLS = slice(20, 22), slice(21, 24)
"""A block of cells without data (43.00-43.05N, 355.05-355.15E), inside the map."""


@pytest.fixture(autouse=True)
def backend_is_kept():
    before = matplotlib.get_backend()
    matplotlib.use(OTHER_BACKEND)
    figures = Gcf.get_num_fig_managers()
    yield
    assert matplotlib.get_backend() == OTHER_BACKEND
    assert Gcf.get_num_fig_managers() == figures
    matplotlib.use(before)


def _route(lat, lon, depart=DEPART, *, motor_s=None, current_ms=None) -> Route:
    lat, lon = np.asarray(lat, float), np.asarray(lon, float)
    n = lat.size
    leg = distance_m(lat[:-1], lon[:-1], lat[1:], lon[1:])
    segment = np.r_[np.ones(n - 1), np.nan]
    elapsed = np.r_[0.0, np.cumsum(leg / 2.5)]
    return Route(time=depart + np.round(elapsed).astype("timedelta64[s]"), elapsed_s=elapsed, lat=lat, lon=lon,
                 tws_ms=7.0 * segment, twd_deg=300.0 * segment, twa_deg=-100.0 * segment,
                 speed_ms=np.r_[np.linspace(2.0, 3.0, n - 1), np.nan],
                 course_deg=np.r_[np.degrees(initial_bearing_rad(lat[:-1], lon[:-1], lat[1:], lon[1:])), np.nan],
                 tack=np.r_[np.full(n - 1, -1), 0], manoeuvres=[""] * n, cumulative_m=np.r_[0.0, np.cumsum(leg)],
                 great_circle_m=float(leg.sum()), tack_time_s=60.0, gybe_time_s=40.0, motor_s=motor_s,
                 current_ms=current_ms)


BISCAY = {"lat": [43.0, 43.05, 43.0, 43.1, 43.15], "lon": [355.0, 355.1, 355.2, 355.3, 355.35]}


def _uv(lat, lon360):
    """The field's current at the first step, m/s: linear in latitude and longitude (so bilinear
    interpolation gives it exactly), never zero."""
    return (0.4 + 0.1 * (lon360 - LON0) + 0.05 * (lat - LAT0),
            -0.2 - 0.05 * (lat - LAT0) + 0.02 * (lon360 - LON0))


def _field(**meta) -> CurrentField:
    """Steps 1 h before and 3 h after DEPART; the second step twice the first, so at DEPART 1.25 times it."""
    lat = LAT0 + STEP * np.arange(61)
    lon = LON0 + STEP * np.arange(61)
    u, v = _uv(*np.meshgrid(lat, lon, indexing="ij"))
    u[NAN_ROWS, NAN_COLS] = np.nan
    v[NAN_ROWS, NAN_COLS] = np.nan
    time = DEPART + np.array([-1, 3]).astype("timedelta64[h]")
    return CurrentField.from_arrays(lat, lon, time, np.stack([u, 2.0 * u]), np.stack([v, 2.0 * v]), **meta)


def _current_quiver(ax) -> Quiver | None:
    """The quiver of the "current ... 1 kn" key (None when there is no such key)."""
    keys = [a for a in ax.artists if isinstance(a, QuiverKey) and "current" in a.text.get_text()]
    assert len(keys) <= 1
    if not keys:
        return None
    (key,) = keys
    assert key.U == 1.0 and key.text.get_text().endswith(": 1 kn")
    assert key.Q in ax.collections
    return key.Q


def _candidates(ax) -> np.ndarray:
    """The regular grid the arrows are thinned to: centres of CURRENT_ARROWS cells per axis over the map."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    x = x0 + (np.arange(CURRENT_ARROWS) + 0.5) * (x1 - x0) / CURRENT_ARROWS
    y = y0 + (np.arange(CURRENT_ARROWS) + 0.5) * (y1 - y0) / CURRENT_ARROWS
    gx, gy = np.meshgrid(x, y)
    return np.c_[gx.ravel(), gy.ravel()]


def _needs_a_gap(points: np.ndarray) -> np.ndarray:
    """Whether the grid cell holding each (lon -180..180, lat) point has a corner without data."""
    fx = (points[:, 0] + 360.0 - LON0) / STEP
    fy = (points[:, 1] - LAT0) / STEP
    # no point on a grid line, where the cell holding it would be ambiguous
    assert np.all(np.abs(fx - np.round(fx)) > 1e-6) and np.all(np.abs(fy - np.round(fy)) > 1e-6)
    i, j = np.floor(fx).astype(int), np.floor(fy).astype(int)
    rows = range(NAN_ROWS.start, NAN_ROWS.stop)
    cols = range(NAN_COLS.start, NAN_COLS.stop)
    return np.array([any(jj in rows and ii in cols for jj in (a, a + 1) for ii in (b, b + 1))
                     for a, b in zip(j, i, strict=True)])


@pytest.mark.parametrize("nan_as_zero", [False, True])
def test_current_arrows_are_the_field_at_departure(nan_as_zero):
    route = _route(**BISCAY)
    ax = plot_route_map(route, currents=_field(nan_as_zero=nan_as_zero), coastline=False).axes[0]
    q = _current_quiver(ax)
    xy = np.asarray(q.get_offsets())
    assert np.all((xy[:, 0] >= -180.0) & (xy[:, 0] < 180.0))  # drawn in the map's longitudes
    u, v = _uv(xy[:, 1], xy[:, 0] + 360.0)
    np.testing.assert_allclose(q.U, 1.25 * u / KNOT_MS, rtol=FLOAT32, atol=0)
    np.testing.assert_allclose(q.V, 1.25 * v / KNOT_MS, rtol=FLOAT32, atol=0)
    # thinned to the regular grid; exactly the points whose cell has data, whatever nan_as_zero says
    candidates = _candidates(ax)
    gap = _needs_a_gap(candidates)
    assert 0 < gap.sum() < gap.size
    np.testing.assert_allclose(xy, candidates[~gap], rtol=0, atol=1e-12)
    assert not np.any(_needs_a_gap(xy))


def test_current_arrows_with_wind_arrows_and_a_key_each():
    route = _route(**BISCAY)
    wind = WindField.uniform(6.0, 300.0, lat_range=(42.0, 45.0), lon_range=(354.0, 357.0),
                             time_range=(DEPART, DEPART + np.timedelta64(3, "D")), resolution_deg=0.5)
    ax = plot_route_map(route, wind=wind, currents=_field(), coastline=False).axes[0]
    current = _current_quiver(ax)
    quivers = [c for c in ax.collections if isinstance(c, Quiver)]
    assert len(quivers) == 2 and current in quivers
    (wind_q,) = [c for c in quivers if c is not current]
    keys = sorted(a.text.get_text() for a in ax.artists if isinstance(a, QuiverKey))
    assert keys == ["current at departure: 1 kn", "wind at departure: 10 kn"]
    # the two grids are staggered: no current arrow sits on a wind arrow
    d = np.hypot(*(np.asarray(current.get_offsets())[:, None, :] - np.asarray(wind_q.get_offsets())[None]).T)
    assert d.min() > 1e-3


def test_no_current_arrows_without_data_at_departure():
    route = _route(**BISCAY, depart=DEPART - np.timedelta64(2, "h"))  # before the field's first step
    ax = plot_route_map(route, currents=_field(), coastline=False).axes[0]
    assert _current_quiver(ax) is None and not any(isinstance(c, Quiver) for c in ax.collections)
    held = _current_quiver(plot_route_map(route, currents=_field(hold=True), coastline=False).axes[0])
    xy = np.asarray(held.get_offsets())
    u, v = _uv(xy[:, 1], xy[:, 0] + 360.0)  # the first step
    np.testing.assert_allclose(held.U, u / KNOT_MS, rtol=FLOAT32, atol=0)
    np.testing.assert_allclose(held.V, v / KNOT_MS, rtol=FLOAT32, atol=0)
    elsewhere = _route([10.0, 10.2], [20.0, 20.3])  # off the field altogether
    assert _current_quiver(plot_route_map(elsewhere, currents=_field(), coastline=False).axes[0]) is None


def _engine_lines(ax):
    return [line for line in ax.get_lines() if line.get_label().startswith("under engine")]


def test_segments_under_engine_are_drawn_apart():
    route = _route(**BISCAY, motor_s=[1800.0, 0.0, 3600.0, 2000.0, 0.0])
    ax = plot_route_map(route, coastline=False).axes[0]
    (line,) = _engine_lines(ax)
    assert line.get_label() == "under engine (2.1 h)"  # 7400 s
    lon = wrap_180(route.lon)
    nan = np.nan
    np.testing.assert_allclose(line.get_xdata(), [lon[0], lon[1], nan, lon[2], lon[3], nan, lon[3], lon[4], nan],
                               rtol=0, atol=1e-9)
    np.testing.assert_array_equal(line.get_ydata(), [43.0, 43.05, nan, 43.0, 43.1, nan, 43.1, 43.15, nan])
    assert line.get_linestyle() != "-"
    (route_line,) = [c for c in ax.collections if isinstance(c, LineCollection) and c.get_array() is not None]
    assert line.get_zorder() > route_line.get_zorder()  # over the speed-coloured route
    assert "under engine (2.1 h)" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_no_engine_line_without_engine_time():
    for motor_s in (None, [0.0] * 5):
        ax = plot_route_map(_route(**BISCAY, motor_s=motor_s), coastline=False).axes[0]
        assert _engine_lines(ax) == []
        assert not any("engine" in t.get_text() for t in ax.get_legend().get_texts())


def test_colour_bar_names_speed_over_ground_in_a_current():
    still = plot_route_map(_route(**BISCAY), coastline=False)
    assert still.axes[1].get_ylabel() == "boat speed (kn)"
    moving = plot_route_map(_route(**BISCAY, current_ms=[0.0, 0.3, 0.0, 0.0, 0.0]), coastline=False)
    assert moving.axes[1].get_ylabel() == "speed over ground (kn)"


def test_agulhas_arrows_skip_the_land(shared_data):
    """Real GlobCurrent field off the Cape (land NaN): arrows equal the field where it has data, none where not."""
    path = shared_data / "currents" / "globcurrent-agulhas-2002" / "globcurrent-agulhas-2002-01-01_2002-03-31.nc"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    field = open_currents(path)
    depart = np.datetime64("2002-01-10T06:00:00")
    route = _route([-34.3, -35.2, -36.0], [18.3, 20.5, 22.0], depart)
    ax = plot_route_map(route, currents=field, coastline=False).axes[0]
    q = _current_quiver(ax)
    xy = np.asarray(q.get_offsets())
    # mask=False: raises if any arrow stood where the field has no data
    at = field.sample(depart, xy[:, 1], xy[:, 0], nan_as_zero=False)
    np.testing.assert_allclose(q.U, at.u / KNOT_MS, rtol=FLOAT32, atol=0)
    np.testing.assert_allclose(q.V, at.v / KNOT_MS, rtol=FLOAT32, atol=0)
    candidates = _candidates(ax)
    everywhere = field.sample(depart, candidates[:, 1], candidates[:, 0], mask=True, nan_as_zero=False)
    water = np.isfinite(everywhere.u)
    assert 0 < np.count_nonzero(~water)  # the Cape's land is on the map
    np.testing.assert_allclose(xy, candidates[water], rtol=0, atol=1e-12)
    assert np.max(np.hypot(q.U, q.V)) > 1.0  # the Agulhas Current itself, kn
