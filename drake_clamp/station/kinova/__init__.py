"""The station's twin on a Kinova arm over Drake's Kinova LCM protocol, and the simulated
station behind that protocol, split by responsibility:

* ``messages``: the joint mapping, the wrench conversion and the command messages (plain
  functions);
* ``watchdog``: Ctrl-C, the streams' watchdog (late messages, lost streams) and
  ``StreamStopped``;
* ``systems``: the LeafSystems (status and F/T readers, the position streamer, the command
  writer);
* ``interface``: the factory ``MakeClampStationInterface`` (``ClampStationInterface``), the
  connection checks and ``robot_station`` / ``lcm_station_factory`` for the runner;
* ``sim_driver``: ``MakeSimDriver`` / ``run_sim_driver`` (``drake-clamp sim-driver``).
"""

from drake_clamp.station.kinova.interface import (ClampStationInterface, MakeClampStationInterface,
                                                  SensorMountingError, StartPoseError,
                                                  lcm_station_factory, robot_station)
from drake_clamp.station.kinova.watchdog import StreamStopped

__all__ = ["ClampStationInterface", "MakeClampStationInterface", "SensorMountingError",
           "StartPoseError",
           "StreamStopped", "lcm_station_factory", "robot_station"]
