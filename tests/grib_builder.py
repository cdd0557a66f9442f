"""Writing small GRIB2 files with eccodes for tests: any parameter, level, grid and step, NaN as missing.

Values are packed as IEEE float32 (``grid_ieee``), so they round-trip exactly to float32.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import eccodes
import numpy as np

RUN = np.datetime64("2026-03-01T00:00", "ns")
"""Reference time of every message written here."""


@dataclass(frozen=True)
class Grid:
    """A regular lat/lon grid scanned north to south, west to east (GFS order), degrees."""

    lat_first: float = 31.0
    lon_first: float = 280.0
    nj: int = 3
    ni: int = 4
    step: float = 0.5

    @property
    def lat(self) -> np.ndarray:
        """Row latitudes, in scanning order (descending)."""
        return self.lat_first - self.step * np.arange(self.nj)

    @property
    def lon(self) -> np.ndarray:
        """Column longitudes, in scanning order (ascending, as written: 0..360)."""
        return self.lon_first + self.step * np.arange(self.ni)


@dataclass(frozen=True)
class Field:
    """One GRIB2 message: parameter (discipline, category, number), level, lead time and values (nj, ni)."""

    parameter: tuple[int, int, int]
    values: np.ndarray
    step_h: int = 0
    level_type: int = 1  # code table 4.5: 1 surface, 103 height above ground, 160 depth below sea
    level: float = 0.0  # metres (an integer, or scaled with one decimal)
    grid: Grid = Grid()
    number: int | None = None  # ensemble member (product template 1) or None


WIND_U, WIND_V = (0, 2, 2), (0, 2, 3)
GUST = (0, 2, 22)  # "gust" at the surface, "i10fg" at 10 m
WAVE = (10, 0, 3)  # HTSGW, eccodes "swh"
CURRENT_U, CURRENT_V = (10, 1, 2), (10, 1, 3)
TEMPERATURE = (0, 0, 0)


def write_grib2(path: Path, fields: list[Field]) -> Path:
    """Write ``fields`` to ``path`` as GRIB2 messages (centre kwbc, run :data:`RUN`); NaN values are missing."""
    date = str(RUN.astype("datetime64[D]")).replace("-", "")
    with open(path, "wb") as stream:
        for spec in fields:
            handle = eccodes.codes_grib_new_from_samples("GRIB2")
            try:
                eccodes.codes_set(handle, "centre", "kwbc")
                eccodes.codes_set(handle, "dataDate", int(date))
                eccodes.codes_set(handle, "dataTime", 0)
                if spec.number is not None:
                    eccodes.codes_set(handle, "productDefinitionTemplateNumber", 1)
                    eccodes.codes_set(handle, "typeOfEnsembleForecast", 3)
                    eccodes.codes_set(handle, "numberOfForecastsInEnsemble", 10)
                    eccodes.codes_set(handle, "perturbationNumber", spec.number)
                discipline, category, number = spec.parameter
                eccodes.codes_set(handle, "discipline", discipline)
                eccodes.codes_set(handle, "parameterCategory", category)
                eccodes.codes_set(handle, "parameterNumber", number)
                eccodes.codes_set(handle, "typeOfFirstFixedSurface", spec.level_type)
                factor = 0 if float(spec.level).is_integer() else 1  # eccodes knows 10u by factor 0, value 10
                eccodes.codes_set(handle, "scaleFactorOfFirstFixedSurface", factor)
                eccodes.codes_set(handle, "scaledValueOfFirstFixedSurface", round(spec.level * 10**factor))
                eccodes.codes_set(handle, "forecastTime", spec.step_h)
                g = spec.grid
                eccodes.codes_set(handle, "Ni", g.ni)
                eccodes.codes_set(handle, "Nj", g.nj)
                for key, value in (
                        ("latitudeOfFirstGridPointInDegrees", g.lat[0]), ("longitudeOfFirstGridPointInDegrees", g.lon[0]),
                        ("latitudeOfLastGridPointInDegrees", g.lat[-1]), ("longitudeOfLastGridPointInDegrees", g.lon[-1]),
                        ("iDirectionIncrementInDegrees", g.step), ("jDirectionIncrementInDegrees", g.step)):
                    eccodes.codes_set_double(handle, key, float(value))
                eccodes.codes_set(handle, "packingType", "grid_ieee")
                values = np.asarray(spec.values, dtype=float)
                assert values.shape == (g.nj, g.ni), (values.shape, (g.nj, g.ni))
                if np.isnan(values).any():
                    eccodes.codes_set(handle, "bitmapPresent", 1)
                    eccodes.codes_set_double(handle, "missingValue", 9999.0)
                    values = np.where(np.isnan(values), 9999.0, values)
                eccodes.codes_set_values(handle, values.ravel())
                eccodes.codes_write(handle, stream)
            finally:
                eccodes.codes_release(handle)
    return path


def valid_time(step_h: int) -> np.datetime64:
    """Valid time of a message written with lead time ``step_h`` hours."""
    return RUN + np.timedelta64(step_h, "h")
