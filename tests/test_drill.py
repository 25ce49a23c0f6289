"""The drill: the published thrust and torque model against a hand-worked case, entry and
breakthrough, the LeafSystem built alone on a fixed input, and its parameter checks."""

import math

import numpy as np
import pytest

from drake_clamp.physics.cutting import (ALUMINIUM_WROUGHT_AGED, DrillMaterial,
                                          DrillParameters, catalogue_feed_range_m,
                                          drill_wrench, engaged_radii, engagement,
                                          full_engagement_wrench)
from drake_clamp.scenario import Scenario
from drake_clamp.systems.drill import Drill

# The hand-worked case: a 6 mm twist drill, 118 degree point, at 0.1 mm/rev and 3000 rpm
# (a feed rate of 300 mm/min = 5 mm/s) in age-hardened wrought aluminium (6061-T6), k_m =
# k_f = 1.  ISCAR's drilling formulas with Kienzle's k_c (k_c1 = 800 N/mm^2, m_c = 0.25):
#   kappa = 59 deg, sin(kappa) = 0.85717
#   h = (f / 2) sin(kappa) = 0.05 * 0.85717 = 0.042858 mm
#   h^-0.25 = 1 / sqrt(sqrt(0.042858)) = 1 / sqrt(0.20702) = 1 / 0.45500 = 2.1978
#   k_c = 800 * 2.1978 = 1758.3 N/mm^2
#   M_c = (f k_c / 1000) (D^2 / 8) sin(kappa) = 0.17583 * 4.5 * 0.85717 = 0.6782 N m
#   F_f = 0.63 (D / 2) f k_c sin(kappa) = 0.63 * 3 * 0.1 * 1758.3 * 0.85717 = 284.8 N
#   point length L_p = (D / 2) / tan(kappa) = 3 / 1.66428 = 1.8026 mm
THRUST_N = 284.8
TORQUE_NM = 0.6782
POINT_LENGTH_M = 1.8026e-3
FEED_RATE = 0.1e-3 * 3000 / 60  # m/s
PARAMS = DrillParameters(diameter_m=0.006, point_angle_deg=118.0, spindle_speed_rpm=3000.0,
                         workpiece_thickness_m=0.00315)


def test_hand_worked_case():
    assert PARAMS.feed_per_rev_m(FEED_RATE) == pytest.approx(1e-4)
    assert ALUMINIUM_WROUGHT_AGED.specific_cutting_force_N_per_mm2(0.042858) == \
        pytest.approx(1758.3, abs=0.1)
    thrust, torque = full_engagement_wrench(PARAMS, 1e-4)
    assert thrust == pytest.approx(THRUST_N, abs=0.1)
    assert torque == pytest.approx(TORQUE_NM, abs=1e-4)
    assert PARAMS.point_length_m == pytest.approx(POINT_LENGTH_M, abs=1e-7)
    # fully engaged, the wrench is the catalogue's
    assert drill_wrench(PARAMS, 0.0025, FEED_RATE) == pytest.approx([THRUST_N, TORQUE_NM],
                                                                    abs=1e-1)


# The drill's case (the scenario's ``drill`` section): a 0.5 mm drill, 118 degree point, at
# 0.001 in/rev = 0.0254 mm/rev (2.54 mm/s at 6000 rpm), the same material and formulas:
#   h = 0.0127 * 0.85717 = 0.010886 mm
#   h^0.25 = sqrt(sqrt(0.010886)) = sqrt(0.104336) = 0.32301, k_c = 800 / 0.32301 = 2476.7
#   F_f = 0.63 * 0.25 * 0.0254 * 2476.7 * 0.85717 = 8.493 N
#   M_c = (0.0254 * 2476.7 / 1000) * (0.25 / 8) * 0.85717 = 0.0016851 N m
#   the tool maker's light-metal feeds for a drill of 1/8 in or less: 0.001-0.003 in/rev,
#   0.0254-0.0762 mm/rev; for 10 mm (0.394 in, 1/4-1/2 in): 0.004-0.010, 0.1016-0.254 mm/rev


