"""The whole scenario, one field per section, and the framework's entry points bound to it:
``load_scenario``, ``field_type``, ``parse_value`` (``drake_clamp.scenario.fields`` has the
machinery, for any schema)."""


# no "from __future__ import annotations": Drake's YAML reads the real types
from dataclasses import dataclass, field
from pathlib import Path

from drake_clamp.scenario import fields
from drake_clamp.scenario.campaign_sections import (CompareConfig, ControlConfig, DemoConfig,
                                                    TrialVariationConfig, VisualizationConfig)
from drake_clamp.scenario.controller_sections import (AdmittanceConfig, DrillConfig,
                                                      HeuristicConfig, PanelMapConfig, PoseMapConfig, PushConfig, ReplayConfig,
                                                      SafetyConfig, SpatialClampConfig,
                                                      StiffnessConfig)
from drake_clamp.scenario.robot_sections import RobotConfig
from drake_clamp.scenario.station_sections import StationConfig


@dataclass
class Scenario:
    """A whole scenario, one section per dataclass; a YAML file names the same sections."""

    station: StationConfig = field(default_factory=StationConfig)
    push: PushConfig = field(default_factory=PushConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    heuristic: HeuristicConfig = field(default_factory=HeuristicConfig)
    stiffness: StiffnessConfig = field(default_factory=StiffnessConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    pose_map: PoseMapConfig = field(default_factory=PoseMapConfig)
    demo: DemoConfig = field(default_factory=DemoConfig)
    variation: TrialVariationConfig = field(default_factory=TrialVariationConfig)
    compare: CompareConfig = field(default_factory=CompareConfig)
    visualization: VisualizationConfig = field(default_factory=VisualizationConfig)
    admittance: AdmittanceConfig = field(default_factory=AdmittanceConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    spatial_clamp: SpatialClampConfig = field(default_factory=SpatialClampConfig)
    drill: DrillConfig = field(default_factory=DrillConfig)
    panel_map: PanelMapConfig = field(default_factory=PanelMapConfig)



def load_scenario(path: str | Path | None) -> Scenario:
    """Loads and validates a scenario file; ``None`` gives the thesis defaults.

    The file is first read as plain YAML and walked against the dataclasses, so that an
    unknown key or a value of the wrong type gets a message naming its field (and, for a
    misspelt key, the nearest valid name); Drake's ``yaml_load_typed`` then loads it."""
    return fields.load_file(path, Scenario)


def field_type(name: str):
    """The type of the scenario field ``name`` (dotted, ``station.beam.width_m``); errors
    as ``fields.field_type``'s."""
    return fields.field_type(name, Scenario)


def parse_value(name: str, text: str):
    """The value of the scenario field ``name`` in command-line text (a list field's
    elements separated by ``/``), as ``fields.parse_value`` reads it."""
    return fields.parse_value(name, text, Scenario)
