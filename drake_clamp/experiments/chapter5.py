"""Thesis chapter 5: a GP pose map over force and location, measurement locations chosen by
active learning (Algorithm 4) or in order (linear positioning), and fast replays at a
location never measured (``pose_map.replay_location_m``, 360 mm by default: an evaluation
location, never a candidate, so no map has measured it; the scenario refuses a candidate).

A measurement at X_w is the stiffness-based interaction (section 5.1.2) from 0 to 10 N in
increments of dF_n = 0.5 N, the station in its initial pose for X_w; its settled accepted
poses (``InteractionLog.settled_poses``) are the samples of Theta(F_z, X_w).  Measuring
every candidate once gives a ground truth the thesis did not have; it is used as the
measurement each strategy gets when it asks for a location (the same simulation either way;
``cached_ground_truth`` caches it on disk under ``ground_truth_key``).  The ground truth also
measures the evaluation locations (``pose_map.evaluation_locations_m``, none of them a
candidate, each its own simulation); the true error of every map, of both strategies and
at every J, is scored there and nowhere else.

The GP's prior mean (``pose_map.prior_mean``): ``zero``, the thesis's, or ``kinematic``
(beyond the thesis), the seated pose of the unloaded contact at X_w (``kinematic_pose``:
the guide's rest pose from the beam's nominal geometry, solved for the joint angles by the
arm's kinematics, as ``MakeClampStation`` seats the tool), tabulated on a 2 mm grid over
every location the study asks about (``kinematic_prior_mean``), or ``loaded`` (the default,
beyond the thesis), a function of F_z and X_w: the joint angles the joint sensor reads with
the tool seated at X_w and F_z applied with zero shear and torque, from the nominal model
(``loaded_pose``: the nominal beam's large deflection under a follower force, the arm's
inverse kinematics, and on a motor-side sensor the joints' own deflection), tabulated every
5 mm and every 0.5 N (``loaded_prior_mean``).  Known in any real cell without a
measurement, neither enters the ground truth's cache key.

Why ``loaded``: it is known in any cell without a measurement (the nominal beam, the arm's
kinematics), and the residual it leaves is the model's own error and the world's tolerances,
not the beam's X_w^3 deflection.  Its J = 0 row (``prior_only_errors``: every prior mean
alone against each world's truth, ``loaded``, the linear compliance K_wp^-1, which is no
``prior_mean`` choice, ``kinematic`` and zero) says what the measurements add; on the
zero-tolerance world the loaded prior alone is within epsilon, so that world alone cannot
tell the strategies apart, and the campaign over drawn worlds (``pose_map_campaign``,
``pose_map.world_seeds``) is the chapter's result (docs/chapter5.md has the figures).

The honest map (issue 29, the defaults): a per-trial offset per measurement
(``pose_map.per_trial_offset``), so that the latent std is meant to be the map's own error
(the stopping rule still uses the predictive std, ``stopping_std: predictive``: over the
campaign's worlds the latent one covered the noise-free truth at 2 sigma in only 37-72% at
J = 2..7, docs/chapter5.md); the residual's amplitude bounded by the prior mean's
largest error over reserved worlds and the trial offset's by the trial variation's sizes
(``tolerance_study``, ``gp_bounds``; ``amplitude_bounds: none`` for maximum likelihood
alone).  Today's map before it: ``per_trial_offset: false``, ``amplitude_bounds: none``,
``stopping_std: predictive``.  The least number of measurements that may stop Algorithm 4
is ``pose_map.min_measurements_to_stop`` (2): Algorithm 4's own loop, and with one location
the map has seen no change along X_w, so its std there is the length-scale floor's
assumption, not data; the saving if one location may stop is reported beside it
(``measurement_saving_percent_one_location``, ``saving_one_location_*``).

Every map's X_w length scale is bounded below by the beam's free length at the location
nearest the clamp (``gp_fit_options``, ``location_length_scale_floor_m``): no shorter
wiggle is physical, and without the bound two or three measured locations collapse.

The truth the maps are scored on (``TRUTH``, "noise-free"): at each evaluation location the
same stiffness-based interaction on a station without sensor noise and without trial
variation (``truth_scenario``: the F/T sensor's accuracy and resolution terms 0, so its noise
std is 0; ``variation.enabled: false``, so the guide sits at the nominal X_w, every joint's
deadband is the nominal 0.005 rad and the F/T does not drift).  It is deterministic: any
seed gives the same poses.  Why this and not the mean of several seeded trials: a mean of n
noisy trials still carries 1/sqrt(n) of their scatter (3-5 mrad for one trial, a floor of
about 1.5 mrad at n = 5 for five times the cost) and mixes poses the controller reached at
different forces; the noise-free run is the station's own settled pose at each force level,
what a map learned from noisy, varied measurements should recover, and its error is the map's
alone.  The measurements the strategies learn from stay noisy and varied.  What it keeps is
the encoders' quantization (``station.arm.encoder_counts_per_turn``, Kinova's 3,686,400 and
2,534,400 counts a turn: 1.7 and 2.5 urad, deterministic) and the controller's own settling
within its thresholds: the truth is the station's pose on the controller's path, in the
scenario's world (``station.world``).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Callable

import numpy as np

from drake_clamp.experiments.campaign import LOCAL, Backend, run_tasks
from drake_clamp.experiments.interaction import run_interaction
from drake_clamp.experiments.replay import (ReplayResult, ReplaySummary, fastest_acceptable_speed,
                                            feedforward_only, sweep, velocity_limit_speed)
from drake_clamp.experiments.results import Result
from drake_clamp.learning.active import force_levels_N as active_force_levels_N
from drake_clamp.learning.active import learn_pose_map, stopping_measurements
from drake_clamp.learning.gp_pose_map import (GpPoseMap, PoseMapAtLocation,
                                              TabulatedLoadedPriorMean, TabulatedPriorMean,
                                              location_length_scale_floor_m, station_signature)
from drake_clamp.learning.profile import SigmoidForceProfile
from drake_clamp.scenario import START_POSES, Scenario, with_overrides
from drake_clamp.scenario.world import draw_world, world_summary
from drake_clamp.scenario.world_sections import WorldConfig
from drake_clamp.station.arm import ArmKinematics, planar_arm_text
from drake_clamp.station.beam import loaded_guide_displacement, loaded_guide_displacement_grid
from drake_clamp.station.station import arm_joint_stiffness, initial_joint_angles
from drake_clamp.systems.pose_map_source import GpPoseMapTrajectorySource


def candidates_m(scenario: Scenario) -> list[float]:
    return scenario.pose_map.candidate_locations_m()


def evaluation_m(scenario: Scenario) -> list[float]:
    return [round(float(x), 6) for x in scenario.pose_map.evaluation_locations_m]


def force_levels_N(scenario: Scenario) -> np.ndarray:
    """Eq. 5.11's force levels: every ``pose_map.normal_force_increment_N`` up to the
    stiffness target (``learning.active.force_levels_N``, as ``drake-clamp next-location``)."""
    return active_force_levels_N(scenario.stiffness.target_normal_force_N,
                                 scenario.pose_map.normal_force_increment_N)


PRIOR_GRID_STEP_M = 0.002  # the cubic spline's error on it: below 1e-8 rad
PRIOR_GRID_MARGIN_M = 0.010


def kinematic_pose(scenario: Scenario, location_m, kinematics: ArmKinematics | None = None
                   ) -> np.ndarray:
    """The kinematic pose of the unloaded contact at X_w = ``location_m`` (3,) rad: the
    joint angles that seat the tool tip on the unloaded guide, normal to it, from the arm's
    kinematics and the beam's nominal geometry (``initial_joint_angles``, the station's
    initial pose for a nominal trial).  No Diagram is built."""
    kinematics = kinematics or ArmKinematics()
    return initial_joint_angles(kinematics, scenario.station, float(location_m),
                                "pose_map.prior_mean")


def prior_grid_m(scenario: Scenario, step_m: float = PRIOR_GRID_STEP_M) -> np.ndarray:
    """The locations the prior mean is tabulated at: every ``step_m`` (2 mm) over the
    candidates, the evaluation locations and the replay location, 10 mm beyond either end."""
    c = scenario.pose_map
    every = candidates_m(scenario) + evaluation_m(scenario) + [c.replay_location_m]
    lo, hi = min(every) - PRIOR_GRID_MARGIN_M, max(every) + PRIOR_GRID_MARGIN_M
    n = int(np.ceil((hi - lo) / step_m - 1e-9)) + 1
    return lo + step_m * np.arange(n)


def kinematic_prior_mean(scenario: Scenario, locations_m=None) -> TabulatedPriorMean:
    """``kinematic_pose`` tabulated at ``locations_m`` (default ``prior_grid_m``)."""
    kinematics = ArmKinematics()
    locations = prior_grid_m(scenario) if locations_m is None else locations_m
    return TabulatedPriorMean.from_function(lambda x: kinematic_pose(scenario, x, kinematics),
                                            locations, kind="kinematic")


# The loaded table's location step: at 5 mm (and 0.5 N) its bicubic spline is within 1e-7
# rad of ``loaded_pose`` off the grid (measured over 311-419 mm, 0.3-11.3 N); 1.0 s to
# tabulate the default study's 305-425 mm (6.7 s before the elastica was shot over every
# location at once and the poses solved by Newton's method on the closed-form kinematics;
# the same table to 1e-13 rad).
LOADED_GRID_STEP_M = 0.005


def loaded_pose(scenario: Scenario, location_m, forces_N, kinematics: ArmKinematics | None = None,
                model: str = "elastica", joint_stiffness=None,
                guide_displacement=None) -> np.ndarray:
    """The loaded pose (n, 3) rad at X_w = ``location_m`` for each of ``forces_N``: the joint
    angles the station's joint sensor reads with the tool seated at X_w and the normal force
    F_z applied with zero shear and zero torque, from the nominal model alone (no
    simulation).

    The guide moves by the nominal workpiece's compliance (``loaded_guide_displacement``, of
    ``model``: ``linear``, K_wp^-1 [F_z, 0, 0] of ``tool_frame_stiffness``; ``incremental``,
    the same in force steps that follow the guide's rotation; ``elastica``, the default, the
    large-deflection beam), the tool with it: the seat's tool pose [x, z, pitch]
    + [P_z, -P_x, P_theta] (z along the tool is world +x, x is world -z, theta_y and the
    pitch both about world y), solved for the link angles by the arm's kinematics.  A
    motor-side sensor (``station.arm.joint_sensor: motor``) also reads the joints' own
    deflection under the load, K_theta^-1 J^T [F_z, 0, 0] (``arm_joint_stiffness``, as
    ``ClampStation.nominal_joint_stiffness`` composes it).  At F_z = 0 it is
    ``kinematic_pose``.  ``guide_displacement``: the guide's displacements (n, 3) at
    ``forces_N``, where they were computed already (``loaded_guide_displacement_grid``).
    Measured against noise-free station runs of the stiffness-based
    interaction (its settled poses, shear under 0.8 N) at 315 / 365 / 415 mm, to 10.5 N: max
    error 0.0035 / 0.0094 / 0.0248 rad linear, 0.0029 / 0.0071 / 0.0197 incremental, 0.0025
    / 0.0040 / 0.0062 elastica (link-side sensor; the motor side in
    ``loaded_guide_displacement``), against 0.13-0.29 rad for the kinematic pose."""
    kinematics = kinematics or ArmKinematics()
    x = float(location_m)
    forces = np.atleast_1d(np.asarray(forces_N, dtype=float)).ravel()
    seat_q = kinematic_pose(scenario, x, kinematics)
    seat = kinematics.tool_pose(seat_q)
    P = loaded_guide_displacement(scenario.station.beam, x, forces, model) \
        if guide_displacement is None else np.asarray(guide_displacement, dtype=float)
    motor = scenario.station.arm.joint_sensor == "motor"
    if motor and joint_stiffness is None:
        joint_stiffness = arm_joint_stiffness(kinematics, scenario.station)
    out = np.empty((len(forces), 3))
    q = seat_q
    for k in np.argsort(np.abs(forces), kind="stable"):  # warm starts outward from 0 N
        q = seat_q if forces[k] == 0 else kinematics.solve_pose_near(
            seat + np.array([P[k, 0], -P[k, 1], P[k, 2]]), q)
        out[k] = q
        if motor:
            out[k] = q + kinematics.jacobian(q).T @ np.array([forces[k], 0.0, 0.0]) \
                / np.asarray(joint_stiffness, dtype=float)
    return out


def loaded_poses(scenario: Scenario, locations_m, forces_N, kinematics: ArmKinematics,
                 joint_stiffness=None) -> list[np.ndarray]:
    """``loaded_pose`` (elastica) at each of ``locations_m`` for ``forces_N``, the guide's
    displacements shot at every location at once (``loaded_guide_displacement_grid``)."""
    P = loaded_guide_displacement_grid(scenario.station.beam, locations_m, forces_N)
    return [loaded_pose(scenario, x, forces_N, kinematics, joint_stiffness=joint_stiffness,
                        guide_displacement=P_x) for x, P_x in zip(locations_m, P)]


def loaded_force_grid_N(scenario: Scenario) -> np.ndarray:
    """The forces the loaded prior mean is tabulated at: 0 to 1.5 times the stiffness target
    every ``pose_map.normal_force_increment_N`` (beyond it, linear)."""
    step = scenario.pose_map.normal_force_increment_N
    top = 1.5 * scenario.stiffness.target_normal_force_N
    return step * np.arange(int(np.ceil(top / step - 1e-9)) + 1)


# Tables already made in this process, by (repr of the station's config, locations, forces):
# ``loaded_pose`` is a function of these alone (the station's nominal model, no simulation),
# and every GP fit of a process (a study's, each command's) asks for the same one.
_LOADED_TABLES: dict[tuple, np.ndarray] = {}
_LOADED_TABLES_KEPT = 16


def _nominal_repr(station) -> str:
    """The nominal station's repr, its world section left out: a prior mean reads the
    nominal station alone, the same in every world."""
    return repr(dataclasses.replace(station, world=WorldConfig()))


def loaded_prior_mean(scenario: Scenario, locations_m=None) -> TabulatedLoadedPriorMean:
    """``loaded_pose`` tabulated at ``locations_m`` (default ``prior_grid_m`` every
    ``LOADED_GRID_STEP_M``) times ``loaded_force_grid_N``; a table made before in this
    process for the same station config, locations and forces is reused (the same numbers,
    not recomputed: a few seconds a table)."""
    locations = (prior_grid_m(scenario, LOADED_GRID_STEP_M) if locations_m is None
                 else np.asarray(locations_m, dtype=float))
    forces = loaded_force_grid_N(scenario)
    key = (_nominal_repr(scenario.station), tuple(locations.tolist()), tuple(forces.tolist()))
    table = _LOADED_TABLES.get(key)
    if table is None:
        kinematics = ArmKinematics()
        stiffness = (arm_joint_stiffness(kinematics, scenario.station)
                     if scenario.station.arm.joint_sensor == "motor" else None)
        table = np.array(loaded_poses(scenario, locations, forces, kinematics, stiffness))
        if len(_LOADED_TABLES) >= _LOADED_TABLES_KEPT:
            _LOADED_TABLES.pop(next(iter(_LOADED_TABLES)))  # the oldest
        _LOADED_TABLES[key] = table
    return TabulatedLoadedPriorMean(locations, forces, table.copy(), kind="loaded")


def prior_mean(scenario: Scenario, locations_m=None):
    """The GP's prior mean for ``pose_map.prior_mean``: None (zero), the kinematic one or the
    loaded one, tabulated at ``locations_m`` (default ``prior_grid_m``)."""
    kind = scenario.pose_map.prior_mean
    if kind == "kinematic":
        return kinematic_prior_mean(scenario, locations_m)
    if kind == "loaded":
        return loaded_prior_mean(scenario, locations_m)
    return None


def gp_fit_options(scenario: Scenario, locations_m, prior_locations_m=None) -> dict:
    """``GpPoseMap.fit``'s keyword arguments for a map over ``locations_m`` (m) on this
    station: the prior mean of ``pose_map.prior_mean`` (the kinematic one tabulated every 2 mm,
    the loaded one every 5 mm, over ``locations_m`` and ``prior_locations_m``, 10 mm beyond
    either end) and the X_w
    length-scale floor, the beam's free length at the location of either set nearest the
    clamp (``location_length_scale_floor_m``)."""
    every = [float(x) for x in locations_m] + [float(x) for x in (prior_locations_m or [])]
    step = LOADED_GRID_STEP_M if scenario.pose_map.prior_mean == "loaded" else PRIOR_GRID_STEP_M
    lo, hi = min(every) - PRIOR_GRID_MARGIN_M, max(every) + PRIOR_GRID_MARGIN_M
    n = int(np.ceil((hi - lo) / step - 1e-9)) + 1
    mean = prior_mean(scenario, lo + step * np.arange(n))
    floor = location_length_scale_floor_m(scenario.station.beam.clamp_length_m, min(every))
    return {"prior_mean": mean, "min_location_length_scale_m": floor}


# The J = 0 row (``prior_only_errors``): every prior mean alone, no measurement.  The linear
# compliance is no ``pose_map.prior_mean`` choice (the GP never fits about it), but
# ``loaded_pose``'s ``model="linear"`` (the seat moved by K_wp^-1 [F_z, 0, 0]) is reported
# beside the three that are.
PRIOR_ONLY_KINDS = ("loaded", "linear_compliance", "kinematic", "zero")


def prior_alone_pose(scenario: Scenario, kind: str, location_m: float, forces_N,
                     kinematics: ArmKinematics | None = None) -> np.ndarray:
    """The prior mean ``kind`` (``PRIOR_ONLY_KINDS``) alone at ``location_m`` and each of
    ``forces_N`` (n, 3) rad, of the nominal scenario: the map at J = 0.  ``zero`` is 0 rad
    (the thesis's zero-mean GP before any data)."""
    forces = np.atleast_1d(np.asarray(forces_N, dtype=float))
    kinematics = kinematics or ArmKinematics()
    if kind == "loaded":
        return loaded_pose(scenario, location_m, forces, kinematics)
    if kind == "linear_compliance":
        return loaded_pose(scenario, location_m, forces, kinematics, model="linear")
    if kind == "kinematic":
        return np.tile(kinematic_pose(scenario, location_m, kinematics), (len(forces), 1))
    if kind == "zero":
        return np.zeros((len(forces), 3))
    raise ValueError(f"prior kind must be one of {PRIOR_ONLY_KINDS} (got {kind!r})")


def prior_only_errors(scenario: Scenario, truth: dict) -> dict[str, float]:
    """J = 0: the largest |prior mean - truth| (rad) of every ``PRIOR_ONLY_KINDS`` over the
    evaluation locations, the force levels and the joints, the truth of ``truth``
    (``ground_truth``, of the world it was measured on) and the prior of the nominal
    ``scenario``."""
    forces = force_levels_N(scenario)
    kinematics = ArmKinematics()
    out = {}
    for kind in PRIOR_ONLY_KINDS:
        out[kind] = float(max(
            np.abs(prior_alone_pose(scenario, kind, x, forces, kinematics)
                   - true_pose(truth, x, forces)).max()
            for x in truth["evaluation_locations"]))
    return out


# The GP's bounds from a tolerance study (``gp_bounds``).  The loaded model's own error on the
# nominal station, which no tolerance draw shows: ``loaded_pose``'s largest against noise-free
# nominal runs, 315-415 mm (6.2 mrad, elastica, link side; its docstring), the lab's own
# validation of its model.
MODEL_ERROR_ALLOWANCE_RAD = 0.0062
STUDY_LOCATION_STEP_M = 0.020  # the study's locations: the candidates' span every 20 mm
AMPLITUDE_FLOOR_RAD = 1e-4     # the lower bound of both amplitudes
_STUDIES: dict[str, dict] = {}


def tolerance_study(scenario: Scenario) -> dict:
    """What the prior mean's error can be over worlds, from the tolerances and the nominal
    model alone (no simulation, so nothing the evaluation measures): for each world of
    ``pose_map.tolerance_study_seeds`` (``station.world`` published tolerances, reserved
    seeds, never evaluated), the model's pose in that world (``loaded_pose`` of the drawn
    beam, mount and clamp, at the drawn guide position, by the drawn arm's links and read
    through its joints' zero offsets; the drawn joint stiffnesses on a motor-side sensor)
    against the nominal prior mean, over the candidates' span every
    20 mm and the force levels.  Returns ``prior_error_rad`` (per joint, the largest over
    the study's worlds, plus ``MODEL_ERROR_ALLOWANCE_RAD``), ``worlds`` (seeds) and the
    per-trial offset's size ``trial_offset_rad`` per joint from the trial variation: the
    pose's slope along X_w times ``variation.contact_location_tolerance_m``, plus its slope
    in F_z times twice the F_z drift std over ``pose_map.measurement_duration_s``, plus the
    deadband spread ``variation.min_joint_move_spread_rad`` (each a bound on how far one
    trial's poses move together).  The same for every world seed of a campaign (cached per
    nominal scenario in this process)."""
    c, v = scenario.pose_map, scenario.variation
    key = json.dumps([_nominal_repr(scenario.station), c.prior_mean, c.tolerance_study_seeds,
                      c.first_location_m, c.last_location_m, vars(v), c.measurement_duration_s,
                      scenario.stiffness.target_normal_force_N, c.normal_force_increment_N],
                     default=str)
    if key in _STUDIES:
        return _STUDIES[key]
    nominal = dataclasses.replace(scenario, station=dataclasses.replace(
        scenario.station, world=WorldConfig()))
    forces = force_levels_N(scenario)
    n = int(round((c.last_location_m - c.first_location_m) / STUDY_LOCATION_STEP_M)) + 1
    locations = np.linspace(c.first_location_m, c.last_location_m, max(n, 2))
    kinematics = ArmKinematics()
    prior_kind = c.prior_mean
    prior_at = {x: prior_alone_pose(nominal, prior_kind, x, forces, kinematics)
                for x in locations}
    worst = np.zeros(3)
    motor = scenario.station.arm.joint_sensor == "motor"
    for seed in c.tolerance_study_seeds:
        world = draw_world(nominal.station, dataclasses.replace(
            scenario.station.world, tolerances="published", seed=int(seed)))
        drawn = dataclasses.replace(nominal, station=world.station)
        stiffness = (np.asarray(arm_joint_stiffness(kinematics, world.station))
                     * np.asarray(world.joint_stiffness_factors) if motor else None)
        # The world's own arm (its links and tool), read through its joints' zero offsets.
        true_kinematics = kinematics if world.arm_is_nominal else ArmKinematics(
            planar_arm_text(world.link_length_errors_m, world.tool_mass_factor))
        poses = loaded_poses(drawn, locations + world.guide_offset_m, forces, true_kinematics,
                             joint_stiffness=stiffness)
        for x, pose in zip(locations, poses):
            pose = pose - np.asarray(world.joint_zero_offsets_rad)
            worst = np.maximum(worst, np.abs(pose - prior_at[x]).max(axis=0))
    loaded = dict(zip(locations, loaded_poses(nominal, locations, forces, kinematics)))
    dx = 1e-3
    shifted = loaded_poses(nominal, locations + dx, forces, kinematics)
    slope_x = np.max([np.abs(moved - loaded[x]).max(axis=0) / dx
                      for x, moved in zip(locations, shifted)], axis=0)
    slope_F = np.max([np.abs(np.diff(loaded[x], axis=0)).max(axis=0) / np.diff(forces).min()
                      for x in locations], axis=0)
    if v.enabled:
        drift_N = 2.0 * v.ft_drift_std_per_s[0] * c.measurement_duration_s
        offset = (slope_x * v.contact_location_tolerance_m + slope_F * drift_N
                  + v.min_joint_move_spread_rad)
    else:
        offset = np.zeros(3)
    study = {"worlds": [int(k) for k in c.tolerance_study_seeds],
             "prior_mean": prior_kind,
             "prior_error_rad": [float(e) for e in worst + MODEL_ERROR_ALLOWANCE_RAD],
             "trial_offset_rad": [float(max(o, 2 * AMPLITUDE_FLOOR_RAD)) for o in offset]}
    _STUDIES[key] = study
    return study


def gp_bounds(scenario: Scenario, study: dict | None = None) -> dict:
    """``learn_pose_map``'s amplitude bounds for ``pose_map.amplitude_bounds``: none
    (``none``: maximum likelihood alone) or, from ``tolerance_study`` (``tolerance_study``),
    each joint's residual amplitude within (1e-4 rad, the prior's largest error over the
    study's worlds) and, with ``per_trial_offset``, the per-trial offset's within (1e-4 rad,
    the trial variation's size).  The zero prior mean's residual is the angles themselves
    (the GP centred on their mean), which no tolerance bounds: its residual is left free."""
    c = scenario.pose_map
    if c.amplitude_bounds == "none":
        return {}
    study = study or tolerance_study(scenario)
    out = {}
    if c.prior_mean != "zero":
        out["residual_amplitude_bounds_rad"] = [(AMPLITUDE_FLOOR_RAD, e)
                                                for e in study["prior_error_rad"]]
    if c.per_trial_offset:
        out["trial_offset_bounds_rad"] = [(AMPLITUDE_FLOOR_RAD, o)
                                          for o in study["trial_offset_rad"]]
    return out


def learning_options(scenario: Scenario, truth: dict, study: dict | None = None) -> dict:
    """Every keyword ``learn_pose_map`` takes from the scenario beyond the data: the prior mean
    and the length-scale floor (``gp_fit_options``), the per-trial offset, the amplitude bounds
    (``gp_bounds``; ``study`` a ``tolerance_study`` made before), the stopping std and the
    least J to stop at."""
    c = scenario.pose_map
    options = gp_fit_options(scenario, truth["locations"],
                             truth["evaluation_locations"] + [c.replay_location_m])
    options.update(gp_bounds(scenario, study), per_trial_offset=c.per_trial_offset,
                   stopping_std=c.stopping_std,
                   min_measurements_to_stop=c.min_measurements_to_stop)
    return options


TRUTH = "noise-free"  # how the truth is made (the summary's ``truth``), see the module


def truth_scenario(scenario: Scenario) -> Scenario:
    """The scenario of the truth runs: no sensor noise, no trial variation (see the module)."""
    return with_overrides(scenario, {"station.sensor.accuracy_95_fraction": [0.0, 0.0, 0.0],
                                     "station.sensor.resolution": [0.0, 0.0, 0.0],
                                     "variation.enabled": False}, where="in the truth runs, with")


def measure_location(scenario: Scenario, location_m: float, seed: int | None = None) -> dict:
    """The stiffness-based measurement at ``location_m``: accepted (F_z, theta) samples.
    ``seed`` (default the scenario's sensor seed) draws the noise and the trial variation:
    give each measurement its own, as each re-clamping of the guide is its own."""
    config = with_overrides(scenario, {
        "station.tool_location_m": location_m,
        "stiffness.normal_force_increment_N": scenario.pose_map.normal_force_increment_N},
        where="measuring a location, with")
    result = run_interaction(config, "stiffness", seed=seed)
    log = result.log
    keep = log.settled_poses
    return {"location_m": location_m, "force_N": log.wrench[keep, 0], "theta_rad": log.theta[keep],
            "succeeded": result.summary.succeeded,
            "failure_reason": result.summary.failure_reason,
            "iterations": result.summary.iterations}


def ground_truth_key(scenario: Scenario) -> str:
    """What a ground truth depends on (JSON): the station, the stiffness-based interaction,
    the candidates, the evaluation locations, dF_n, the trial variation, the world
    (``station.world``: its tolerances and seed) and the seed; not
    the GP's prior mean (``pose_map.prior_mean``), which the measurements do not depend on."""
    return json.dumps({"station": station_signature(scenario.station),
                       "location": scenario.station.tool_location_m,
                       "stiffness": vars(scenario.stiffness),
                       "candidates_m": candidates_m(scenario),
                       "evaluation_m": evaluation_m(scenario),
                       "increment_N": scenario.pose_map.normal_force_increment_N,
                       "variation": vars(scenario.variation),
                       "sensor": vars(scenario.station.sensor),
                       "world": vars(scenario.station.world),
                       "truth": TRUTH,
                       "seed": scenario.station.sensor.seed},
                      sort_keys=True, default=str)


def ground_truth(scenario: Scenario, backend: Backend = LOCAL,
                 progress: Callable[[str], None] = lambda line: None) -> dict:
    """All candidates measured once each (noisy, varied: what the strategies learn from) and
    the truth at every evaluation location (``truth_scenario``: noise-free, variation-free),
    on ``backend``, in the scenario's world (``station.world``: the truth is that world's).
    Each location is measured with its own seed (the scenario's plus its index), as each
    re-clamping of the guide is its own (the truth runs do not depend on it).  Returns
    ``truth`` (``TRUTH``), ``locations``, ``succeeded``, ``evaluation_locations``,
    ``evaluation_succeeded`` and ``samples``: (F_z (n,) N, theta (n, 3) rad) keyed by
    location in m (the two sets are disjoint)."""
    progress(f"  ground truth: measuring {len(candidates_m(scenario))} candidate and "
             f"{len(evaluation_m(scenario))} evaluation locations on {backend.description} ...")
    results = run_tasks(measure_location, _ground_truth_tasks(scenario), backend,
                        "ground-truth locations")
    return _assemble_ground_truth(scenario, results, progress)


def _assemble_ground_truth(scenario: Scenario, results: list[dict],
                           progress: Callable[[str], None] = lambda line: None) -> dict:
    locations, evaluation = candidates_m(scenario), evaluation_m(scenario)
    for k, result in enumerate(results):
        kind = "candidate" if k < len(locations) else f"evaluation, {TRUTH} truth"
        progress(f"  X_w = {1e3 * result['location_m']:.0f} mm ({kind}): "
                 f"{'ok' if result['succeeded'] else 'FAILED: ' + result['failure_reason']}, "
                 f"{len(result['force_N'])} poses")
    return {"truth": TRUTH, "locations": locations,
            "succeeded": [r["succeeded"] for r in results[:len(locations)]],
            "evaluation_locations": evaluation,
            "evaluation_succeeded": [r["succeeded"] for r in results[len(locations):]],
            "samples": {r["location_m"]: (np.asarray(r["force_N"]), np.asarray(r["theta_rad"]))
                        for r in results}}


def _write_ground_truth(scenario: Scenario, path: Path, truth: dict) -> None:
    arrays = {"key": np.array(ground_truth_key(scenario)), "truth": np.array(truth["truth"]),
              "locations": np.array(truth["locations"]),
              "succeeded": np.array(truth["succeeded"]),
              "evaluation_locations": np.array(truth["evaluation_locations"]),
              "evaluation_succeeded": np.array(truth["evaluation_succeeded"])}
    for prefix, locations in (("", truth["locations"]),
                              ("evaluation_", truth["evaluation_locations"])):
        for k, x in enumerate(locations):
            arrays[f"{prefix}force_{k}"], arrays[f"{prefix}theta_{k}"] = truth["samples"][x]
    np.savez(path, **arrays)


def cached_ground_truth(scenario: Scenario, path: Path, backend: Backend = LOCAL,
                        progress: Callable[[str], None] = lambda line: None) -> dict:
    """Chapter 5's ground truth (``ground_truth``), read from ``path`` (npz) if it was
    measured for the same ``ground_truth_key``, otherwise measured (on ``backend``) and
    written there: the one file this module writes, the cache ``drake-clamp pose-map`` keeps
    in its report folder (``commands.pose_map``).  ``progress`` gets the lines to print."""
    key = ground_truth_key(scenario)
    if path.is_file():
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) == key:
                progress(f"  ground truth: reusing {path}")
                return _unpack_ground_truth(data)
    _write_ground_truth(scenario, path, ground_truth(scenario, backend, progress))
    with np.load(path, allow_pickle=False) as data:
        return _unpack_ground_truth(data)


