"""The thesis's chapter-5 pipeline over the panel's two dimensions (issue 31 item 2;
docs/panel_map.md): measurements at the 25 candidate locations of the shared work region,
a GP pose map over (F_z, x, y) for six joints (``learning.panel_map``), and where to measure
next by Algorithm 4, a raster (the 2-D linear positioning) and random locations
(``learning.active.learn_panel_map``).

* **A measurement** at (x, y): the slow spatial clamp there (``spatial_learn``, Algorithm 3
  on six joints in 0.5 N steps), its settled accepted poses.  Each location gets its own
  sensor-noise seed (the scenario's ``station.sensor.seed`` plus the noise seed times 1000
  plus the location's index), as each clamping is its own.
* **The truth** at (x, y): the same clamp without sensor noise (the F/T sensor's accuracy
  and resolution terms 0, ``truth_scenario``): the station's own settled pose at each force
  on the controller's path.  Why the clamp's pose and not the true world's statics: with six
  joints and five controlled channels (T_z is free) the pose that gives a wrench is a
  one-parameter family, and the map learns the one the clamp reaches; the noise-free clamp
  is that pose without the sensor's noise.  The true error of every map, of every strategy
  and every J, is scored at all 25 candidates against it: one fixed yardstick (the measured
  candidates included, where a map is scored on a noisy measurement's location against the
  noise-free pose).
* **The deadband**: the run has the scenario's ``station.arm.min_joint_move_rad`` (on by
  default, the MICO's 0.005 rad): the spatial clamp streams its moves as joint velocities
  (``spatial_clamp.interface: velocity``), which the minimum move does not hold, and the
  report says which deadband the run had.
* **Worlds**: the physics runs on the scenario's world (``station.world``; on the spatial
  station ``draw_spatial_world`` draws the panel and the six joints), the prior and the
  GP's bounds on the nominal model; ``panel_map.world_seeds`` repeats the study on drawn
  worlds, each with its own truth.

Measurements and truths are cached in an npz per noise seed (``cached_measurements``),
keyed by everything they depend on.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np

from drake_clamp.experiments.spatial_learn import run_spatial_learn
from drake_clamp.scenario import Scenario, with_overrides


def candidates_m(scenario: Scenario) -> list[list[float]]:
    """The candidate grid [[x, y], ...] (m), x-major: x = candidate_x_m[0] first, y rising."""
    c = scenario.panel_map
    return [[float(x), float(y)] for x in c.candidate_x_m for y in c.candidate_y_m]


def truth_scenario(scenario: Scenario) -> Scenario:
    """The truth runs' scenario: the F/T sensor without noise (see the module)."""
    return with_overrides(scenario, {"station.sensor.accuracy_95_fraction": [0.0, 0.0, 0.0],
                                     "station.sensor.resolution": [0.0, 0.0, 0.0]},
                          where="in the truth runs, with")


def measure(scenario: Scenario, location_m, seed: int, learn=run_spatial_learn) -> dict:
    """The slow spatial clamp at ``location_m`` [x, y] with sensor seed ``seed``: its settled
    accepted poses (``force_N`` (n,), ``theta_rad`` (n, 6)), whether it succeeded and its
    simulated ``duration_s`` (the summary's).  ``learn(scenario) -> (InteractionLog,
    summary)``: the learning run (default ``run_spatial_learn``, the welded seat; the drill's
    map, ``drill_through.run_foot_learn``, under the foot)."""
    x, y = (float(v) for v in location_m)
    config = with_overrides(scenario, {"station.spatial.location_x_m": x,
                                       "station.spatial.location_y_m": y,
                                       "station.sensor.seed": int(seed)},
                            where="measuring a panel location, with")
    log, summary = learn(config)
    keep = log.settled_poses
    return {"location_m": [x, y], "force_N": log.column("F_z_N")[keep],
            "theta_rad": log.theta[keep], "succeeded": summary.succeeded,
            "failure_reason": summary.failure_reason, "wall_s": summary.wall_s,
            "duration_s": summary.duration_s}


