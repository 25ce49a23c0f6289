"""The spatial station (issue 22 item 3): ports, the static tool stiffness against theory,
the calibrate JSON keys, a short push and an offline Meshcat recording, and the time step
(the SAP weld's stiffness ~1/dt^2 against the seated wrench)."""

import numpy as np
import pytest
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from drake_clamp.scenario import load_scenario, with_overrides
from drake_clamp.station import arm6
from drake_clamp.station.panel import condense_panel, panel_compliance
from drake_clamp.station.spatial_station import (MakeSpatialStation, seat_pose,
                                                 spatial_joint_stiffness)


@pytest.fixture(scope="module")
def scenario():
    return with_overrides(load_scenario(None), {"station.kind": "spatial"})


def test_ports_and_sizes(scenario):
    station = MakeSpatialStation(scenario.station)
    d = station.diagram
    assert d.GetInputPort("joint_position_command").size() == 6
    for name, size in (("joint_position_measured", 6), ("wrench_measured", 6),
                       ("wrench_true", 6), ("tool_pose", 6), ("beam_deflection", 6),
                       ("joint_setpoint", 6)):
        assert d.GetOutputPort(name).size() == size, name
    velocity = MakeSpatialStation(scenario.station, interface="velocity")
    assert velocity.diagram.GetInputPort("joint_velocity_command").size() == 6
    # Seated at rest: the tool tip at the planar station's seat, no load.
    context = station.create_initialized_context()
    d.GetInputPort("joint_position_command").FixValue(context, station.initial_joint_angles)
    d.GetInputPort("external_force").FixValue(context, [])
    Simulator(d, context).AdvanceTo(0.5)
    np.testing.assert_allclose(d.GetOutputPort("tool_pose").Eval(context)[:3],
                               [0.220425, 0.0, 0.575], atol=1e-4)
    assert np.abs(d.GetOutputPort("wrench_true").Eval(context)).max() < 1e-3


def test_condensed_panel_is_the_lattice_in_bending(scenario):
    """The chain reproduces the lattice's compliance in the bending block (slopes and normal
    deflection, rows/columns 0, 1, 5) to rounding, and its diagonal elsewhere."""
    C = panel_compliance(scenario.station.spatial.panel, 0.225, 0.025)
    chain = condense_panel(C).compliance()
    block = [0, 1, 5]
    np.testing.assert_allclose(chain[np.ix_(block, block)], C[np.ix_(block, block)], rtol=1e-9)
    np.testing.assert_allclose(np.diag(chain), np.diag(C), rtol=1e-9)


def test_the_lattice_stiffness_is_computed_once_per_panel(scenario):
    """``panel_statics`` computes the lattice's K once per panel (every field of its config):
    the same read-only array for the same panel, a stiffer one for a thicker sheet, and the
    compliance from it equal to a fresh ``generalized_stiffness``'s."""
    from dataclasses import replace

    from drake_clamp.station.panel import panel_statics
    from drake_clamp.station.statics import generalized_stiffness, point_compliance

    panel = scenario.station.spatial.panel
    plant, context, lattice, K = panel_statics(panel)
    assert panel_statics(replace(panel))[3] is K and not K.flags.writeable
    thicker = panel_statics(replace(panel, thickness_m=2 * panel.thickness_m))[3]
    assert thicker is not K and np.trace(thicker) > np.trace(K)
    body, p_BQ = lattice.locate(0.225, 0.025)
    fresh = point_compliance(plant, context, body.body_frame(), p_BQ,
                             generalized_stiffness(plant, context))
    assert np.array_equal(panel_compliance(panel, 0.225, 0.025), fresh)


def test_calibrate_json_keys(scenario):
    from drake_clamp.experiments.calibration import measure_spatial_stiffness
    config = with_overrides(scenario.station, {"spatial.calibration_x_m": [0.375],
                                               "spatial.calibration_y_m": [0.0]})
    result = measure_spatial_stiffness(config).as_dict()
    for key in ("tool_stiffness_N_per_m", "workpiece_normal_N_per_mm",
                "workpiece_normal_analytic_N_per_mm", "torsion_Nm_per_rad",
                "torsion_analytic_Nm_per_rad"):
        assert key in result
    K = np.array(result["tool_stiffness_N_per_m"])
    assert K.shape == (6, 6)
    K_theory = np.array(result["tool_stiffness_analytic_N_per_m"])
    assert np.linalg.norm(K - K_theory) / np.linalg.norm(K_theory) < 0.01
    assert result["workpiece_normal_N_per_mm"][0] == pytest.approx(
        result["workpiece_normal_analytic_N_per_mm"][0], rel=0.05)
    assert result["torsion_Nm_per_rad"] == pytest.approx(result["torsion_analytic_Nm_per_rad"],
                                                         rel=1e-3)