def _unpack_ground_truth(data) -> dict:
    truth = {"truth": str(data["truth"]), "locations": [float(x) for x in data["locations"]],
             "succeeded": [bool(s) for s in data["succeeded"]],
             "evaluation_locations": [float(x) for x in data["evaluation_locations"]],
             "evaluation_succeeded": [bool(s) for s in data["evaluation_succeeded"]],
             "samples": {}}
    for prefix, key in (("", "locations"), ("evaluation_", "evaluation_locations")):
        for k, x in enumerate(truth[key]):
            truth["samples"][x] = (np.array(data[f"{prefix}force_{k}"]),
                                   np.array(data[f"{prefix}theta_{k}"]))
    return truth


def true_pose(truth: dict, location_m: float, forces_N) -> np.ndarray:
    """The truth's angles at ``location_m`` interpolated at ``forces_N`` (n, 3)."""
    F, theta = truth["samples"][location_m]
    order = np.argsort(F)
    return np.column_stack([np.interp(forces_N, F[order], theta[order, j]) for j in range(3)])


@dataclass(frozen=True)
class GpReplay(Result):
    """One replay of a J-measurement GP map at the unmeasured location: its ``replay``
    summary and the map's largest predicted std there ``predicted_std_max_rad`` (rad, over
    the force grid and the joints).  The JSON has the replay's keys beside it."""

    replay: ReplaySummary
    predicted_std_max_rad: float

    def as_dict(self) -> dict:
        return {**self.replay.as_dict(), "predicted_std_max_rad": self.predicted_std_max_rad}