def measurements_key(scenario: Scenario, noise_seed: int) -> str:
    """What one seed's measurements and truths depend on (JSON)."""
    s = scenario.station
    return json.dumps({"arm": vars(s.arm), "sensor": vars(s.sensor), "panel": vars(s.spatial.panel),
                       "world": vars(s.world),
                       "spatial": {k: v for k, v in vars(s.spatial).items()
                                   if k not in ("location_x_m", "location_y_m", "panel")},
                       "clamp": vars(scenario.spatial_clamp), "safety": vars(scenario.safety),
                       "increment_N": scenario.pose_map.normal_force_increment_N,
                       "candidates_m": candidates_m(scenario), "noise_seed": int(noise_seed)},
                      sort_keys=True, default=str)


def location_seed(scenario: Scenario, noise_seed: int, index: int) -> int:
    """The sensor seed of candidate ``index`` in noise seed ``noise_seed`` (see the module)."""
    return int(scenario.station.sensor.seed) + 1000 * int(noise_seed) + int(index)


def cached_measurements(scenario: Scenario, noise_seed: int, path: Path,
                        progress: Callable[[str], None] = lambda line: None,
                        truth: dict | None = None) -> dict:
    """Every candidate measured (noisy) and its truth (noise-free; ``truth``: reuse one
    already made, the truth does not depend on the noise seed), read from ``path`` (npz) if
    it holds them for the same ``measurements_key``, else run (a location at a time, saved
    after each so that an interrupted run resumes) and written there.  Returns
    ``{"measured": {i: (F, theta)}, "truth": {i: (F, theta)}, "succeeded": [...],
    "truth_succeeded": [...]}`` keyed by candidate index."""
    key = measurements_key(scenario, noise_seed)
    stored = {}
    if path.is_file():
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) == key:
                stored = {name: np.array(data[name]) for name in data.files}
    candidates = candidates_m(scenario)
    clean = truth_scenario(scenario)
    for i, location in enumerate(candidates):
        for prefix, config, seed in (("measured", scenario, location_seed(scenario, noise_seed, i)),
                                     ("truth", clean, 0)):
            if f"{prefix}_force_{i}" in stored:
                continue
            if prefix == "truth" and truth is not None:
                stored[f"truth_force_{i}"], stored[f"truth_theta_{i}"] = truth["truth"][i]
                stored[f"truth_ok_{i}"] = np.array(truth["truth_succeeded"][i])
                continue
            r = measure(config, location, seed)
            stored[f"{prefix}_force_{i}"], stored[f"{prefix}_theta_{i}"] = r["force_N"], r["theta_rad"]
            stored[f"{prefix}_ok_{i}"] = np.array(r["succeeded"])
            progress(f"  ({1e3 * location[0]:.0f}, {1e3 * location[1]:.0f}) mm, {prefix}: "
                     f"{'ok' if r['succeeded'] else 'FAILED: ' + r['failure_reason']}, "
                     f"{len(r['force_N'])} poses, {r['wall_s']:.0f} s")
            stored["key"] = np.array(key)
            np.savez(path, **stored)
    n = len(candidates)
    return {"measured": {i: (stored[f"measured_force_{i}"], stored[f"measured_theta_{i}"])
                         for i in range(n)},
            "truth": {i: (stored[f"truth_force_{i}"], stored[f"truth_theta_{i}"]) for i in range(n)},
            "succeeded": [bool(stored[f"measured_ok_{i}"]) for i in range(n)],
            "truth_succeeded": [bool(stored[f"truth_ok_{i}"]) for i in range(n)]}


# ---- the prior mean: the nominal plate through the nominal arm ------------------------------