def test_the_drills_case_is_at_a_catalogue_feed_by_hand():
    drill = Scenario().drill
    params = DrillParameters(diameter_m=drill.diameter_m, spindle_speed_rpm=drill.spindle_speed_rpm)
    feed = params.feed_per_rev_m(drill.feed_rate_m_per_s)
    assert feed == pytest.approx(0.0254e-3)
    thrust, torque = full_engagement_wrench(params, feed)
    assert thrust == pytest.approx(8.493, abs=2e-3)
    assert torque == pytest.approx(0.0016851, abs=2e-7)
    low, high = catalogue_feed_range_m(drill.diameter_m)
    assert (low, high) == pytest.approx((0.0254e-3, 0.0762e-3))
    assert low <= feed <= high
    assert catalogue_feed_range_m(0.010) == pytest.approx((0.1016e-3, 0.254e-3))
    # the clamp holds it held still: the set-point less the whole thrust keeps at least
    # min_clamp_fraction of it
    assert drill.target_normal_force_N - thrust >= drill.min_clamp_fraction * drill.target_normal_force_N


def test_feed_scaling_and_no_cut_without_feed():
    # F, M proportional to f k_c = f^(1 - m_c): twice the feed gives 2^0.75 times the load
    one, two = full_engagement_wrench(PARAMS, 1e-4), full_engagement_wrench(PARAMS, 2e-4)
    assert two == pytest.approx(one * 2**0.75)
    for v in (0.0, -FEED_RATE):
        assert np.all(drill_wrench(PARAMS, 0.0025, v) == 0)


def test_entry():
    t, L = PARAMS.workpiece_thickness_m, POINT_LENGTH_M
    for z in (-1e-3, 0.0):  # above the surface and touching it
        assert np.all(drill_wrench(PARAMS, z, FEED_RATE) == 0)
    # half the point in: half the lip length, a quarter of its moment
    assert engagement(PARAMS, L / 2)[:2] == pytest.approx((0.5, 0.25), abs=1e-4)
    assert engaged_radii(PARAMS, L)[1] == pytest.approx(0.003, abs=1e-6)
    assert engagement(PARAMS, t)[:2] == (1.0, 1.0)


def test_breakthrough_profile():
    t, L = PARAMS.workpiece_thickness_m, PARAMS.point_length_m
    full = drill_wrench(PARAMS, t, FEED_RATE)
    half = drill_wrench(PARAMS, t + L / 2, FEED_RATE)
    assert full == pytest.approx([THRUST_N, TORQUE_NM], abs=0.1)
    # the tip leaves first: half the lip length is out, but its outer half carries 3/4 of
    # the torque
    assert half == pytest.approx(full * [0.5, 0.75])
    for z in (t + L, t + L + 1e-3, 0.1):
        assert np.all(drill_wrench(PARAMS, z, FEED_RATE) == 0)
    depths = np.linspace(t, t + L, 101)
    profile = np.array([drill_wrench(PARAMS, z, FEED_RATE) for z in depths])
    assert np.all(np.diff(profile, axis=0) <= 1e-12)  # monotone, thrust and torque
    assert profile[-1] == pytest.approx([0, 0], abs=1e-9)


def test_chisel_edge_leaves_first():
    p = DrillParameters(chisel_edge_width_m=0.001, chisel_edge_thrust_fraction=0.5)
    t, L = p.workpiece_thickness_m, p.point_length_m
    lips = full_engagement_wrench(p, 1e-4)[0]
    assert drill_wrench(p, 0.0025, FEED_RATE)[0] == pytest.approx(1.5 * lips)
    # the chisel's 0.5 mm of radius is out once the tip is 0.5 / tan(59 deg) mm past t
    past_chisel = t + 0.0005 / math.tan(math.radians(59)) + 1e-9
    assert engagement(p, past_chisel)[2] == pytest.approx(0.0, abs=1e-6)
    assert engagement(p, past_chisel)[0] > 0.8
    assert drill_wrench(p, t + L, FEED_RATE)[0] == 0


