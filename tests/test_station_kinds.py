"""The tables of station kinds (``station.kinds``) and workpieces (``station.workpieces``):
every kind the scenario accepts has a record, and an unknown one is a ScenarioError naming
the field."""

import pytest

from drake_clamp.scenario import ScenarioError, StationConfig
from drake_clamp.scenario.station_sections import SPATIAL_WORKPIECES, STATION_KINDS
from drake_clamp.station.base import StationBase
from drake_clamp.station.kinds import PLANAR, SPATIAL, station_kind
from drake_clamp.station.spatial_station import MakeSpatialStation
from drake_clamp.station.station import MakeClampStation
from drake_clamp.station.workpieces import WORKPIECE_KINDS, workpiece_kind


def test_every_station_kind_the_scenario_accepts_has_one_record():
    assert {station_kind(name).name for name in STATION_KINDS} == set(STATION_KINDS)
    assert station_kind(StationConfig()) is PLANAR
    assert PLANAR.make_station is MakeClampStation and SPATIAL.make_station is MakeSpatialStation
    assert (PLANAR.joints, PLANAR.wrench_channels, PLANAR.normal_axis) == (3, 3, 0)
    assert (SPATIAL.joints, SPATIAL.wrench_channels, SPATIAL.normal_axis) == (6, 6, 2)
    assert issubclass(PLANAR.station_class, StationBase)
    assert issubclass(SPATIAL.station_class, StationBase)


def test_every_workpiece_the_scenario_accepts_has_one_record():
    assert set(WORKPIECE_KINDS) == set(SPATIAL_WORKPIECES)
    assert workpiece_kind(StationConfig()).name == StationConfig().spatial.workpiece


def test_an_unknown_kind_names_its_field():
    with pytest.raises(ScenarioError, match="station.kind.*'gantry'.*planar, spatial"):
        station_kind("gantry")
    config = StationConfig()
    config.spatial.workpiece = "drum"
    with pytest.raises(ScenarioError, match="station.spatial.workpiece.*'drum'"):
        workpiece_kind(config)