def panel_compliances(panel, locations_m) -> np.ndarray:
    """The nominal lattice panel's 6 x 6 compliance at each location (n, 6, 6): at its
    surface point facing the tool (the mid-surface point moved t/2 along the normal), as
    [dp; dphi] (m, rad) per [F; T] (N, N m) on that point, in P.  One plant and one
    stiffness for all (``station.panel.panel_statics``)."""
    from drake_clamp.station.panel import panel_statics
    from drake_clamp.station.statics import point_compliance

    plant, context, lattice, K = panel_statics(panel)
    r = np.array([0.0, 0.0, panel.thickness_m / 2])  # mid-surface Q to the surface point C
    cross = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    # [F; T_C] -> [F; T_Q] (T_Q = T_C + r x F); by duality [dp_C; dphi] = S^T [dp_Q; dphi].
    S = np.block([[np.eye(3), np.zeros((3, 3))], [cross, np.eye(3)]])
    order = [3, 4, 5, 0, 1, 2]  # [rotation; translation] -> [translation; rotation]
    out = []
    for x, y in np.atleast_2d(locations_m):
        body, p_BQ = lattice.locate(float(x), float(y))
        C = point_compliance(plant, context, body.body_frame(), p_BQ, K)[np.ix_(order, order)]
        out.append(S.T @ C @ S)
    return np.array(out)


def pose_sensitivity(station, compliances_P) -> tuple[np.ndarray, np.ndarray]:
    """The seated pose theta_0 (6,) rad and, per compliance (n, 6, 6) in P, the change of
    the joint sensor's reading per unit wrench [F; T] (N, N m, in T) that the tool applies
    (n, 6, 6; rad/N, rad/(N m)), all from the nominal model: the tool's frame follows the
    panel's contact point (a displacement C_T W in T), so the link angles change by
    J^-1 C_T W (the six joints span the tool's six motions); on a motor-side sensor
    (``station.arm.joint_sensor``) the servos' own deflection K_q^-1 J^T W is added."""
    from drake_clamp.station import arm6
    from drake_clamp.station.spatial_station import seat_pose, spatial_joint_stiffness
    from drake_clamp.station.workpieces import R_WP

    q0, _ = seat_pose(station)
    J = arm6.jacobian(q0)
    R_WT = arm6.forward_kinematics(q0)[:3, :3]  # the base is only translated
    rotate = np.kron(np.eye(2), R_WT.T @ R_WP.matrix())
    servo = (J.T / spatial_joint_stiffness(station)[:, None]
             if station.arm.joint_sensor == "motor" else np.zeros((6, 6)))
    M = [np.linalg.solve(J, rotate @ C_P @ rotate.T) + servo for C_P in compliances_P]
    return np.asarray(q0, dtype=float), np.array(M)


NORMAL = 2  # F_z's column in the wrench [F_x, F_y, F_z, T_x, T_y, T_z]
AMPLITUDE_FLOOR_RAD = 1e-5  # every amplitude's lower bound: a few encoder counts (2 urad each)
TARE_SIGMAS = 3.0  # the tare's error bound, in the sensor's noise std