def _drill_context(initial_depth_m, feed=FEED_RATE, period=1e-3):
    drill = Drill(PARAMS, period, initial_depth_m=initial_depth_m)
    context = drill.CreateDefaultContext()
    drill.GetInputPort("feed_rate_m_per_s").FixValue(context, [feed])
    return drill, context


@pytest.mark.parametrize("depth", [-0.5e-3, 0.9e-3, 2.5e-3, 4.0e-3, 6.0e-3])
def test_leaf_system_equals_the_model(depth):
    drill, context = _drill_context(depth)
    expected = drill_wrench(PARAMS, depth, FEED_RATE)
    assert drill.GetOutputPort("drill_wrench").Eval(context) == pytest.approx(expected)
    assert drill.GetOutputPort("tool_spatial_force").Eval(context) == pytest.approx(
        [0, 0, -expected[1], 0, 0, -expected[0]])
    assert drill.GetOutputPort("state").Eval(context) == pytest.approx([depth, depth])


def test_leaf_system_integrates_the_feed_and_cuts_only_at_the_bottom():
    drill, context = _drill_context(2.0e-3, period=1e-3)
    update = drill.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(update)  # one period at 5 mm/s: 5 um deeper
    assert drill.state(context).depth_m == pytest.approx(2.005e-3)
    assert drill.state(context).deepest_m == pytest.approx(2.005e-3)
    # backed off: no cut on the way out, nor on the way back until the bottom
    drill.GetInputPort("feed_rate_m_per_s").FixValue(context, [-FEED_RATE])
    context.SetDiscreteState(drill.EvalUniquePeriodicDiscreteUpdate(context))
    assert drill.state(context).depth_m == pytest.approx(2.0e-3)
    assert drill.state(context).deepest_m == pytest.approx(2.005e-3)
    drill.GetInputPort("feed_rate_m_per_s").FixValue(context, [FEED_RATE])
    assert np.all(drill.GetOutputPort("drill_wrench").Eval(context) == 0)
    context.SetDiscreteState(drill.EvalUniquePeriodicDiscreteUpdate(context))
    assert drill.GetOutputPort("drill_wrench").Eval(context) == pytest.approx(
        [THRUST_N, TORQUE_NM], abs=0.1)


@pytest.mark.parametrize("name, value", [
    ("diameter_m", 0.0), ("diameter_m", -0.006), ("diameter_m", float("nan")),
    ("point_angle_deg", 180.0), ("point_angle_deg", 0.0), ("spindle_speed_rpm", 0.0),
    ("workpiece_thickness_m", -1e-3), ("torque_factor", 0.0), ("thrust_factor", -1.0),
    ("chisel_edge_width_m", 0.006), ("chisel_edge_thrust_fraction", -0.1),
])
def test_bad_parameters_name_themselves(name, value):
    with pytest.raises(ValueError, match=name):
        DrillParameters(**{name: value})


def test_bad_material_and_system_arguments():
    with pytest.raises(ValueError, match="kc1_N_per_mm2"):
        DrillMaterial("x", 0.0, 0.25)
    with pytest.raises(ValueError, match="mc"):
        DrillMaterial("x", 800.0, 1.0)
    with pytest.raises(ValueError, match="chisel_edge_width_m"):
        DrillParameters(chisel_edge_thrust_fraction=0.5)
    with pytest.raises(ValueError, match="period_s"):
        Drill(PARAMS, 0.0)
    with pytest.raises(ValueError, match="initial_depth_m"):
        Drill(PARAMS, 1e-3, initial_depth_m=float("inf"))