def test_short_push_raises_fz_and_records_meshcat(scenario):
    from drake_clamp.experiments.push import push_summary, run_push
    s = with_overrides(scenario, {"push.distance_m": 0.002, "push.duration_s": 1.0,
                                  "push.hold_s": 0.5})
    meshcat = Meshcat()
    # The push's own physics, past the Mini45's 5 N m T_z range (docs/spatial.md: T_z
    # 11.3 N m): the saturated reading clipped, the run carried on.
    trace = run_push(s.station, s.push, meshcat, recording_fps=16, saturation_stop=False)
    summary = push_summary(trace, s.push)
    assert not summary.stopped_on_safety and summary.max_abs_torque_Nm[2] > 5.0
    assert summary.final_normal_force_N > 5.0
    # Across the arm's plane (y_T) the push stays small; along x_T the arm's own coupling
    # (K_xz of J^-T K J^-1, 142 kN/m beside K_zz 155 kN/m) gives shear: the uncorrected push.
    assert summary.max_abs_shear_N[1] < 0.2 * summary.final_normal_force_N
    assert summary.max_abs_shear_N[0] < summary.final_normal_force_N
    assert meshcat.HasPath("/drake/visualizer")
    # As a run is made (the sensor's saturation stops it), it stops when T_z reaches the
    # sensor's range, with the channel named; with the limits, at T_z's own 2.5 N m first.
    saturated = push_summary(run_push(s.station, s.push), s.push)
    assert saturated.stopped_on_safety and saturated.safety_channel == "T_z"
    assert saturated.saturated_channels == ["T_z"]
    limited = push_summary(run_push(s.station, s.push, safety=s.safety), s.push)
    assert limited.safety_channel in ("T_z", "T_y") and limited.saturated_channels == []


def _seated_wrench_and_weld_offset(time_step_s, duration_s=1.0, along_tool_m=0.003):
    """The tool seated at the panel's (375, 0) mm, the arm commanded a fixed 3 mm along the
    tool (q0 + pinv(J)[:, z_T] * 3 mm, the deadband off), ``duration_s`` simulated (settled by
    0.8 s at every step tried): the true wrench at the end, [F_x, F_y, F_z, T_x, T_y, T_z]
    (N, N m), and the weld's offset, the tool frame T to the panel's contact frame, in T (m)."""
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_clamp.experiments.runner import run_station
    from drake_clamp.scenario import StationConfig

    config = with_overrides(StationConfig(), {
        "kind": "spatial", "spatial.time_step_s": time_step_s, "arm.min_joint_move_rad": 0.0,
        "spatial.location_x_m": 0.375, "spatial.location_y_m": 0.0})
    held = {}

    def add_commander(builder, station):
        q0 = np.asarray(station.initial_joint_angles)
        q = q0 + np.linalg.pinv(arm6.jacobian(q0))[:, 2] * along_tool_m
        source = builder.AddSystem(ConstantVectorSource(q))
        builder.Connect(source.get_output_port(),
                        station.diagram.GetInputPort("joint_position_command"))
        held["station"] = station

    trace = run_station(config, add_commander, duration_s)
    station = held["station"]
    plant = station.plant
    context = plant.GetMyContextFromRoot(trace.context)
    X_WT = plant.CalcRelativeTransform(context, plant.world_frame(),
                                       plant.GetFrameByName(arm6.TOOL_FRAME))
    X_WC = plant.EvalBodyPoseInWorld(context, station.contact_body) @ station.X_BC
    return trace["wrench_true"][-1], (X_WT.inverse() @ X_WC).translation()


