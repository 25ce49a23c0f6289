"""The station kinds (``station.kind``): one table, the only reader of that field.

``station_kind(config)`` gives the ``StationKind`` of a ``StationConfig`` (or of a kind's
name): its factory ``make_station(config, meshcat=None, attach_tool=True,
interface="position", trial=None)``, its bare plant ``make_bare_plant(config)``, its
station class (``station_class``: ``ClampStation`` or ``SpatialStation``, whose ``JOINTS``,
``WRENCH_CHANNELS`` and ``NORMAL_AXIS`` size its ports) and ``name``.  What the
experiments do per kind keys on the record, not on the string: the calibration
(``experiments.calibration.calibrate``) and the push (``experiments.push``: the motion
``station.along_tool``, its summary by the station's ``WRENCH_CHANNELS``).

The spatial station's workpieces (``station.spatial.workpiece``) are the table of
``station.workpieces``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from drake_clamp.scenario import ScenarioError
from drake_clamp.station.base import BarePlant, StationBase
from drake_clamp.station.spatial_station import (MakeSpatialBarePlant, MakeSpatialStation,
                                                 SpatialStation)
from drake_clamp.station.station import ClampStation, MakeBarePlant, MakeClampStation


@dataclass(frozen=True)
class StationKind:
    """One kind of station (``station.kind``): see the module's docstring."""

    name: str
    make_station: Callable[..., StationBase]
    make_bare_plant: Callable[..., BarePlant]
    station_class: type

    @property
    def joints(self) -> int:
        return self.station_class.JOINTS

    @property
    def wrench_channels(self) -> int:
        return self.station_class.WRENCH_CHANNELS

    @property
    def normal_axis(self) -> int:
        """F_z's channel in the station's wrench."""
        return self.station_class.NORMAL_AXIS


PLANAR = StationKind("planar", MakeClampStation, MakeBarePlant, ClampStation)
SPATIAL = StationKind("spatial", MakeSpatialStation, MakeSpatialBarePlant, SpatialStation)
STATION_KINDS = {kind.name: kind for kind in (PLANAR, SPATIAL)}


def station_kind(config) -> StationKind:
    """The ``StationKind`` of ``config`` (a ``StationConfig``, or a kind's name);
    ScenarioError naming ``station.kind`` for an unknown one."""
    name = config if isinstance(config, str) else config.kind
    try:
        return STATION_KINDS[name]
    except KeyError:
        raise ScenarioError("station.kind", f"unknown station kind {name!r} (known: "
                                            f"{', '.join(STATION_KINDS)})") from None

