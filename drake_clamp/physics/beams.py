"""The station's closed-form mechanics, on plain numbers: the beam's section, its
Euler-Bernoulli bending stiffness and free length, Saint-Venant's torsion of the
rectangular section, the encoders' resolution.

No Drake and no scenario here, so that the scenario's sections (``drake_clamp.scenario``)
can offer these figures as properties without an import cycle: ``BeamConfig``'s
``second_moment_m4``, ``bending_rigidity_Nm2``, ``free_length_m`` and
``euler_bernoulli_stiffness_N_per_m`` and ``ArmConfig.encoder_resolution_rad`` call them.
"""

import math


def second_moment_m4(width_m: float, thickness_m: float) -> float:
    """The area moment of inertia of a rectangular section about its thin (bending) axis,
    b h^3 / 12, m^4 (about the wide axis: swap the arguments, h b^3 / 12)."""
    return width_m * thickness_m**3 / 12.0


def bending_rigidity_Nm2(youngs_modulus_Pa: float, second_moment_m4: float) -> float:
    """E I, N m^2."""
    return youngs_modulus_Pa * second_moment_m4


def free_length_m(tool_location_m: float, clamp_length_m: float) -> float:
    """The length of beam that bends under a load at the guide: from the clamp's top to the
    guide at X_w, both measured from the base of the mount, m."""
    return tool_location_m - clamp_length_m


def cantilever_stiffness_N_per_m(bending_rigidity_Nm2: float, free_length_m: float) -> float:
    """Euler-Bernoulli's tip stiffness of a cantilever of free length L, 3 E I / L^3, N/m."""
    return 3.0 * bending_rigidity_Nm2 / free_length_m ** 3


def encoder_resolution_rad(counts_per_turn) -> list[float]:
    """Per joint, 2 pi / counts per turn (rad; 0 where the angle is read exactly, a count
    of 0)."""
    return [2.0 * math.pi / c if c > 0 else 0.0 for c in counts_per_turn]


def shear_modulus_Pa(youngs_modulus_Pa: float, poissons_ratio: float) -> float:
    """An isotropic material's G = E / (2 (1 + nu)), Pa."""
    return youngs_modulus_Pa / (2.0 * (1.0 + poissons_ratio))


def torsion_coefficient(aspect_ratio: float, terms: int = 50) -> float:
    """Saint-Venant's beta(b/t) of a solid rectangle, J = beta b t^3 (b >= t the long side):
    the series of Timoshenko & Goodier, *Theory of Elasticity* (3rd ed., 1970), section 109,

        beta = 1/3 [1 - (192 / pi^5) (t / b) sum_{n = 1, 3, 5, ...} tanh(n pi b / (2 t)) / n^5],

    whose values their table gives as 0.141 (b/t = 1), 0.229 (2), 0.263 (3), 0.281 (4),
    0.291 (5), 0.312 (10) and 1/3 (infinity) (Roark's *Formulas for Stress and Strain*,
    table 10.7, case 4, tabulates the same).  ``aspect_ratio`` below 1 is read as t/b."""
    r = max(aspect_ratio, 1.0 / aspect_ratio)
    total = sum(math.tanh(n * math.pi * r / 2.0) / n**5 for n in range(1, 2 * terms, 2))
    return (1.0 - 192.0 / math.pi**5 / r * total) / 3.0


def rectangular_torsion_constant_m4(width_m: float, thickness_m: float) -> float:
    """Saint-Venant's torsion constant of a solid rectangle, J = beta(b/t) b t^3, m^4
    (``torsion_coefficient``; b the long side, t the short)."""
    b, t = max(width_m, thickness_m), min(width_m, thickness_m)
    return torsion_coefficient(b / t) * b * t**3


def torsion_stiffness_Nm_per_rad(torsional_rigidity_Nm2: float, free_length_m: float) -> float:
    """A shaft's twist stiffness under an end torque, G J / L, N m/rad."""
    return torsional_rigidity_Nm2 / free_length_m
