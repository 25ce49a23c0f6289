"""``drake-clamp calibrate``: the station's stiffnesses by probe loads (the planar station's
four, or the spatial station's tool, workpiece and beam probes), printed as a table.  Its
preflight: the common one (``commands.preflight``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from drake_clamp.report.output import say
from drake_clamp.scenario import Scenario

if TYPE_CHECKING:
    from drake_clamp.experiments.calibration import Calibration


STATION_KINDS = ("planar", "spatial")  # the kinds of station it runs on (the preflight checks)


def calibrate(scenario: Scenario) -> Calibration:
    """The four stiffnesses by probe loads, printed as a table."""
    from drake_clamp.experiments.calibration import (WITHOUT_SAFETY_STOP, SpatialCalibration,
                                                     calibrate as measure)
    from drake_clamp.report.markdown import calibration_table
    from drake_clamp.station.kinds import SPATIAL, station_kind

    say(f"calibration: {WITHOUT_SAFETY_STOP}")
    if station_kind(scenario.station) is SPATIAL:
        say("calibrating the spatial station: tool, workpiece and beam probes ...")
        spatial = measure(scenario.station)
        assert isinstance(spatial, SpatialCalibration)
        say(f"workpiece normal (N/mm): {spatial.workpiece_normal_N_per_mm} (theory "
            f"{spatial.workpiece_normal_analytic_N_per_mm}); beam torsion "
            f"{spatial.torsion_Nm_per_rad:.3f} N m/rad (G J / L {spatial.torsion_analytic_Nm_per_rad:.3f})")
        return spatial
    say("calibrating: four probe simulations ...")
    summary = measure(scenario.station)
    say(calibration_table(summary))
    return summary
