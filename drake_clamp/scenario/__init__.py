"""Scenarios: every physical and algorithm parameter of drake-clamp, as dataclasses.

Defaults are the thesis's setup (``../shared/reference/thesis.txt``, sections 3.1.1, 4.1.1
and appendix B).  A scenario file is YAML with the same field names, loaded with Drake's
``pydrake.common.yaml.yaml_load_typed``; fields left out keep their defaults.  Units are in
the field names (SI unless the name says otherwise).

The package, one module a job (import from here; the modules are its layout):

* ``fields``: the field-and-validation framework: the constraint declared beside each field
  (``positive(0.1)``, ``integer(10, minimum=2)``, ``choice(JOINT_SENSORS, "link")``, ...),
  ``ScenarioError`` and ``ConfigFileError``, ``validate``, and the machinery that loads a
  file and overlays fields by their dotted names, for any schema;
* ``station_sections``: the station (``StationConfig``: ``BeamConfig``, ``ArmConfig``,
  ``SensorConfig``), whose mechanics (Euler-Bernoulli, the free length) is computed in
  ``drake_clamp.physics.beams``;
* ``world_sections`` and ``world``: the true station drawn about the nominal one from
  tolerances (``WorldConfig``, ``station.world``; ``draw_world``, called by the station
  factory and the reports, never by a learner);
* ``controller_sections``: the push, the safety stop, the heuristic and stiffness-based
  interactions, the replays, the pose map, the admittance baseline, the spatial clamp
  (``SpatialClampConfig``) and the drill (``DrillConfig``);
* ``campaign_sections``: the demo, the control and chapter-4 comparisons, the trial
  variation, the Meshcat views;
* ``robot_sections``: the real arm over Drake's Kinova LCM protocol (``RobotConfig``);
* ``whole``: ``Scenario``, one field per section, and ``load_scenario``, ``field_type``,
  ``parse_value`` bound to it.

``load_scenario`` first walks the plain YAML against the dataclasses, so an unknown key or
a wrongly typed value gets a message naming its field; a file that cannot be used at all
raises ``ConfigFileError``.  ``with_overrides(scenario, {"station.tool_location_m": 0.355})``
makes a variant: a copy with fields set by their dotted names, checked and validated as a
file that sets them would be; every variant of a scenario is made so, none by copying and
mutating.
"""

from drake_clamp.scenario.campaign_sections import (CompareConfig, ControlConfig, DemoConfig,
                                                    TrialVariationConfig, VisualizationConfig)
from drake_clamp.scenario.controller_sections import (PRIOR_MEANS, SPATIAL_REGRESSORS, START_POSES,
                                                      STIFFNESS_FILTERS, STIFFNESS_STARTS,
                                                      STIFFNESS_VARIANTS, STOPPING_STDS,
                                                      AdmittanceConfig, DrillConfig,
                                                      HeuristicConfig, InteractionConfig,
                                                      PanelMapConfig, PoseMapConfig, PushConfig,
                                                      ReplayConfig,
                                                      SafetyConfig, SpatialClampConfig,
                                                      StiffnessConfig)
from drake_clamp.scenario.fields import (CHECK, LIST_SEPARATOR, PER_CHANNEL, PER_JOINT, Check,
                                         ConfigFileError, ScenarioError, check_yaml, choice,
                                         flag, format_value, integer, non_negative, positive,
                                         signed, text, validate, with_overrides)
from drake_clamp.scenario.robot_sections import RobotConfig
from drake_clamp.scenario.station_sections import (JOINT_SENSORS, ArmConfig, BeamConfig, PanelConfig,
                                                   SensorConfig, SpatialConfig, StationConfig)
from drake_clamp.scenario.whole import Scenario, field_type, load_scenario, parse_value
from drake_clamp.scenario.world_sections import WORLD_TOLERANCES, WorldConfig

