"""Unmeasured means unmeasured (issue 29): a replay reported at a location "never measured"
must use a map none of whose measurements is at that location.

``require_unmeasured`` raises ``UnmeasuredLocationError`` (a user error: the scenario asked
for it) when one is.  "At that location" is within ``UNMEASURED_CLEARANCE_M`` of it: the
world's guide-position tolerance (``WorldConfig.guide_position_tolerance_m``, +/- 1 mm),
inside which two seats cannot be told apart by where the guide was put.
"""

from __future__ import annotations

import numpy as np

from drake_clamp.errors import UserError

UNMEASURED_CLEARANCE_M = 1.0e-3


class UnmeasuredLocationError(UserError):
    """A map reported at an unmeasured location has a measurement there."""


def require_unmeasured(measured_locations_m, location_m: float, where: str) -> float:
    """The distance (m) from ``location_m`` to the nearest of ``measured_locations_m`` (every
    measurement's location, one per sample or per location); raises
    ``UnmeasuredLocationError`` naming ``where`` if it is under ``UNMEASURED_CLEARANCE_M``."""
    measured = np.unique(np.round(np.asarray(measured_locations_m, dtype=float), 9))
    if measured.size == 0:
        return float("inf")
    nearest = float(np.min(np.abs(measured - float(location_m))))
    if nearest < UNMEASURED_CLEARANCE_M:
        raise UnmeasuredLocationError(
            f"{where}: the map is reported at {1e3 * location_m:.1f} mm as never measured, but "
            f"it has a measurement {1e3 * nearest:.2f} mm from there (measured at "
            f"{', '.join(f'{1e3 * x:.1f}' for x in measured)} mm); choose a replay location "
            f"at least {1e3 * UNMEASURED_CLEARANCE_M:g} mm from every measured one, or fewer "
            f"measurements")
    return nearest