def test_time_step_holds_the_weld_and_the_seated_wrench():
    """Why the spatial station steps at 1 ms (docs/spatial.md, "The time step").  The tool is
    welded to the panel by a SAP weld constraint.  SAP regularizes it (near-rigid, beta = 0.1,
    fixed in Drake) into a spring of stiffness ~ 4 pi^2 / (beta^2 dt^2 w): it softens as
    1/dt^2.  At the planar station's 5 ms it is about 110 N/mm (in translation), which is no
    longer rigid beside the arm (~5 N/mm) and the panel: the seated F_x is 31% low.  So: at the default step the seated wrench is
    within 3% of the same at a quarter of it (on |F|, and per force component relative to the
    largest), and 5 ms is not; the weld's offset is under 10 um at 1 ms (0.3% of the 3 mm
    command: the weld is under 0.2% of the loop's compliance) and over 10x that at 5 ms (1/dt^2
    gives 25x)."""
    from drake_clamp.scenario import StationConfig

    default = StationConfig().spatial.time_step_s
    assert default == 0.001
    W_default, offset_default = _seated_wrench_and_weld_offset(default)
    W_fine, _ = _seated_wrench_and_weld_offset(default / 4)
    W_coarse, offset_coarse = _seated_wrench_and_weld_offset(0.005)

    def force_error(W):
        F, F_fine = W[:3], W_fine[:3]
        return (abs(np.linalg.norm(F) / np.linalg.norm(F_fine) - 1),
                np.max(np.abs(F - F_fine)) / np.max(np.abs(F_fine)))

    assert W_fine[2] > 10.0  # a real load: about 15.5 N along the tool, 8 N of shear
    assert max(force_error(W_default)) < 0.03
    assert max(force_error(W_coarse)) > 0.03  # the test can tell (5 ms: 12.7% in F_x)
    assert np.linalg.norm(offset_default) < 10e-6
    assert np.linalg.norm(offset_coarse) > 10 * np.linalg.norm(offset_default)


def test_the_pressure_foot_pushes_slides_and_lifts_off_the_weld_is_unchanged(scenario):
    """``spatial.seat: foot``: seated, the foot just touches (no force); pressed 2 mm along
    the tool, it pushes, and the sensor's F_z is the foot's normal force (the contact's own
    sum); its shear stays within the friction cone (mu = 0.47); pulled back past the seat,
    no point touches and the wrench is zero: it lifted off, where the weld would pull.  The
    default seat is still the weld, which has no ``foot_contact`` port."""
    assert scenario.station.spatial.seat == "weld"
    assert not MakeSpatialStation(scenario.station).diagram.HasOutputPort("foot_contact")
    config = with_overrides(scenario.station, {"spatial.seat": "foot",
                                               "arm.min_joint_move_rad": 0.0})
    station = MakeSpatialStation(config)
    d = station.diagram
    context = station.create_initialized_context()
    q0 = np.asarray(station.initial_joint_angles)
    d.GetInputPort("external_force").FixValue(context, [])
    command = d.GetInputPort("joint_position_command")
    command.FixValue(context, q0)
    simulator = Simulator(d, context)
    simulator.AdvanceTo(0.5)
    foot = d.GetOutputPort("foot_contact")
    assert foot.Eval(context)[0] == pytest.approx(0.0, abs=1e-6)
    dq = np.linalg.solve(arm6.jacobian(q0), station.along_tool(0.002))
    command.FixValue(context, q0 + dq)
    simulator.AdvanceTo(1.5)
    normal, points = foot.Eval(context)
    W = d.GetOutputPort("wrench_true").Eval(context)
    assert normal > 1.0 and points >= 3
    assert W[2] == pytest.approx(normal, rel=0.02)
    assert np.hypot(W[0], W[1]) <= 0.47 * W[2] + 1e-6
    command.FixValue(context, q0 - dq)
    simulator.AdvanceTo(2.0)
    assert list(foot.Eval(context)) == [0.0, 0.0]
    assert np.abs(d.GetOutputPort("wrench_true").Eval(context)).max() < 1e-3  # the tool's own inertia


def test_the_station_refuses_to_seat_the_tool_on_the_3d_beam_naming_the_field(scenario):
    """Issue 31 item 5: the 3-D beam's push is not converged at the station's 1 ms step, so
    seating the tool on it is refused in one line that names the field and says why; the
    tool free of it (the calibration's probes of its statics) still builds."""
    from drake_clamp.scenario import ScenarioError
    beam = with_overrides(scenario.station, {"spatial.workpiece": "beam"})
    with pytest.raises(ScenarioError, match=r"station\.spatial\.workpiece.*not converged at "
                                            r"the 1 ms step"):
        MakeSpatialStation(beam)
    assert MakeSpatialStation(beam, attach_tool=False).contact_body is not None