def prior_grid(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The prior mean's grid (x (nx,), y (ny,)) m: every ``panel_map.prior_grid_step_m``
    over the candidates' span."""
    c = scenario.panel_map

    def grid(values):
        lo, hi = min(values), max(values)
        return np.linspace(lo, hi, int(round((hi - lo) / c.prior_grid_step_m)) + 1)

    return grid(c.candidate_x_m), grid(c.candidate_y_m)


def nominal_sensitivity(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """``pose_sensitivity`` of the nominal station over ``prior_grid`` ((6,), (nx, ny, 6, 6))."""
    xs, ys = prior_grid(scenario)
    points = [[x, y] for x in xs for y in ys]
    q0, M = pose_sensitivity(scenario.station,
                             panel_compliances(scenario.station.spatial.panel, points))
    return q0, M.reshape(len(xs), len(ys), 6, 6)


def gp_bounds(scenario: Scenario, sensitivity) -> dict:
    """The amplitude bounds (rad, per joint) of ``PanelGpMap.fit``, from the nominal model
    alone (``sensitivity``: ``nominal_sensitivity``):

    * the residual about the plate prior: at most the pose change the prior predicts at the
      target plus the margin, max over the grid of |F g_j|: a model whose error were larger
      than the effect it models would be no model (the plate's point stiffness is within 2-4%
      of a Morley FEM, docs/spatial.md);
    * the per-trial offset: what the F/T sensor's tare leaves, taken once per clamping on a
      noisy reading (``station.sensor.resolution`` the noise std per channel, six channels by
      ``spatial_station.per_channel``): the controller zeroes the measured shear and torques,
      so the true wrench is off by the tare's error, and the pose by M delta;
      ``TARE_SIGMAS`` of it, max over the grid;
    * lower bounds ``AMPLITUDE_FLOOR_RAD``."""
    from drake_clamp.station.spatial_station import per_channel

    _, M = sensitivity
    force = scenario.spatial_clamp.target_normal_force_N + scenario.spatial_clamp.final_margin_N
    residual = np.max(np.abs(force * M[..., NORMAL]), axis=(0, 1))
    sigma = per_channel(scenario.station.sensor.resolution)
    tare = TARE_SIGMAS * np.max(np.sqrt(np.sum((M * sigma) ** 2, axis=-1)), axis=(0, 1))
    return {"residual_amplitude_bounds_rad": [(AMPLITUDE_FLOOR_RAD, max(h, AMPLITUDE_FLOOR_RAD))
                                              for h in residual],
            "trial_offset_bounds_rad": [(AMPLITUDE_FLOOR_RAD, max(h, AMPLITUDE_FLOOR_RAD))
                                        for h in tare]}


def plate_prior_mean(scenario: Scenario, sensitivity=None):
    """The prior mean ``learning.panel_map.PanelPriorMean`` of the nominal station
    (``scenario.station``: its panel, its arm): theta_0 + F_z g(x, y) with g the F_z column
    of ``nominal_sensitivity`` (given, or worked out), tabulated over ``prior_grid``.  Reads
    only the nominal model."""
    from drake_clamp.learning.panel_map import PanelPriorMean

    q0, M = sensitivity if sensitivity is not None else nominal_sensitivity(scenario)
    xs, ys = prior_grid(scenario)
    return PanelPriorMean(q0, xs, ys, M[..., NORMAL], kind="plate")


# ---- the study: three strategies over the candidates ---------------------------------------

def thin_poses(force_N, theta_rad, step_N: float) -> tuple[np.ndarray, np.ndarray]:
    """The poses nearest every ``step_N`` of F_z from 0 to the largest (each pose once)."""
    F = np.asarray(force_N, dtype=float)
    levels = np.arange(0.0, F.max() + step_N / 2, step_N)
    keep = sorted({int(np.argmin(np.abs(F - level))) for level in levels})
    return F[keep], np.asarray(theta_rad)[keep]


def true_pose(samples, forces_N) -> np.ndarray:
    """The truth's angles (len(forces), 6) interpolated in F_z from its poses ``samples``
    (F (n,), theta (n, 6))."""
    F, theta = samples
    order = np.argsort(F)
    return np.column_stack([np.interp(forces_N, F[order], theta[order, j])
                            for j in range(theta.shape[1])])


def saving_percent(active: int | None, raster: int | None) -> float | None:
    """100 (raster - active) / raster (None if either never reached epsilon)."""
    if active is None or raster is None:
        return None
    return 100.0 * (raster - active) / raster


def prior_means(scenario: Scenario, sensitivity) -> dict:
    """The prior means of ``PANEL_PRIOR_MEANS`` from the nominal model: ``plate``
    (``plate_prior_mean``), ``kinematic`` (the seated pose theta_0 at every force: g = 0) and
    ``zero`` (None: the zero-mean GP)."""
    from drake_clamp.learning.panel_map import PanelPriorMean

    plate = plate_prior_mean(scenario, sensitivity)
    kinematic = PanelPriorMean(plate.theta0_rad, plate.x_m, plate.y_m,
                               np.zeros_like(plate.g_rad_per_N), kind="kinematic")
    return {"plate": plate, "kinematic": kinematic, "zero": None}


def true_epsilon_measurements(true_max_error_rad, epsilon_rad: float) -> int | None:
    """The least J from which the map's true max error stays within ``epsilon_rad`` for
    every later J of the run (None: not within the run): what the stopping rule should find,
    judged on the truth instead of the map's own sigma_bar."""
    errors = list(true_max_error_rad)
    for J in range(1, len(errors) + 1):
        if all(e <= epsilon_rad for e in errors[J - 1:]):
            return J
    return None


def study(scenario: Scenario, data: dict, sensitivity,
          progress: Callable[[str], None] = lambda line: None) -> dict:
    """The three strategies about the plate prior (``strategies``) and, with
    ``panel_map.compare_priors``, about the kinematic and the zero prior (``by_prior``:
    each strategy's ``measurements_to_epsilon``, ``true_max_error_all_rad`` and coverage per
    J, and the saving).  The bounds (``gp_bounds``) hold for every prior, except that the
    zero prior's residual (the angles themselves, centred) is left free."""
    priors = prior_means(scenario, sensitivity)
    bounds = gp_bounds(scenario, sensitivity)
    progress("  prior mean: plate")
    out = strategies(scenario, data, priors["plate"], bounds, progress)
    if scenario.panel_map.compare_priors:
        out["by_prior"] = {}
        for name in ("kinematic", "zero"):
            progress(f"  prior mean: {name}")
            b = bounds if name != "zero" else {k: v for k, v in bounds.items()
                                               if k != "residual_amplitude_bounds_rad"}
            r = strategies(scenario, data, priors[name], b, progress, search=False)
            out["by_prior"][name] = {
                "prior_only_max_error_rad": r["prior_only_max_error_rad"],
                "saving_vs_raster": r["saving_vs_raster"],
                "saving_vs_raster_true": r["saving_vs_raster_true"],
                "saving_vs_random": r["saving_vs_random"],
                **{s: {k: r[s][k] for k in ("measured_m", "measurements_to_epsilon",
                                            "measurements_to_true_epsilon",
                                            "measurements_to_epsilon_by_epsilon",
                                            "true_max_error_all_rad", "true_max_error_rad",
                                            "coverage_2sigma", "coverage_2sigma_latent",
                                            "sigma_bar_rad")}
                   for s in ("active", "raster", "random")}}
    return out


def map_fitter(scenario: Scenario, prior, bounds: dict):
    """``fit(F, XY, theta, groups) -> PanelGpMap`` about ``prior`` (a ``PanelPriorMean`` or
    None) with ``bounds`` (``gp_bounds``), the scenario's ``panel_map`` length-scale floor
    and restarts: the one fit of the study and of the drill's map (each measurement its own
    trial, ``groups``)."""
    from drake_clamp.learning.panel_map import PanelGpMap

    c = scenario.panel_map

    def fit(F, XY, theta, groups):
        return PanelGpMap.fit(F, XY, theta, prior_mean=prior, groups=groups,
                              min_location_length_scale_m=c.location_length_scale_floor_m,
                              restarts=c.restarts, **bounds)

    return fit


def fit_measurements(measurements, fit, step_N: float):
    """The map ``fit`` (``map_fitter``) makes of ``measurements`` (``measure``'s dicts), each
    thinned to every ``step_N`` of F_z (``thin_poses``) and its own trial."""
    F, XY, theta, groups = [], [], [], []
    for k, m in enumerate(measurements):
        f, th = thin_poses(m["force_N"], m["theta_rad"], step_N)
        F.append(f)
        XY.append(np.tile(m["location_m"], (len(f), 1)))
        theta.append(th)
        groups.append(np.full(len(f), k))
    return fit(np.concatenate(F), np.vstack(XY), np.vstack(theta), np.concatenate(groups))


def strategies(scenario: Scenario, data: dict, prior, bounds: dict,
               progress: Callable[[str], None] = lambda line: None,
               search: bool = True) -> dict:
    """Active learning, the raster and random locations on one seed's ``data``
    (``cached_measurements``) about ``prior`` (a ``PanelPriorMean`` or None) with ``bounds``
    (``gp_bounds``), every map scored at every candidate against the noise-free truth; with
    ``search``, the continuous search over the region on active learning's first maps."""
    from drake_clamp.learning.active import (force_levels_N, learn_panel_map, search_region,
                                             stopping_measurements)

    c = scenario.panel_map
    candidates = candidates_m(scenario)
    index = {tuple(xy): i for i, xy in enumerate(candidates)}
    forces = force_levels_N(scenario.spatial_clamp.target_normal_force_N,
                            scenario.pose_map.normal_force_increment_N)

    def measure(xy):
        return thin_poses(*data["measured"][index[tuple(xy)]], c.fit_force_step_N)

    def truth(xy, F):
        return true_pose(data["truth"][index[tuple(xy)]], F)

    fit = map_fitter(scenario, prior, bounds)
    prior_errors = np.vstack([np.abs((prior.at(forces, xy) if prior is not None else 0.0)
                                     - truth(xy, forces)) for xy in candidates])
    out = {"candidates_m": candidates, "force_levels_N": forces.tolist(),
           "epsilon_rad": c.epsilon_rad,
           "prior_only_max_error_rad": np.max(prior_errors, axis=0).tolist(),
           "measured_all_succeeded": bool(all(data["succeeded"])),
           "truth_all_succeeded": bool(all(data["truth_succeeded"])),
           "bounds_rad": {k: [list(map(float, b)) for b in v] for k, v in bounds.items()}}
    runs = {}
    for strategy in ("active", "raster", "random"):
        progress(f"  {strategy}: learning over {len(candidates)} candidates ...")
        run = learn_panel_map(measure, candidates, forces, strategy, c.epsilon_rad,
                              c.max_measurements, fit, truth, candidates, seed=c.random_seed,
                              min_measurements_to_stop=scenario.pose_map.min_measurements_to_stop,
                              keep_maps=search and strategy == "active")
        runs[strategy] = run
        out[strategy] = {
            "measured_m": run.measured_m, "measurements_to_epsilon": run.measurements_to_epsilon,
            "sigma_bar_rad": run.sigma_bar_rad, "true_max_error_rad": run.true_max_error_rad,
            "true_max_error_all_rad": run.true_max_error_all_rad,
            "coverage_2sigma": run.coverage_2sigma_predictive,
            "coverage_2sigma_latent": run.coverage_2sigma,
            "noise_std_rad": run.noise_std_rad, "trial_offset_std_rad": run.trial_offset_std_rad,
            "measurements_to_true_epsilon": true_epsilon_measurements(
                run.true_max_error_all_rad, c.epsilon_rad),
            "measurements_to_epsilon_by_epsilon": {
                f"{e:g}": stopping_measurements(run.sigma_bar_rad, e,
                                                scenario.pose_map.min_measurements_to_stop,
                                                len(candidates))
                for e in (c.epsilon_rad, 1e-3, 5e-4, 2e-4)}}
        progress(f"  {strategy}: epsilon at J = {run.measurements_to_epsilon}; true max error "
                 f"{1e3 * run.true_max_error_all_rad[0]:.3f} mrad at J = 1, "
                 f"{1e3 * run.true_max_error_all_rad[-1]:.3f} at J = {len(run.measured_m)}")
    out["saving_vs_raster"] = saving_percent(out["active"]["measurements_to_epsilon"],
                                             out["raster"]["measurements_to_epsilon"])
    out["saving_vs_raster_true"] = saving_percent(out["active"]["measurements_to_true_epsilon"],
                                                  out["raster"]["measurements_to_true_epsilon"])
    out["saving_vs_random"] = saving_percent(out["active"]["measurements_to_epsilon"],
                                             out["random"]["measurements_to_epsilon"])
    out["saving_vs_raster_by_epsilon"] = {
        e: saving_percent(out["active"]["measurements_to_epsilon_by_epsilon"][e],
                          out["raster"]["measurements_to_epsilon_by_epsilon"][e])
        for e in out["active"]["measurements_to_epsilon_by_epsilon"]}
    stop = runs["active"].measurements_to_epsilon or len(runs["active"].measured_m)
    if search:  # active learning's map where it stopped, for the replays (not JSON)
        out["active_map_at_stop"] = (runs["active"].maps[stop - 1], runs["active"].measured_m[:stop])
    if not search:
        return out
    # The continuous search over the region (thesis 6.2), on active learning's maps.
    xs, ys = (min(c.candidate_x_m), max(c.candidate_x_m)), (min(c.candidate_y_m),
                                                             max(c.candidate_y_m))
    search = []
    for J, gp in enumerate(runs["active"].maps[:3], start=1):
        chosen, sigma = search_region(gp, xs, ys, forces)
        search.append({"J": J, "next_location_m": chosen, "sigma_bar_rad": sigma,
                       "grid_choice_m": runs["active"].measured_m[J]
                       if J < len(runs["active"].measured_m) else None})
    out["continuous_search"] = search
    return out


# ---- replays at locations never measured ---------------------------------------------------

def setpoint_lead(station) -> np.ndarray:
    """How far the servos' set-point leads the joint sensor's reading per newton of F_z
    (rad/N, six joints), from the nominal model: the joints' deflection K_q^-1 J^T e_z at
    the seat (the nominal joint stiffnesses and Jacobian, the wrench the tool applies along
    z_T, as ``pose_sensitivity``'s servo term) on a link-side sensor, which reads the angles
    after that deflection; 0 on a motor-side one, which reads the set-point's side.  On the
    panel (3-26 N/mm against the arm's 5-6 N/mm) a map of sensed angles commanded as
    set-points would leave the contact short by the arm's own share of the deflection."""
    from drake_clamp.station import arm6
    from drake_clamp.station.spatial_station import seat_pose, spatial_joint_stiffness

    if station.arm.joint_sensor == "motor":
        return np.zeros(6)
    q0, _ = seat_pose(station)
    return (arm6.jacobian(q0).T / spatial_joint_stiffness(station)[:, None])[:, NORMAL]


def command_stiffness(station, location_m) -> np.ndarray:
    """K (6 x 6: dW per joint command change, N/rad and N m/rad, rows [F; T] in T) at
    ``location_m`` [x, y] from the nominal model alone: the inverse of the command's
    compliance, the panel's through J^-1 plus the servos' K_q^-1 J^T (``pose_sensitivity``
    as on a motor-side sensor, which reads the command's side).  What the drill's admittance
    holds through after a map's clamp, which learns no K."""
    motor = with_overrides(station, {"arm.joint_sensor": "motor"})
    _, M = pose_sensitivity(motor, panel_compliances(station.spatial.panel, [location_m]))
    return np.linalg.inv(M[0])


def map_at_location(gp, location_m, max_force_N: float, points: int = 201):
    """The panel map at one [x, y] in the form ``PoseMapTrajectorySource`` reads (a
    ``ForceGridMap``): its mean on a dense force grid over [0, ``max_force_N``]."""
    from drake_clamp.learning.force_grid import ForceGridMap

    grid = np.linspace(0.0, max_force_N, points)
    return ForceGridMap(grid, gp.predict(grid, location_m)[0])


def replay_at(scenario: Scenario, gp, location_m, speed: float, tracked: bool) -> dict:
    """One replay of the map ``gp`` at ``location_m`` [x, y] on the spatial station's
    velocity interface (the planar replay's source, ``PoseMapTrajectorySource``, on six
    joints): the sigmoid to ``spatial_clamp``'s target over ``pose_map.measurement_duration_s
    / speed``, from the seat (``replay.start_pose: kinematic``), tracked on the joint sensor
    at ``replay.tracking_gain_per_s`` or (``tracked`` False) pure feed-forward, the
    set-point led by ``setpoint_lead`` (the joints' deflection, from the nominal model) in
    both.  Judged from ``replay.start_s`` on: |F_x|, |F_y| within ``pose_map.shear_limit_N``, |T_x|, |T_y| within
    ``pose_map.torque_limit_Nm`` (the chapter-5 replay limits; the thesis's chapter-3 ones,
    ``replay.thesis_*``, beside them), F_z over the last second within
    ``replay.final_force_tolerance`` of the target, and no safety stop."""
    from drake_clamp.experiments.runner import run_station
    from drake_clamp.learning.profile import SigmoidForceProfile
    from drake_clamp.systems.pose_map_source import add_pose_map_source

    r, c = scenario.replay, scenario.spatial_clamp
    x, y = (float(v) for v in location_m)
    station = with_overrides(scenario, {"station.spatial.location_x_m": x,
                                        "station.spatial.location_y_m": y},
                             where="at the replay's location").station
    target = c.target_normal_force_N
    profile = SigmoidForceProfile(target, scenario.pose_map.measurement_duration_s / speed,
                                  r.sigmoid_steepness)
    at = map_at_location(gp, [x, y], target + c.final_margin_N)
    lead = setpoint_lead(scenario.station)  # the nominal model's, not the world's

    def add_commander(builder, plant_station):
        return add_pose_map_source(builder, plant_station, at, profile, r.start_s, 0.0,
                                   connect_to_map=False,
                                   tracking_gain_per_s=r.tracking_gain_per_s if tracked else 0.0,
                                   setpoint_lead_rad_per_N=lead)

    trace = run_station(station, add_commander, r.start_s + profile.duration_s + r.hold_s,
                        interface="velocity", safety=scenario.safety)
    wrench = trace["wrench_measured"]
    after = wrench[trace.time_s >= r.start_s]
    settled = wrench[trace.time_s >= trace.time_s[-1] - 1.0]
    shear = float(np.max(np.abs(after[:, :2])))
    torque = float(np.max(np.abs(after[:, 3:5])))
    fraction = float(np.mean(settled[:, 2]) / target)
    force_ok = bool(abs(fraction - 1) <= r.final_force_tolerance)

    def ok(shear_limit, torque_limit):
        return bool(shear <= shear_limit and torque <= torque_limit and force_ok
                    and not trace.stopped_on_safety)

    return {"speed": float(speed), "tracked": bool(tracked), "duration_s": profile.duration_s,
            "max_abs_shear_N": shear, "max_abs_torque_Nm": torque,
            "final_normal_force_fraction": fraction, "stopped_on_safety": trace.stopped_on_safety,
            "safety_channel": trace.safety_channel,
            "acceptable": ok(scenario.pose_map.shear_limit_N, scenario.pose_map.torque_limit_Nm),
            "acceptable_thesis_limits": ok(r.thesis_shear_limit_N, r.thesis_torque_limit_Nm),
            "wall_s": trace.wall_s}


def replays(scenario: Scenario, gp, locations_m, speeds, measured_m,
            progress: Callable[[str], None] = lambda line: None) -> list[dict]:
    """Tracked and feed-forward replays of ``gp`` at each of ``locations_m`` (none of them in
    ``measured_m``), at rising ``speeds`` until one is unacceptable; per location its
    ``fastest_acceptable_speed`` (None: none) for each, under the chapter-5 limits and the
    thesis's."""
    out = []
    for xy in locations_m:
        if any(np.allclose(xy, m) for m in measured_m):
            raise ValueError(f"replay location {xy} m was measured")
        row = {"location_m": [float(v) for v in xy]}
        for mode, tracked in (("tracked", True), ("feedforward", False)):
            runs = []
            for speed in speeds:
                result = replay_at(scenario, gp, xy, speed, tracked)
                runs.append(result)
                progress(f"  replay ({1e3 * xy[0]:.0f}, {1e3 * xy[1]:.0f}) mm, {mode} {speed:g}x:"
                         f" shear {result['max_abs_shear_N']:.2f} N, torque "
                         f"{result['max_abs_torque_Nm']:.3f} N m, F_z "
                         f"{100 * result['final_normal_force_fraction']:.0f}% -> "
                         f"{'acceptable' if result['acceptable'] else 'unacceptable'}")
                if not result["acceptable"]:
                    break
            row[mode] = {"runs": runs,
                         "fastest_acceptable_speed": max((r["speed"] for r in runs
                                                          if r["acceptable"]), default=None),
                         "fastest_acceptable_speed_thesis_limits": max(
                             (r["speed"] for r in runs if r["acceptable_thesis_limits"]),
                             default=None)}
        row["fastest_acceptable_speed"] = row["tracked"]["fastest_acceptable_speed"]
        out.append(row)
    return out