@dataclass(frozen=True)
class StrategyResult(Result):
    """One strategy's learning and replays (``pose_map_summary.json``'s ``strategies``).

    Per J = 1, 2, ... measurements: the measured locations ``sequence_mm`` (mm),
    ``sigma_bar_rad`` (rad, Eq. 5.11 of ``stopping_std``), on the evaluation set the true max
    and RMS errors (rad), ``sigma_bar_evaluation_rad`` (rad, the largest predicted latent
    std there), ``within_2sigma``, the 2-sigma ``coverage_2sigma`` (latent) and
    ``coverage_2sigma_predictive`` (fractions); ``measurements_to_epsilon`` (None: never)
    and the true max error there (rad), ``measurements_to_epsilon_one_location`` where the
    same run stops if one location may stop it; ``prior_only_max_error_rad`` (rad) the J = 0
    row, the prior mean alone against the truth (``prior_only_errors``);
    ``noise_std_rad`` (rad, per joint) the fitted noise, ``trial_offset_std_rad`` (rad, per J
    and joint) the fitted per-trial offset's std (zeros without ``per_trial_offset``).
    The replayed map has ``replay_map_measurements`` J (``replay_location_measured``: it
    measured the replay location); its replays by start pose, tracked at
    ``tracking_gain_per_s`` (1/s) and pure feed-forward, with their fastest acceptable speeds
    (under ours and the thesis's limits); ``start_pose`` the one whose sweep the JSON also
    gives as ``replay`` and ``fastest_acceptable_speed``; ``velocity_limit_speed`` where a
    joint velocity limit clips; ``kernels`` the fitted kernels, one per joint."""

    prior_mean: str
    sequence_mm: list[float]
    sigma_bar_rad: list[float]
    measurements_to_epsilon: int | None
    measurements_to_epsilon_one_location: int | None
    prior_only_max_error_rad: float
    true_max_error_rad: list[float]
    true_rms_error_rad: list[float]
    sigma_bar_evaluation_rad: list[float]
    within_2sigma: list[bool]
    true_max_error_at_epsilon_rad: float | None
    coverage_2sigma: list[float]
    coverage_2sigma_predictive: list[float]
    stopping_std: str
    noise_std_rad: list[float]
    trial_offset_std_rad: list[list[float]]
    replay_map_measurements: int
    replay_location_measured: bool
    start_pose: str
    replays_by_start_pose: dict[str, list[GpReplay]]
    fastest_acceptable_speed_by_start_pose: dict[str, float | None]
    tracking_gain_per_s: float
    fastest_acceptable_speed_thesis_limits_by_start_pose: dict[str, float | None]
    replays_feedforward_only_by_start_pose: dict[str, list[GpReplay]]
    fastest_acceptable_speed_feedforward_only_by_start_pose: dict[str, float | None]
    fastest_acceptable_speed_thesis_limits_feedforward_only_by_start_pose: dict[str, float | None]
    velocity_limit_speed: float
    kernels: list[str]

    def as_dict(self) -> dict:
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.startswith("replays_"):
                value = {pose: [r.as_dict() for r in replays] for pose, replays in value.items()}
            if f.name != "start_pose":
                out[f.name] = value
        if self.start_pose:  # no replays (a drawn world's learning alone): no replay keys
            out["replay"] = out["replays_by_start_pose"][self.start_pose]
            out["fastest_acceptable_speed"] = \
                self.fastest_acceptable_speed_by_start_pose[self.start_pose]
        return out


