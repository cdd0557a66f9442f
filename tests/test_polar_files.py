"""Real third-party polars (../shared/data/polars): known values, and every file either loads or is
rejected with PolarError."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sailopt.boat import polar_from_orc, read_orc, read_polar
from sailopt.errors import PolarError
from sailopt.units import KNOT_MS


@pytest.fixture(scope="module")
def polars_dir(shared_data):
    return shared_data / "polars"


@pytest.fixture(scope="module")
def orc_records(polars_dir):
    return json.loads((polars_dir / "orc-data.json").read_text(encoding="utf-8"))


def test_known_values_full_table(polars_dir):
    polar = read_polar(polars_dir / "opencpn" / "A31.pol")
    assert polar.tws_kn[[0, 1, -1]].tolist() == [0.0, 4.0, 60.0]
    assert polar.twa_deg[[0, 1, -1]].tolist() == [0.0, 5.0, 180.0]
    # Rows "5.0  0.0 0.4 0.6 ..." and "10.0  0.0 0.8 1.2 ...".
    assert polar.speed_kn(4.0, 5.0) == pytest.approx(0.4)
    assert polar.speed_kn(6.0, -10.0) == pytest.approx(1.2)
    assert polar.speed_kn(5.0, 7.5) == pytest.approx((0.4 + 0.6 + 0.8 + 1.2) / 4)
    assert polar.speed_kn(2.0, 10.0) == pytest.approx(0.4)  # between the file's own 0 and 4 kn columns


def test_known_values_certificate_table(polars_dir):
    polar = read_polar(polars_dir / "opencpn" / "Alberg_35.pol")  # 52..150 deg x 6..20 kn
    assert polar.bsp_kn.shape == (8, 7)
    assert polar.speed_kn(10.0, 90.0) == pytest.approx(6.3)
    assert polar.speed_kn(7.0, 56.0) == pytest.approx((4.3 + 5.1 + 4.6 + 5.5) / 4)
    assert polar.speed_kn(10.0, 51.0) == 0.0  # no-go below the first row
    assert polar.speed_kn(10.0, 175.0) == pytest.approx(5.4)  # held from the 150 deg row
    assert polar.speed_kn(3.0, 90.0) == pytest.approx(5.1 / 2)  # linear from 0 kn at TWS 0
    assert polar.speed_kn(30.0, 90.0) == pytest.approx(7.1)  # held above 20 kn
    assert polar.beat_angle_deg(10.0) == pytest.approx(52.0)
    assert polar.run_angle_deg(10.0) == pytest.approx(180.0)
    _, vmg = polar.best_vmg(10.0 * KNOT_MS)
    assert vmg == pytest.approx(5.7 * np.cos(np.radians(52.0)) * KNOT_MS)


def test_dirty_and_dense_tables(polars_dir):
    cat20 = read_polar(polars_dir / "gweatherrouting" / "cat20.pol")  # 0x02 byte in the header
    assert 26.0 in cat20.tws_kn and cat20.tws_kn.size == 16
    assert cat20.speed_kn(6.5, 45.0) == pytest.approx(1.97)
    figaro = read_polar(polars_dir / "olivierld_rob" / "Figaro.pol")  # header "TWA", 1 deg rows
    assert figaro.speed_kn(8.0, 178.0) == pytest.approx(4.1)
    assert figaro.speed_kn(10.0, 180.0) == pytest.approx((4.1 + 5.7) / 2)  # blank cell, filled along TWS
    vo70 = read_polar(polars_dir / "omdv" / "polar-VO70.csv")  # ";" separated, header "TWS"
    assert vo70.speed_kn(10.0, 90.0) == pytest.approx(13.17)
    assert vo70.speed_kn(10.0, 51.0) == 0.0


def _polar_files(polars_dir):
    folders = [polars_dir / "opencpn", polars_dir / "gweatherrouting"]
    files = [p for folder in folders for p in folder.rglob("*") if p.is_file()]
    files += sorted((polars_dir / "olivierld_rob").glob("*.pol")) + sorted((polars_dir / "omdv").glob("*.csv"))
    return sorted(files)


def test_every_real_polar_loads_or_raises_polar_error(polars_dir):
    files = _polar_files(polars_dir)
    assert len(files) > 700
    loaded, rejected = [], []
    for path in files:
        try:
            polar = read_polar(path)
        except PolarError as exc:
            assert path.name in str(exc)
            rejected.append(path.relative_to(polars_dir).as_posix())
        else:
            assert polar.bsp_kn.max() > 0
            loaded.append(path)
    assert all("Not Polar" not in p.as_posix() for p in loaded)
    # The only rejects: the two invalid files in "Not Polar/" and the PROVENANCE notes.
    assert sorted(rejected) == [
        "gweatherrouting/PROVENANCE.txt",
        "opencpn/Not Polar/Arcade 105csv.txt",
        "opencpn/Not Polar/OE36+.txt",
        "opencpn/PROVENANCE.txt",
    ]
    assert len(loaded) == len(files) - 4


def test_every_orc_record_converts_and_matches_nodes(orc_records):
    assert len(orc_records) > 3000
    for record in orc_records:
        vpp = record["vpp"]
        polar = polar_from_orc(record)
        tws = np.array(vpp["speeds"], dtype=float)
        angles = np.array(vpp["angles"], dtype=float)
        table = np.array([vpp[str(a)] for a in vpp["angles"]])
        np.testing.assert_allclose(polar.speed_kn(tws[None, :], angles[:, None]), table, rtol=1e-12, atol=1e-12)
        beat, run = np.array(vpp["beat_angle"]), np.array(vpp["run_angle"])
        at_beat = polar.speed_kn(tws, beat) * np.cos(np.radians(beat))
        at_run = -polar.speed_kn(tws, run) * np.cos(np.radians(run))
        own_beat, own_run = ~np.isin(beat, angles), ~np.isin(run, angles)  # else the table wins
        np.testing.assert_allclose(at_beat[own_beat], np.array(vpp["beat_vmg"])[own_beat], rtol=1e-9)
        np.testing.assert_allclose(at_run[own_run], np.array(vpp["run_vmg"])[own_run], rtol=1e-9)
        pinching = polar.speed_kn(tws, beat - 5.0) * np.cos(np.radians(beat - 5.0))
        assert np.all(pinching < at_beat)  # the polar knows the pointing ability


def test_orc_best_vmg_reproduces_record(orc_records):
    # The record's optimum is a node of the polar, so the best VMG can only be higher; linear
    # interpolation between the certificate's 52-150 deg rows overestimates a little.
    for record in orc_records[::5]:
        vpp = record["vpp"]
        polar = polar_from_orc(record)
        tws_ms = np.array(vpp["speeds"], dtype=float) * KNOT_MS
        for upwind, key in ((True, "beat_vmg"), (False, "run_vmg")):
            _, vmg = polar.best_vmg(tws_ms, upwind=upwind)
            expected = np.array(vpp[key]) * KNOT_MS
            assert np.all(vmg >= expected * (1 - 1e-9))
            assert np.all(vmg <= expected * 1.05)


def test_read_orc_by_key(polars_dir, orc_records):
    path = polars_dir / "orc-data.json"
    first = orc_records[0]
    by_sail = read_orc(path, first["sailnumber"].lower())
    assert by_sail == polar_from_orc(first)
    assert first["sailnumber"] in by_sail.source and str(path) in by_sail.source
    assert read_orc(path, first["sailnumber"].rpartition("/")[2]) == by_sail
    with pytest.raises(PolarError, match="match 'FIRST 40.7'"):
        read_orc(path, "FIRST 40.7")
    with pytest.raises(PolarError, match="no ORC record"):
        read_orc(path, "no such boat 123")
    with pytest.raises(PolarError, match="read_orc"):
        read_polar(path)


def test_malformed_orc_record_raises():
    with pytest.raises(PolarError, match="X1"):
        polar_from_orc({"sailnumber": "X1", "vpp": {"angles": [52], "speeds": [4]}})
    with pytest.raises(PolarError, match="X2"):
        polar_from_orc({"sailnumber": "X2"})
