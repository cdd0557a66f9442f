"""Weather forecasts and ocean currents: opening GRIB/netCDF files and sampling 10 m wind or surface current.

>>> from sailopt.weather import open_forecast
>>> field = open_forecast("forecast.grb2")                      # doctest: +SKIP
>>> field.sample(field.time[0], 47.5, -4.0).tws                 # doctest: +SKIP
"""

from sailopt.weather.currents import CurrentField, CurrentSample, open_currents
from sailopt.weather.grib import open_forecast
from sailopt.weather.windfield import ExtraSample, WindField, WindSample

__all__ = [
    "CurrentField", "CurrentSample", "ExtraSample", "WindField", "WindSample", "open_currents", "open_forecast",
]
