"""Clamp, then drill (experiments/drill_through.py): a 3 N clamp, then the 2 mm drill through
a 0.5 mm plate (short), with the drill's reaction on the tool (pressure foot) and on the arm
side of the sensor."""

from dataclasses import replace

import numpy as np
import pytest

from drake_clamp.experiments.drill_through import DrillThroughConfig, run_drill_through
from drake_clamp.scenario import StationConfig, with_overrides
from drake_clamp.systems.spatial_stiffness import SpatialStiffnessConfig

STATION = with_overrides(StationConfig(), {"kind": "spatial", "arm.min_joint_move_rad": 0.0})
CLAMP = SpatialStiffnessConfig(target_normal_force_N=3.0)


def _drill(reaction):
    d = DrillThroughConfig()
    # 0.0025 mm/rev (0.25 mm/s at 6000 rpm): the plate (0.5 mm) is thinner than the point
    # (0.6 mm), so the thrust peaks below full engagement's ~5 N, near the 3 N clamp.
    return replace(d, drill=replace(d.drill, workpiece_thickness_m=5e-4), reaction=reaction,
                   feed_rate_m_per_s=2.5e-4, after_exit_s=0.5)


def test_pressure_foot_drill_is_internal_and_arm_side_drill_dips_F_z():
    foot = run_drill_through(STATION, "hold", CLAMP, _drill("tool"), 60.0)
    arm = run_drill_through(STATION, "hold", CLAMP, _drill("arm"), 60.0)
    for r in (foot, arm):
        assert r["succeeded"], r.get("failure_reason")
        assert set(r["breakthrough"]) >= {"peak_abs_shear_N", "peak_abs_torque_Nm",
                                          "normal_force_dip_N"}
        assert r["drill"]["peak_thrust_N"] > 1.0
        assert r["wall_s"] < 30
    thrust = arm["drill"]["peak_thrust_N"]
    # the pair is internal to tool + panel (welded): the sensor sees no change of F_z
    assert foot["breakthrough"]["normal_force_dip_N"] < 0.1 * thrust
    # the foot's own force min(F_z - thrust) is below F_z (it is ~0.8 N off F_z - peak
    # thrust, not explained yet: docs/spatial.md, "Clamp, then drill")
    assert foot["breakthrough"]["foot_force_min_N"] < foot["clamp"]["F_z_before_drill_N"]
    # across the sensor: F_z drops by about the thrust
    assert arm["breakthrough"]["normal_force_dip_N"] == pytest.approx(thrust, rel=0.2)
    # after the exit F_z is back at the clamp's
    W = arm["trace"]["wrench_true"]
    assert abs(W[-1, 2] - arm["clamp"]["F_z_before_drill_N"]) < 0.3


def test_fz_feedback_reduces_the_dip():
    hold = run_drill_through(STATION, "hold", CLAMP, _drill("arm"), 60.0)
    fb = run_drill_through(STATION, "fz_feedback", CLAMP, _drill("arm"), 60.0)
    assert fb["succeeded"]
    assert fb["breakthrough"]["normal_force_dip_N"] < 0.5 * hold["breakthrough"]["normal_force_dip_N"]


def test_bad_method():
    with pytest.raises(ValueError):
        run_drill_through(STATION, "nope")
