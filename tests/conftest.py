"""Shared fixtures: where the real third-party data lives, and skipping cleanly without it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("SAILOPT_SHARED_DATA", REPO_ROOT.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of ``../shared/data`` (or ``$SAILOPT_SHARED_DATA``); skips the test when absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real third-party data not found at {SHARED_DATA}")
    return SHARED_DATA


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """Root of the sailopt repository."""
    return REPO_ROOT


@pytest.fixture(scope="session")
def library(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Path of the compiled course-controller library, built once into a fresh cache."""
    from sailopt.control.codegen import build_shared_library

    mp = pytest.MonkeyPatch()
    mp.setenv("SAILOPT_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    try:
        return str(build_shared_library())
    finally:
        mp.undo()


@pytest.fixture(scope="session")
def class40(shared_data: Path):
    """The Class 40 polar of the shared real data (skips when absent)."""
    from sailopt.boat import read_polar

    path = shared_data / "polars" / "opencpn" / "Class_40.pol"
    if not path.is_file():
        pytest.skip(f"{path} not found")
    return read_polar(path)


@pytest.fixture(scope="module", params=["robotic", "class40"])
def both_polars(request):
    """The shipped robotic-sailboat polar, then the shared Class 40 one (skipped when absent)."""
    from sailopt.boat import robotic_sailboat_polar

    return robotic_sailboat_polar() if request.param == "robotic" else request.getfixturevalue("class40")


@pytest.fixture(scope="session")
def sails_as_claimed():
    """``check(route, wind, polar, conditions=None)``: asserts the fine-step check sails the route in its claimed time (0.5%)."""
    return _assert_sails_as_claimed


def _assert_sails_as_claimed(route, wind, polar, tolerance: float = 0.005, conditions=None):
    from sailopt.routing.sailcheck import sail_check

    check = sail_check(route.lat, route.lon, wind, polar, route.time[0], tack_time_s=route.tack_time_s,
                       gybe_time_s=route.gybe_time_s, **({} if conditions is None else {"conditions": conditions}))
    assert check.sailable, check.reason
    assert abs(check.duration_s / route.duration_s - 1.0) <= tolerance, (check.duration_s, route.duration_s)
    return check
