"""Measure the station's four stiffnesses by probe loads and compare them with the thesis.

    python examples/calibrate_station.py [X_w in m, default 0.415]
"""

import sys

from drake_clamp.experiments.calibration import measure_stiffness
from drake_clamp.report.markdown import calibration_table
from drake_clamp.scenario import StationConfig

config = StationConfig()
if len(sys.argv) > 1:
    config.tool_location_m = float(sys.argv[1])
print(calibration_table(measure_stiffness(config)))
