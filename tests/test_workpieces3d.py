"""Workpieces in three dimensions (issue 22, item 2) against theory: the spatial beam's
bending about both axes (3 E I / L^3) and torsion (G J / L), and the panel's point stiffness
against a Kirchhoff plate reference (scikit-fem's Morley element), itself checked against
closed forms first."""

import numpy as np
import pytest

from drake_clamp.scenario import BeamConfig, PanelConfig
from drake_clamp.physics import beams
from drake_clamp.station.beam3d import analytic_tip_stiffness, tip_stiffness
from drake_clamp.physics.plates import (flexural_rigidity_Nm, lattice_springs,
                                                 simply_supported_square_centre_compliance_m_per_N)

skfem = pytest.importorskip("skfem")
from drake_clamp.station.panel import point_stiffness_N_per_m  # noqa: E402
from drake_clamp.physics.plate_reference import point_compliance_m_per_N  # noqa: E402


def test_torsion_coefficient_matches_timoshenko_and_goodiers_table():
    table = {1: 0.141, 1.5: 0.196, 2: 0.229, 2.5: 0.249, 3: 0.263, 4: 0.281, 5: 0.291, 10: 0.312}
    for ratio, beta in table.items():
        assert beams.torsion_coefficient(ratio) == pytest.approx(beta, abs=6e-4)
    assert beams.torsion_coefficient(1e4) == pytest.approx(1 / 3, rel=1e-4)


STEEL = dict(youngs_modulus_Pa=200e9, poissons_ratio=0.29, density_kg_per_m3=7850.0,
             width_m=0.025, thickness_m=0.005, num_links=6)


@pytest.mark.parametrize("material", ["aluminium", "steel"])
@pytest.mark.parametrize("tool_location_m", [0.215, 0.315, 0.415])
def test_spatial_beam_bends_both_ways_as_euler_bernoulli_and_twists_as_saint_venant(
        material, tool_location_m):
    """Midpoint springs: both bending directions exactly 1 / (1 - 1/(4 N^2)) stiff; the
    torsion springs in series exactly G J / L."""
    config = BeamConfig(**STEEL) if material == "steel" else BeamConfig()
    model = tip_stiffness(config, tool_location_m)
    theory = analytic_tip_stiffness(config, tool_location_m)
    midpoint = 1 / (1 - 1 / (4 * config.num_links**2))
    assert model.thin_N_per_m == pytest.approx(theory.thin_N_per_m * midpoint, rel=1e-9)
    assert model.wide_N_per_m == pytest.approx(theory.wide_N_per_m * midpoint, rel=1e-9)
    assert model.torsion_Nm_per_rad == pytest.approx(theory.torsion_Nm_per_rad, rel=1e-9)
    b, t = config.width_m, config.thickness_m
    assert theory.wide_N_per_m / theory.thin_N_per_m == pytest.approx((b / t) ** 2)


def test_reference_solver_meets_timoshenkos_simply_supported_square_and_a_narrow_beam():
    """Morley converges from above as h^2: +1.9% at 32 elements a side; a narrow cantilever
    bends as a beam of E t^3 / 12 per width (it bends anticlastically), not D."""
    E, nu, t = 68.9e9, 0.33, 0.00315
    D = flexural_rigidity_Nm(E, t, nu)
    w = point_compliance_m_per_N(1.0, 1.0, t, E, nu, [(0.5, 0.0)], "simply_supported", 32)[0]
    assert w / simply_supported_square_centre_compliance_m_per_N(1.0, D) == pytest.approx(1.019, abs=0.005)
    L, b = 0.4, 0.02
    w = point_compliance_m_per_N(L, b, t, E, nu, [(L, 0.0)], "cantilever", 40)[0]
    assert w == pytest.approx(L**3 / (3 * beams.bending_rigidity_Nm2(E, b * t**3 / 12)), rel=0.01)


PANEL_POINTS = [(0.375, 0.125), (0.375, 0.0), (0.225, 0.025), (0.125, 0.125), (0.175, -0.075)]


def test_panel_point_stiffness_within_ten_percent_of_the_kirchhoff_reference():
    config = PanelConfig()
    reference = 1 / point_compliance_m_per_N(config.length_m, config.width_m, config.thickness_m,
                                             config.youngs_modulus_Pa, config.poissons_ratio,
                                             PANEL_POINTS, "cantilever", 64)
    model = point_stiffness_N_per_m(config, PANEL_POINTS)
    assert np.all(np.abs(model / reference - 1) < 0.10)
    mirrored = point_stiffness_N_per_m(config, [(0.375, -0.125)])
    assert mirrored[0] == pytest.approx(model[0], rel=1e-6)  # symmetric about y = 0


def test_panel_point_stiffness_scales_and_is_bounded_as_kirchhoff_theory_says():
    """A Kirchhoff plate's stiffness is D = E t^3 / (12 (1 - nu^2)) times a function of the
    geometry: E x 1.5 gives 1.5 x (exactly, linear statics), t x 2 gives 8 x (7.98-8.00
    measured: the lattice's elements are not pure bending).  A point load on the centre line
    at x deflects the plate more than the same force spread along the width at x, which
    bends it cylindrically (a cantilever of D per width: 3 D b / x^3), and the free edge's
    off-centre point is softer than the centre line's."""
    import dataclasses

    config = PanelConfig()
    points = [(0.375, 0.0), (0.375, 0.125)]
    k = point_stiffness_N_per_m(config, points)
    stiffer = point_stiffness_N_per_m(
        dataclasses.replace(config, youngs_modulus_Pa=1.5 * config.youngs_modulus_Pa), points)
    assert stiffer / k == pytest.approx([1.5, 1.5], rel=1e-6)
    thicker = point_stiffness_N_per_m(
        dataclasses.replace(config, thickness_m=2 * config.thickness_m), points)
    assert thicker / k == pytest.approx([8.0, 8.0], rel=0.005)
    D = flexural_rigidity_Nm(config.youngs_modulus_Pa, config.thickness_m, config.poissons_ratio)
    cylindrical = 3 * D * config.width_m / 0.375**3  # 3437 N/m; the model's 3160 N/m
    assert k[0] < cylindrical
    assert k[1] < k[0]


def test_lattice_refuses_what_it_cannot_carry():
    with pytest.raises(ValueError, match="1/3"):
        lattice_springs(200e9, 0.4, 0.002, 0.05, 0.05)
    with pytest.raises(ValueError, match="elongated"):
        lattice_springs(68.9e9, 0.33, 0.002, 0.10, 0.04)