@dataclass(frozen=True)
class PoseMapSummary(Result):
    """Chapter 5's figures (``pose_map_summary.json``): ``strategies`` (active, linear);
    the replays' ``replay_location_m`` (m) and ``replay_start_pose``; the evaluation set's
    ``evaluation_locations_mm`` (mm); ``ground_truth_all_succeeded``; how the ``truth`` was
    made; ``stopping_std``, ``prior_mean`` and the GP's ``min_location_length_scale_m`` (m);
    ``measurement_saving_percent`` (%) of active learning at epsilon (None: one never got
    there) under the rule that the ``min_measurements_to_stop``-th measurement is the first
    that may stop, ``measurement_saving_percent_one_location`` if the first may;
    ``prior_only_max_error_by_prior_rad`` the J = 0 row of every ``PRIOR_ONLY_KINDS``;
    ``per_trial_offset``, ``amplitude_bounds`` and the bounds they gave (rad, per joint);
    ``true_max_error_by_prior_rad`` per prior mean and strategy the true max error per J
    (learning only, no replays; ``{}`` unless asked).  ``commands.pose_map`` adds
    ``wall_time_s`` (s) and ``backend``."""

    strategies: dict[str, StrategyResult]
    replay_location_m: float
    replay_start_pose: str
    evaluation_locations_mm: list[float]
    ground_truth_all_succeeded: bool
    truth: str
    stopping_std: str
    prior_mean: str
    min_location_length_scale_m: float | None
    measurement_saving_percent: float | None
    measurement_saving_percent_one_location: float | None
    min_measurements_to_stop: int
    prior_only_max_error_by_prior_rad: dict[str, float]
    per_trial_offset: bool
    amplitude_bounds: str
    residual_amplitude_bounds_rad: list | None
    trial_offset_bounds_rad: list | None
    true_max_error_by_prior_rad: dict[str, dict[str, list[float]]]
    wall_time_s: float | None = None
    backend: str | None = None
    world: dict | None = None  # the world measured on (``world_summary``)

    def as_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["strategies"] = {name: s.as_dict() for name, s in self.strategies.items()}
        for name in ("wall_time_s", "backend", "world"):
            if out[name] is None:
                del out[name]
        return out


