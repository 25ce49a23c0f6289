"""One world: the true station drawn about the nominal one (``WorldConfig``).

``draw_world(nominal, world)`` returns a ``World``: the true ``StationConfig`` that the
physics is built from (beam, mount, clamp), the guide's true offset along the beam, each
joint's true stiffness against the nominal one, and the arm's and the sensor's own errors
against the model (link lengths, the joints' zero offsets, the F/T sensor's mounting angle,
the tool's mass), which ``drake_clamp.station`` applies to the arm's model.  The same seed gives the same world, on a
random stream of its own (independent of the trial variation's and the sensor noise's).
Only the station factory reads a ``World``; a learner is given the nominal scenario.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_clamp.scenario.fields import with_overrides
from drake_clamp.scenario.station_sections import StationConfig
from drake_clamp.scenario.world_sections import WorldConfig

# The drawn station fields: (the world's tolerance field, the station field, relative?).
_DRAWN_FIELDS = (
    ("beam_thickness_tolerance_m", "beam.thickness_m", False),
    ("beam_width_tolerance_m", "beam.width_m", False),
    ("youngs_modulus_tolerance_fraction", "beam.youngs_modulus_Pa", True),
    ("mount_stiffness_tolerance_fraction", "beam.mount_axial_stiffness_N_per_m", True),
    ("clamp_length_tolerance_m", "beam.clamp_length_m", False),
)
_NUM_JOINTS = 3


@dataclass(frozen=True)
class World:
    """The true station: ``station`` (its ``StationConfig``), ``guide_offset_m`` (m, along
    the beam, + away from the mount) and ``joint_stiffness_factors`` (the true joint
    stiffnesses over the nominal ones, per joint); the arm against its model:
    ``link_length_errors_m`` (true - nominal, m: upper arm, forearm, wrist-to-flange),
    ``joint_zero_offsets_rad`` (true angle - reported angle, rad, per joint),
    ``sensor_mounting_rad`` (rad, the F/T sensor's axes rotated about the tool's y from the
    tool's) and ``tool_mass_factor`` (true mass over the model's); ``seed`` the world
    seed, ``drawn`` each drawn parameter that differs from nominal,
    ``{name: {"true": x, "nominal": x0}}``."""

    seed: int
    station: StationConfig
    guide_offset_m: float
    joint_stiffness_factors: tuple[float, ...]
    drawn: dict
    link_length_errors_m: tuple[float, ...] = (0.0,) * _NUM_JOINTS
    joint_zero_offsets_rad: tuple[float, ...] = (0.0,) * _NUM_JOINTS
    sensor_mounting_rad: float = 0.0
    tool_mass_factor: float = 1.0

    @property
    def arm_is_nominal(self) -> bool:
        """Whether the arm's links and tool are the model's (its zeros and sensor aside)."""
        return not any(self.link_length_errors_m) and self.tool_mass_factor == 1.0

    @property
    def is_nominal(self) -> bool:
        return not self.drawn

    def as_dict(self) -> dict:
        """The ``world`` JSON key: the seed and the parameters that differ from nominal."""
        return {"seed": self.seed, "parameters": self.drawn}


def nominal_world(nominal: StationConfig) -> World:
    """The world that is the nominal station (``world.tolerances: none``)."""
    joints = _SPATIAL_JOINTS if nominal.kind == "spatial" else _NUM_JOINTS
    return World(0, nominal, 0.0, (1.0,) * joints, {}, joint_zero_offsets_rad=(0.0,) * joints)


def draw_world(nominal: StationConfig, world: WorldConfig) -> World:
    """The true station of ``world.seed`` about ``nominal`` (``nominal_world`` when
    ``world.tolerances`` is ``none``); on the spatial station, ``draw_spatial_world``."""
    if world.tolerances == "none":
        return nominal_world(nominal)
    if nominal.kind == "spatial":
        return draw_spatial_world(nominal, world)
    # A stream of its own: [seed, 2] never coincides with the trial's [seed, 1] or the noise's.
    rng = np.random.default_rng([int(world.seed), 2])
    overrides, drawn = {}, {}
    for tolerance_name, field_name, relative in _DRAWN_FIELDS:
        section, name = field_name.split(".")
        x0 = float(getattr(getattr(nominal, section), name))
        u = float(rng.uniform(-1.0, 1.0)) * getattr(world, tolerance_name)
        x = x0 * (1.0 + u) if relative else x0 + u
        overrides[field_name] = x
        drawn[f"station.{field_name}"] = {"true": x, "nominal": x0}
    guide = float(rng.uniform(-1.0, 1.0)) * world.guide_position_tolerance_m
    drawn["guide_offset_m"] = {"true": guide, "nominal": 0.0}
    factors = tuple(float(f) for f in 1.0 + rng.uniform(-1.0, 1.0, _NUM_JOINTS)
                    * world.servo_stiffness_tolerance_fraction)
    drawn["joint_stiffness_factors"] = {"true": list(factors), "nominal": [1.0] * _NUM_JOINTS}
    # The arm against its model, drawn after the rest so that the draws above are a seed's
    # own whatever tolerances follow.
    links = _uniform(rng, _NUM_JOINTS, world.link_length_tolerance_m)
    zeros = _uniform(rng, _NUM_JOINTS, world.joint_zero_offset_tolerance_rad)
    (mounting,) = _uniform(rng, 1, world.sensor_mounting_tolerance_rad)
    (mass,) = _uniform(rng, 1, world.tool_mass_tolerance_fraction)
    drawn["link_length_errors_m"] = {"true": list(links), "nominal": [0.0] * _NUM_JOINTS}
    drawn["joint_zero_offsets_rad"] = {"true": list(zeros), "nominal": [0.0] * _NUM_JOINTS}
    drawn["sensor_mounting_rad"] = {"true": mounting, "nominal": 0.0}
    drawn["tool_mass_factor"] = {"true": 1.0 + mass, "nominal": 1.0}
    drawn = {k: v for k, v in drawn.items() if v["true"] != v["nominal"]}
    return World(int(world.seed), with_overrides(nominal, overrides), guide, factors, drawn,
                 links, zeros, mounting, 1.0 + mass)


# The spatial station's drawn fields: (the world's tolerance field, the station field, relative?).
_DRAWN_PANEL_FIELDS = (
    ("panel_thickness_tolerance_m", "spatial.panel.thickness_m", False),
    ("youngs_modulus_tolerance_fraction", "spatial.panel.youngs_modulus_Pa", True),
    ("clamp_length_tolerance_m", "spatial.panel.length_m", False),
)
_SPATIAL_JOINTS = 6


def draw_spatial_world(nominal: StationConfig, world: WorldConfig) -> World:
    """The true spatial station of ``world.seed`` about ``nominal`` (``WorldConfig``'s
    spatial paragraph): the panel's thickness, modulus and length, the six servos'
    stiffness factors and the six joints' zero offsets, on a stream of its own ([seed, 3])."""
    rng = np.random.default_rng([int(world.seed), 3])
    overrides, drawn = {}, {}
    for tolerance_name, field_name, relative in _DRAWN_PANEL_FIELDS:
        section, sub, name = field_name.split(".")
        x0 = float(getattr(getattr(getattr(nominal, section), sub), name))
        u = float(rng.uniform(-1.0, 1.0)) * getattr(world, tolerance_name)
        x = x0 * (1.0 + u) if relative else x0 + u
        overrides[field_name] = x
        drawn[f"station.{field_name}"] = {"true": x, "nominal": x0}
    factors = tuple(1.0 + u for u in _uniform(rng, _SPATIAL_JOINTS,
                                              world.servo_stiffness_tolerance_fraction))
    zeros = _uniform(rng, _SPATIAL_JOINTS, world.joint_zero_offset_tolerance_rad)
    drawn["joint_stiffness_factors"] = {"true": list(factors), "nominal": [1.0] * _SPATIAL_JOINTS}
    drawn["joint_zero_offsets_rad"] = {"true": list(zeros), "nominal": [0.0] * _SPATIAL_JOINTS}
    drawn = {k: v for k, v in drawn.items() if v["true"] != v["nominal"]}
    return World(int(world.seed), with_overrides(nominal, overrides), 0.0, factors, drawn,
                 joint_zero_offsets_rad=zeros)


def _uniform(rng, n: int, tolerance: float) -> tuple[float, ...]:
    """``n`` draws uniform within +/- ``tolerance`` (exact zeros for a zero tolerance)."""
    return tuple(float(u) * tolerance for u in rng.uniform(-1.0, 1.0, n))


def world_summary(station: StationConfig) -> dict:
    """The ``world`` JSON key of a run on ``station``: its world seed, whether it is drawn
    (``tolerances``) and each drawn parameter that differs from nominal with its nominal
    value.  For reports: a learner is given ``station`` itself, never this."""
    return {"tolerances": station.world.tolerances,
            **draw_world(station, station.world).as_dict()}
