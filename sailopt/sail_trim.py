"""Linear sail trim laws: the sheet angle ``|delta_s|`` (rad) as a function of the wind angle.

The paper trims "with a linear method" (its ref. [3]); the laws in use in practice are
linear in the apparent wind angle (AWA):

* :func:`ardupilot_trim` — ArduPilot Rover: ``clamp(|AWA| - 25 deg, 0, 90 deg)``.
* :func:`piecewise_linear_trim` — 0 below ``|AWA| = 45 deg``, ``pi/2`` above 135 deg, linear
  between.
* :func:`jaulin_trim` — Jaulin: ``pi/4 (cos(psi_w - theta) + 1)`` with ``psi_w - theta`` the
  angle between where the true wind goes and the heading, i.e. ``pi/4 (1 - cos TWA)``.

All broadcast and are symmetric in the sign of the angle; the boat model puts the boom on the
leeward side itself (sheet model). The model-based optimum, :class:`OptimalSailTrim`, tabulates
the sheet angle that maximises the sail's drive. Importing this module imports NumPy only (the
model is imported by :meth:`OptimalSailTrim.from_model`), so the local planner can use it
without the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from sailopt.errors import ArgumentError

if TYPE_CHECKING:
    from sailopt.dynamics import BoatParams

__all__ = ["OptimalSailTrim", "ardupilot_trim", "jaulin_trim", "piecewise_linear_trim"]

_ARDUPILOT_OFFSET = math.radians(25.0)
"""ArduPilot's apparent wind angle below which the sail is fully sheeted in, rad."""


def ardupilot_trim(awa_rad: ArrayLike) -> np.ndarray:
    """ArduPilot's sheet law ``clamp(|AWA| - 25 deg, 0, 90 deg)``, rad.

    Parameters
    ----------
    awa_rad : array_like
        Apparent wind angle, rad (either sign).
    """
    if isinstance(awa_rad, float):  # fast path for the simulator loop
        return np.float64(min(max(abs(awa_rad) - _ARDUPILOT_OFFSET, 0.0), 0.5 * math.pi))
    return np.clip(np.abs(np.asarray(awa_rad, dtype=float)) - _ARDUPILOT_OFFSET, 0.0, 0.5 * math.pi)


def piecewise_linear_trim(
    awa_rad: ArrayLike, awa_close_deg: float = 45.0, awa_run_deg: float = 135.0, sail_max_deg: float = 90.0
) -> np.ndarray:
    """Sheet angle (rad): 0 below ``awa_close_deg``, ``sail_max_deg`` above ``awa_run_deg``, linear between.

    Parameters
    ----------
    awa_rad : array_like
        Apparent wind angle, rad (either sign).
    awa_close_deg, awa_run_deg : float
        Ends of the linear part, degrees.
    sail_max_deg : float
        Sheet angle from ``awa_run_deg`` on, degrees.
    """
    if not 0 <= awa_close_deg < awa_run_deg <= 180:
        raise ValueError(f"need 0 <= awa_close_deg < awa_run_deg <= 180, got {awa_close_deg}, {awa_run_deg}")
    awa_deg = np.degrees(np.abs(np.asarray(awa_rad, dtype=float)))
    frac = np.clip((awa_deg - awa_close_deg) / (awa_run_deg - awa_close_deg), 0.0, 1.0)
    return np.radians(frac * sail_max_deg)


def jaulin_trim(twa_rad: ArrayLike) -> np.ndarray:
    """Jaulin's law ``pi/4 (1 - cos TWA)``, rad: 0 head to wind, ``pi/2`` dead downwind.

    Parameters
    ----------
    twa_rad : array_like
        True wind angle, rad (either sign).
    """
    return 0.25 * math.pi * (1.0 - np.cos(np.asarray(twa_rad, dtype=float)))


@dataclass(frozen=True, eq=False)
class OptimalSailTrim:
    """Sheet angle maximising the sail's forward force, tabulated over ``|AWA|`` in [0, 180] deg.

    The force is evaluated by the model on a hull at rest (the optimum does not depend on the
    apparent wind speed, which only scales the force). Build with :meth:`from_model`.

    Attributes
    ----------
    awa_rad : np.ndarray
        Table abscissae, rad, increasing over [0, pi].
    sheet_rad : np.ndarray
        Best sheet angle at each, rad.
    """

    awa_rad: np.ndarray
    sheet_rad: np.ndarray

    def __post_init__(self) -> None:
        awa = np.asarray(self.awa_rad, dtype=float)
        sheet = np.asarray(self.sheet_rad, dtype=float)
        if awa.ndim != 1 or awa.shape != sheet.shape or awa.size < 2 or np.any(np.diff(awa) <= 0):
            raise ArgumentError("awa_rad must be increasing and match sheet_rad in shape")
        object.__setattr__(self, "awa_rad", awa)
        object.__setattr__(self, "sheet_rad", sheet)

    @classmethod
    def from_model(cls, params: BoatParams, awa_step_deg: float = 2.0, sheet_step_deg: float = 0.5) -> OptimalSailTrim:
        """Tabulate the best sheet angle from the model.

        Parameters
        ----------
        params : BoatParams
            Boat parameters.
        awa_step_deg, sheet_step_deg : float
            Grid spacing of apparent wind angle and sheet angle, degrees.
        """
        from sailopt.dynamics import evaluate_outputs

        awa = np.radians(np.arange(0.0, 180.0 + 1e-9, awa_step_deg))
        sheets = np.radians(np.arange(0.0, params.sail_max_deg + 1e-9, sheet_step_deg))
        aa, ss = np.meshgrid(awa, sheets, indexing="ij")
        # Hull at rest, psi = 0, unit wind coming from AWA over starboard.
        wind = np.stack([-np.cos(aa.ravel()), np.sin(aa.ravel())], axis=1)
        n = wind.shape[0]
        u = np.stack([np.zeros(n), ss.ravel()], axis=1)
        out = evaluate_outputs(params, np.zeros((n, 6)), u, wind)
        drive = out["sail_force"][:, 0].reshape(aa.shape)
        return cls(awa, sheets[np.argmax(drive, axis=1)])

    def __call__(self, awa_rad: ArrayLike) -> np.ndarray:
        """Best sheet angle (rad) at apparent wind angle ``awa_rad`` (either sign), interpolated."""
        return np.interp(np.abs(np.asarray(awa_rad, dtype=float)), self.awa_rad, self.sheet_rad)