@dataclass
class PoseMapStudy:
    """Chapter 5's result.  ``summary`` (``pose_map_summary.json``); ``runs`` each
    strategy's ``ActiveLearningRun``; ``replay_maps`` the J-measurement map each strategy
    replays; ``replays`` by strategy and start pose."""

    summary: PoseMapSummary
    runs: dict
    replay_maps: dict[str, GpPoseMap]
    replays: dict[str, dict[str, list[ReplayResult]]]


def learn_both(scenario: Scenario, truth: dict, study: dict | None = None) -> dict:
    """Both strategies' ``LearningRun`` on ``truth`` with the scenario's options
    (``learning_options``), no replays."""
    c = scenario.pose_map
    forces = force_levels_N(scenario)
    options = learning_options(scenario, truth, study)
    return {strategy: learn_pose_map(
        lambda x: truth["samples"][x], truth["locations"], forces, strategy, c.epsilon_rad,
        c.max_measurements, truth=lambda x, f: true_pose(truth, x, f),
        station=station_signature(scenario.station), evaluation_m=truth["evaluation_locations"],
        **options) for strategy in ("active", "linear")}


def pose_map_study(scenario: Scenario, truth: dict,
                   progress: Callable[[str], None] = lambda line: None,
                   study: dict | None = None, replays_too: bool = True,
                   every_prior: bool = False) -> PoseMapStudy:
    """Both strategies on ``truth`` (``ground_truth``), their sigma_bar and true errors
    against J, and (``replays_too``) replays at the unmeasured location with the
    J-measurement maps from both start poses; the J = 0 row of every prior mean; with
    ``every_prior`` also both strategies' learning about every ``pose_map.prior_mean``.
    ``study``: the ``tolerance_study`` for the bounds (default: made here)."""
    c = scenario.pose_map
    forces = force_levels_N(scenario)
    target = scenario.stiffness.target_normal_force_N
    runs, maps, replays, strategies = {}, {}, {}, {}
    if c.amplitude_bounds != "none" and study is None:
        study = tolerance_study(scenario)
    options = learning_options(scenario, truth, study)
    prior_only = prior_only_errors(scenario, truth)
    progress(f"  J = 0, the prior mean alone: true max error "
             f"{ {k: round(v, 4) for k, v in prior_only.items()} } rad")
    learned = learn_both(scenario, truth, study)
    by_prior = {}
    if every_prior:
        for kind in ("zero", "kinematic", "loaded"):
            other = learned if kind == c.prior_mean else learn_both(
                with_overrides(scenario, {"pose_map.prior_mean": kind}), truth, study)
            by_prior[kind] = {name: run.true_max_error_rad for name, run in other.items()}
    for strategy in ("active", "linear"):
        progress(f"{strategy} learning (GP prior mean: {c.prior_mean}) ...")
        run = learned[strategy]
        runs[strategy] = run
        progress(f"  sequence {[round(1e3 * x) for x in run.sequence_m]} mm; sigma_bar "
                 f"{[round(s, 4) for s in run.sigma_bar_rad]} rad; epsilon reached at J = "
                 f"{run.measurements_to_epsilon}")
        progress(f"  on the evaluation set: true max error "
                 f"{[round(e, 4) for e in run.true_max_error_rad]} rad; 2 x predicted latent std "
                 f"{[round(2 * s, 4) for s in run.sigma_bar_evaluation_rad]} rad; coverage "
                 f"at 2 sigma, latent {[round(v, 2) for v in run.coverage_2sigma]}, predictive "
                 f"{[round(v, 2) for v in run.coverage_2sigma_predictive]}")
        J = min(c.replay_measurements, len(run.maps))
        maps[strategy] = gp = run.maps[J - 1]
        if any(abs(x - c.replay_location_m) < 1e-9 for x in run.sequence_m[:J]):
            raise RuntimeError(f"the {strategy} map of J = {J} measured the replay location "
                               f"{c.replay_location_m} m: it must be one never measured")
        at = PoseMapAtLocation(gp, c.replay_location_m, target)
        if replays_too:
            replays[strategy] = by_pose = {pose: _replay_sweep(scenario, at, pose, progress)
                                           for pose in START_POSES}
            ff_by_pose = {pose: _replay_sweep(feedforward_only(scenario), at, pose, progress,
                                              "feed-forward replay")
                          if scenario.replay.tracking_gain_per_s > 0 else by_pose[pose]
                          for pose in START_POSES}
        else:
            replays[strategy] = by_pose = ff_by_pose = {}

        def fastest(sweeps, thesis_limits=False):
            return {pose: fastest_acceptable_speed(results, thesis_limits)
                    for pose, results in sweeps.items()}

        def with_std(sweeps):
            std = float(at.std_grid_rad.max())
            return {pose: [GpReplay(r.summary, std) for r in results]
                    for pose, results in sweeps.items()}

        strategies[strategy] = StrategyResult(
            prior_mean=c.prior_mean,
            sequence_mm=[1e3 * x for x in run.sequence_m],
            sigma_bar_rad=run.sigma_bar_rad,
            measurements_to_epsilon=run.measurements_to_epsilon,
            measurements_to_epsilon_one_location=stopping_measurements(
                run.sigma_bar_rad, c.epsilon_rad, 1, len(truth["locations"])),
            prior_only_max_error_rad=prior_only[c.prior_mean],
            true_max_error_rad=run.true_max_error_rad,
            true_rms_error_rad=run.true_rms_error_rad,
            sigma_bar_evaluation_rad=run.sigma_bar_evaluation_rad,
            within_2sigma=run.within_2sigma,
            true_max_error_at_epsilon_rad=(
                run.true_max_error_rad[run.measurements_to_epsilon - 1]
                if run.measurements_to_epsilon and run.true_max_error_rad else None),
            coverage_2sigma=run.coverage_2sigma,
            coverage_2sigma_predictive=run.coverage_2sigma_predictive,
            stopping_std=run.stopping_std,
            noise_std_rad=run.noise_std_rad,
            trial_offset_std_rad=run.trial_offset_std_rad,
            replay_map_measurements=J,
            replay_location_measured=any(abs(x - c.replay_location_m) < 1e-9
                                         for x in run.sequence_m[:J]),
            start_pose=scenario.replay.start_pose if replays_too else "",
            replays_by_start_pose=with_std(by_pose),
            fastest_acceptable_speed_by_start_pose=fastest(by_pose),
            # The replays judged alike: the tracked sweep under the thesis's chapter-3
            # limits, and the pure feed-forward sweep (tracking gain 0) under ours
            # (``pose_map.shear_limit_N``, ``torque_limit_Nm``) and the thesis's; the
            # feed-forward one under the thesis's limits is the like-for-like comparison
            # with the thesis's 8x.
            tracking_gain_per_s=scenario.replay.tracking_gain_per_s,
            fastest_acceptable_speed_thesis_limits_by_start_pose=fastest(by_pose, True),
            replays_feedforward_only_by_start_pose=with_std(ff_by_pose),
            fastest_acceptable_speed_feedforward_only_by_start_pose=fastest(ff_by_pose),
            fastest_acceptable_speed_thesis_limits_feedforward_only_by_start_pose=
                fastest(ff_by_pose, True),
            velocity_limit_speed=velocity_limit_speed(
                at, SigmoidForceProfile(target, c.measurement_duration_s,
                                        scenario.replay.sigmoid_steepness),
                scenario.station.arm.joint_velocity_limit_rad_per_s),
            kernels=gp.kernels())
    active = strategies["active"].measurements_to_epsilon
    linear = strategies["linear"].measurements_to_epsilon
    active1 = strategies["active"].measurements_to_epsilon_one_location
    linear1 = strategies["linear"].measurements_to_epsilon_one_location
    summary = PoseMapSummary(
        strategies=strategies, replay_location_m=c.replay_location_m,
        replay_start_pose=scenario.replay.start_pose,
        evaluation_locations_mm=[1e3 * x for x in truth["evaluation_locations"]],
        ground_truth_all_succeeded=all(truth["succeeded"]) and all(truth["evaluation_succeeded"]),
        truth=truth.get("truth", TRUTH), stopping_std=c.stopping_std, prior_mean=c.prior_mean,
        min_location_length_scale_m=options["min_location_length_scale_m"],
        measurement_saving_percent=saving_percent(active, linear),
        measurement_saving_percent_one_location=saving_percent(active1, linear1),
        min_measurements_to_stop=c.min_measurements_to_stop,
        prior_only_max_error_by_prior_rad=prior_only,
        per_trial_offset=c.per_trial_offset, amplitude_bounds=c.amplitude_bounds,
        residual_amplitude_bounds_rad=_listed(options.get("residual_amplitude_bounds_rad")),
        trial_offset_bounds_rad=_listed(options.get("trial_offset_bounds_rad")),
        true_max_error_by_prior_rad=by_prior,
        world=world_summary(scenario.station))
    return PoseMapStudy(summary, runs, maps, replays)


