"""The thesis's beam in three dimensions: the planar beam's compliant links
(``station.beam``, same mount, guide and midpoint rule) with, at each of the N joint
heights, three revolute springs in series through massless bodies:

* ``beam_bend_y_{j}`` about y, E I_thin / l: bending about the thin axis (I = b t^3 / 12,
  the planar beam's, deflection along world x, the tool's normal);
* ``beam_bend_x_{j}`` about x, E I_wide / l: bending about the wide axis (I = t b^3 / 12,
  deflection across the beam, world y);
* ``beam_twist_{j}`` about the beam's axis z, G J / l: Saint-Venant torsion of the
  rectangular section, J = beta(b/t) b t^3 (``beams.rectangular_torsion_constant_m4``:
  Timoshenko & Goodier's series; beta(6) = 0.298 for the thesis's 18.9 x 3.15 mm).

For small rotations three orthogonal revolutes at one point are a ball joint whose
stiffness is diagonal in the beam's frame.  Each spring is a PD-controlled joint actuator
(implicit under SAP, as the planar beam's) with damping tau k.

Statics (``tip_stiffness``): for a force at the guide's axis point, the N midpoint springs
give Euler-Bernoulli's deflection times 1 - 1/(4 N^2) in both bending directions (exactly:
sum_{k=0}^{N-1} (k + 1/2)^2 = N^3/3 - N/12), so the chain is 1 / (1 - 1/(4 N^2)) stiff (0.25%
at N = 10); N torsion springs of G J / l in series are G J / L exactly.  Shear deformation
(Timoshenko beam) and warping restraint at the clamp are left out, as Euler-Bernoulli and
Saint-Venant leave them out: the latter stiffens a clamped rectangle's twist over a length
of order b (19 mm of the 384 mm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_clamp.scenario import BeamConfig
from drake_clamp.physics import beams
from drake_clamp.station.beam import Beam, add_compliant_beam
from drake_clamp.station.statics import point_compliance


def add_beam3d(plant: MultibodyPlant, config: BeamConfig, tool_location_m: float) -> Beam:
    """Adds the spatial beam to ``plant`` (before Finalize): 3 N + 1 springs."""
    return add_compliant_beam(plant, config, tool_location_m, [
        ("beam_bend_y", [0, 1, 0], config.bending_rigidity_Nm2),
        ("beam_bend_x", [1, 0, 0], config.wide_bending_rigidity_Nm2),
        ("beam_twist", [0, 0, 1], config.torsional_rigidity_Nm2),
    ])


@dataclass(frozen=True)
class BeamTipStiffness:
    """The beam's stiffness at the guide's axis point: along world x (the thin direction,
    the tool's normal), along world y (the wide direction), N/m, and in twist about the
    beam's axis, N m/rad."""

    thin_N_per_m: float
    wide_N_per_m: float
    torsion_Nm_per_rad: float


def analytic_tip_stiffness(config: BeamConfig, tool_location_m: float) -> BeamTipStiffness:
    """Euler-Bernoulli's 3 E I / L^3 about both axes and Saint-Venant's G J / L, L the free
    length."""
    L = config.free_length_m(tool_location_m)
    return BeamTipStiffness(
        beams.cantilever_stiffness_N_per_m(config.bending_rigidity_Nm2, L),
        beams.cantilever_stiffness_N_per_m(config.wide_bending_rigidity_Nm2, L),
        beams.torsion_stiffness_Nm_per_rad(config.torsional_rigidity_Nm2, L))


def tip_stiffness(config: BeamConfig, tool_location_m: float) -> BeamTipStiffness:
    """The Drake model's stiffness at the guide's axis point, by linear statics of the
    plant (``statics.point_compliance``): each figure is 1 / the compliance's diagonal."""
    plant = MultibodyPlant(0.0)
    beam = add_beam3d(plant, config, tool_location_m)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    p_BQ = [0.0, 0.0, beam.X_BG.translation()[2]]  # the guide's height on the beam's axis
    C = point_compliance(plant, context, beam.guide_body.body_frame(), p_BQ)
    return BeamTipStiffness(1.0 / C[3, 3], 1.0 / C[4, 4], 1.0 / C[2, 2])