def saving_percent(active: int | None, linear: int | None) -> float | None:
    """Active learning's measurement saving against linear positioning (%), None where
    either never reached epsilon."""
    return 100.0 * (linear - active) / linear if active and linear else None


def _listed(bounds):
    return None if bounds is None else [[float(lo), float(hi)] for lo, hi in bounds]


def _replay_sweep(scenario: Scenario, at: PoseMapAtLocation, start_pose: str,
                  progress: Callable[[str], None], label: str = "replay") -> list[ReplayResult]:
    """Replays of the GP map at the replay location at rising speed until one is
    unacceptable, started from ``start_pose`` (tracked as ``replay.tracking_gain_per_s``
    says; ``label`` names them in the progress lines)."""
    c = scenario.pose_map
    scenario = with_overrides(scenario, {"replay.start_pose": start_pose})
    return sweep(scenario, at, c.measurement_duration_s, c.replay_speeds, c.replay_location_m,
                 progress, label=f"{label} at {1e3 * c.replay_location_m:.0f} mm,",
                 limits=(c.shear_limit_N, c.torque_limit_Nm),
                 make_source=GpPoseMapTrajectorySource,
                 target_N=scenario.stiffness.target_normal_force_N)


# --- chapter 5 over worlds ---------------------------------------------------------------
# A drawn world's measurements get a noise and trial-variation seed of their own (the
# scenario's plus WORLD_NOISE_SEED_STEP times the world seed), so that the worlds also differ
# in their noise draws; the zero-tolerance world keeps the scenario's, today's figures.
WORLD_NOISE_SEED_STEP = 100


def world_scenarios(scenario: Scenario) -> list[Scenario]:
    """The campaign's worlds: the zero-tolerance world (``station.world.tolerances: none``)
    and one drawn world (``published``) per ``pose_map.world_seeds``, each with its own
    noise seed (``WORLD_NOISE_SEED_STEP``).  Only the physics reads the world; every prior,
    bound and learner reads the nominal station, the same in all of them."""
    seed = scenario.station.sensor.seed
    out = [with_overrides(scenario, {"station.world.tolerances": "none",
                                     "station.world.seed": 0})]
    for k in scenario.pose_map.world_seeds:
        out.append(with_overrides(scenario, {
            "station.world.tolerances": "published", "station.world.seed": int(k),
            "station.sensor.seed": seed + WORLD_NOISE_SEED_STEP * int(k)}))
    return out


def _ground_truth_tasks(scenario: Scenario) -> list[tuple]:
    locations, evaluation = candidates_m(scenario), evaluation_m(scenario)
    noise_free = truth_scenario(scenario)
    return [(scenario if k < len(locations) else noise_free, x, scenario.station.sensor.seed + k)
            for k, x in enumerate(locations + evaluation)]


def ground_truths(scenarios: list[Scenario], paths: list[Path], backend: Backend = LOCAL,
                  progress: Callable[[str], None] = lambda line: None) -> list[dict]:
    """``cached_ground_truth`` of each scenario (world) into its path, every location of
    the worlds not cached measured together on ``backend`` (one task a location)."""
    out: list[dict | None] = [None] * len(scenarios)
    todo = []
    for k, (scenario, path) in enumerate(zip(scenarios, paths)):
        key = ground_truth_key(scenario)
        if path.is_file():
            with np.load(path, allow_pickle=False) as data:
                if str(data["key"]) == key:
                    progress(f"  ground truth: reusing {path}")
                    out[k] = _unpack_ground_truth(data)
                    continue
        todo.append(k)
    tasks = [(k, task) for k in todo for task in _ground_truth_tasks(scenarios[k])]
    if tasks:
        progress(f"  ground truth: measuring {len(tasks)} locations of {len(todo)} world(s) "
                 f"on {backend.description} ...")
    results = run_tasks(measure_location, [task for _, task in tasks], backend,
                        "ground-truth locations")
    for k in todo:
        mine = [r for (j, _), r in zip(tasks, results) if j == k]
        _write_ground_truth(scenarios[k], paths[k], _assemble_ground_truth(scenarios[k], mine))
        with np.load(paths[k], allow_pickle=False) as data:
            out[k] = _unpack_ground_truth(data)
    return out


def _world_study(scenario: Scenario, truth: dict, study: dict | None, replays_too: bool,
                 every_prior: bool) -> PoseMapStudy:
    """One world's ``pose_map_study`` (a campaign's task), its replays' traces without
    their Diagram, context, station and handles (which do not pickle; the plots read the
    logged signals alone)."""
    result = pose_map_study(scenario, truth, study=study, replays_too=replays_too,
                            every_prior=every_prior)
    for by_pose in result.replays.values():
        for pose, replays in by_pose.items():
            by_pose[pose] = [dataclasses.replace(r, trace=dataclasses.replace(
                r.trace, station=None, context=None, diagram=None, handles=None))
                for r in replays]
    return result


def _mean(rows) -> list[float]:
    """The mean per J of lists of per-J figures (None kept out; J up to the shortest)."""
    n = min(len(r) for r in rows)
    return [float(np.mean([r[j] for r in rows])) for j in range(n)]


def _spread(rows) -> list[list[float]]:
    n = min(len(r) for r in rows)
    return [[float(min(r[j] for r in rows)), float(max(r[j] for r in rows))] for j in range(n)]


@dataclass(frozen=True)
class CampaignStrategy(Result):
    """One strategy over the campaign's worlds (the zero-tolerance world first): per J the
    mean over worlds of the true max error ``true_max_error_rad`` (rad, beside its
    ``true_max_error_spread_rad`` [min, max] and ``true_max_error_by_world_rad``) and of the
    2-sigma coverage of the latent (``coverage_2sigma``) and predictive
    (``coverage_2sigma_predictive``) std, by world too; ``prior_only_max_error_rad`` the
    J = 0 row per world (rad); ``measurements_to_epsilon_by_world`` and
    ``sequence_mm_by_world``; ``stopping_std``."""

    true_max_error_rad: list[float]
    true_max_error_spread_rad: list[list[float]]
    true_max_error_by_world_rad: list[list[float]]
    prior_only_max_error_rad: list[float]
    coverage_2sigma: list[float]
    coverage_2sigma_predictive: list[float]
    coverage_2sigma_by_world: list[list[float]]
    coverage_2sigma_predictive_by_world: list[list[float]]
    measurements_to_epsilon_by_world: list[int | None]
    sequence_mm_by_world: list[list[float]]
    stopping_std: str


@dataclass(frozen=True)
class PoseMapCampaign(Result):
    """Chapter 5 over worlds (``pose_map_summary.json`` of ``drake-clamp pose-map``):
    ``worlds`` (``world_summary`` each, the zero-tolerance world first), ``by_world`` each
    world's ``PoseMapSummary``, ``strategies`` (``CampaignStrategy``), the saving of active
    learning against linear positioning per world ``saving_by_world`` (%, None where one
    never reached epsilon) under the rule that the ``min_measurements_to_stop``-th
    measurement is the first that may stop, its ``saving_mean`` (over the worlds where it
    is defined) and ``saving_spread`` [min, max], the same if the first measurement may
    stop (``saving_one_location_*``); ``prior_only_max_error_by_prior_rad`` the J = 0 row of
    every prior per world; ``true_max_error_by_prior_rad`` per prior and strategy the true
    max error per J averaged over worlds; ``tolerance_study`` (``chapter5.tolerance_study``)
    and the bounds it gave; ``commands.pose_map`` adds ``wall_time_s`` (s) and ``backend``."""

    worlds: list[dict]
    world_seeds: list[int]
    strategies: dict[str, CampaignStrategy]
    saving_by_world: list[float | None]
    saving_mean: float | None
    saving_spread: list[float] | None
    saving_one_location_by_world: list[float | None]
    saving_one_location_mean: float | None
    min_measurements_to_stop: int
    prior_only_max_error_by_prior_rad: dict[str, list[float]]
    true_max_error_by_prior_rad: dict[str, dict[str, list[float]]]
    tolerance_study: dict | None
    replay_location_m: float
    by_world: list[PoseMapSummary]
    wall_time_s: float | None = None
    backend: str | None = None

    @property
    def zero_world(self) -> PoseMapSummary:
        return self.by_world[0]

    def as_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["strategies"] = {name: s.as_dict() for name, s in self.strategies.items()}
        out["by_world"] = [w.as_dict() for w in self.by_world]
        for name in ("wall_time_s", "backend"):
            if out[name] is None:
                del out[name]
        return out


def _defined_mean(values) -> tuple[float | None, list[float] | None]:
    defined = [v for v in values if v is not None]
    if not defined:
        return None, None
    return float(np.mean(defined)), [float(min(defined)), float(max(defined))]


def pose_map_campaign(scenario: Scenario, truths: list[dict], backend: Backend = LOCAL,
                      progress: Callable[[str], None] = lambda line: None
                      ) -> tuple[PoseMapCampaign, list[PoseMapStudy]]:
    """Chapter 5 in every world of ``world_scenarios`` on its ground truth of ``truths``
    (``ground_truths``), one world a task on ``backend``: both strategies, the J = 0 row,
    every prior's learning, and the replays (in every world, or in the zero-tolerance one
    alone: ``pose_map.replay_worlds``).  Returns the campaign and each world's study."""
    scenarios = world_scenarios(scenario)
    study = tolerance_study(scenario) if scenario.pose_map.amplitude_bounds != "none" else None
    if study:
        progress(f"  tolerance study ({len(study['worlds'])} reserved worlds): prior error up to "
                 f"{[round(e, 4) for e in study['prior_error_rad']]} rad, per-trial offset up to "
                 f"{[round(e, 4) for e in study['trial_offset_rad']]} rad")
    all_replays = scenario.pose_map.replay_worlds == "all"
    compare = scenario.pose_map.compare_priors
    studies = run_tasks(_world_study, [(s, t, study, all_replays or k == 0, compare)
                                       for k, (s, t) in enumerate(zip(scenarios, truths))],
                        backend, "chapter-5 worlds")
    summaries = [st.summary for st in studies]
    for summary in summaries:
        w = summary.world
        progress(f"  world {w['tolerances']} seed {w['seed']}: J = 0 (prior alone) "
                 f"{summary.strategies['active'].prior_only_max_error_rad:.4f} rad; to epsilon "
                 f"active {summary.strategies['active'].measurements_to_epsilon}, linear "
                 f"{summary.strategies['linear'].measurements_to_epsilon}; saving "
                 f"{summary.measurement_saving_percent}")
    strategies = {}
    for name in ("active", "linear"):
        runs = [s.strategies[name] for s in summaries]
        strategies[name] = CampaignStrategy(
            true_max_error_rad=_mean([r.true_max_error_rad for r in runs]),
            true_max_error_spread_rad=_spread([r.true_max_error_rad for r in runs]),
            true_max_error_by_world_rad=[r.true_max_error_rad for r in runs],
            prior_only_max_error_rad=[r.prior_only_max_error_rad for r in runs],
            coverage_2sigma=_mean([r.coverage_2sigma for r in runs]),
            coverage_2sigma_predictive=_mean([r.coverage_2sigma_predictive for r in runs]),
            coverage_2sigma_by_world=[r.coverage_2sigma for r in runs],
            coverage_2sigma_predictive_by_world=[r.coverage_2sigma_predictive for r in runs],
            measurements_to_epsilon_by_world=[r.measurements_to_epsilon for r in runs],
            sequence_mm_by_world=[r.sequence_mm for r in runs],
            stopping_std=runs[0].stopping_std)
    saving = [s.measurement_saving_percent for s in summaries]
    saving1 = [s.measurement_saving_percent_one_location for s in summaries]
    mean, spread = _defined_mean(saving)
    by_prior = {}
    for kind in summaries[0].true_max_error_by_prior_rad:
        by_prior[kind] = {name: _mean([s.true_max_error_by_prior_rad[kind][name]
                                       for s in summaries]) for name in ("active", "linear")}
    campaign = PoseMapCampaign(
        worlds=[s.world for s in summaries], world_seeds=list(scenario.pose_map.world_seeds),
        strategies=strategies, saving_by_world=saving, saving_mean=mean, saving_spread=spread,
        saving_one_location_by_world=saving1, saving_one_location_mean=_defined_mean(saving1)[0],
        min_measurements_to_stop=scenario.pose_map.min_measurements_to_stop,
        prior_only_max_error_by_prior_rad={
            kind: [s.prior_only_max_error_by_prior_rad[kind] for s in summaries]
            for kind in PRIOR_ONLY_KINDS},
        true_max_error_by_prior_rad=by_prior, tolerance_study=study,
        replay_location_m=scenario.pose_map.replay_location_m, by_world=summaries)
    return campaign, studies
