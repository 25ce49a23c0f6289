"""A Kirchhoff plate's mechanics on plain numbers: the flexural rigidity, the closed form the
reference solver is checked against, and the stiffnesses of the bushings that make a grid
of rigid plates behave as the plate (``drake_clamp.station.panel``).

The lattice (``lattice_springs``).  Kirchhoff's strain energy per unit area is

    U = D/2 [k_x^2 + k_y^2 + 2 nu k_x k_y + 2 (1 - nu) k_xy^2],   D = E t^3 / (12 (1 - nu^2)),

with k_x = w_xx, k_y = w_yy, k_xy = w_xy.  Cut the plate into rigid cells of hx by hy.  A
bushing between two cells whose centres are a distance s apart along a direction n, with a
rotational stiffness k about the in-plane axis normal to n, stores k (k_nn s)^2 / 2 when the
plate's curvature along n is k_nn: the cells' relative rotation is the change of slope
k_nn s.  Three families of bushings, one of each per cell in the grid's interior:

* across the x-edges (n = x, s = hx): bending k_bx about y and twist k_tx about x (the change
  of w_y along x, k_xy hx);
* across the y-edges (n = y, s = hy): bending k_by about x and twist k_ty about y;
* at the corners, between diagonal neighbours (n = (hx, hy) / s_d and (-hx, hy) / s_d,
  s_d^2 = hx^2 + hy^2): bending k_d about the in-plane normal to n.  With c = hx / s_d,
  s = hy / s_d, the two diagonals store together, per unit area,
  (k_d s_d^2 / A) [c^4 k_x^2 + s^4 k_y^2 + 2 c^2 s^2 k_x k_y + 4 c^2 s^2 k_xy^2], A = hx hy.

The edges alone carry no k_x k_y term, which is what Poisson's ratio is (a lattice without
it is 1 / (1 - nu^2) = 12% too stiff where the plate bends freely, as a beam does).  The
diagonals carry it: matching each term of U,

    k_d  = nu D A / (2 c^2 s^2 s_d^2)                 (the k_x k_y term),
    k_bx = D (1 - nu hx^2 / hy^2) hy / hx,  k_by = D (1 - nu hy^2 / hx^2) hx / hy,

and the twist the diagonals leave, D (1 - nu) k_xy^2 - 2 nu D k_xy^2 = D (1 - 3 nu) k_xy^2,
split evenly between the x- and y-edges: k_tx = D (1 - 3 nu) hy / hx and
k_ty = D (1 - 3 nu) hx / hy (each stores k_tx (k_xy hx)^2 / 2 = D (1 - 3 nu) k_xy^2 A / 2 a
cell).  Every stiffness is >= 0 only for
nu <= 1/3 and cells with nu hx^2 <= hy^2 and nu hy^2 <= hx^2: a square lattice's classical
limit (the same nu = 1/3 as Hrennikoff's plane-stress lattice).  The clamp is a row of
fixed ghost cells whose bushings sit on the clamp line, half a cell from the cells they hold:
the same families with every stiffness doubled (a spring over half the distance).

A free edge leaves the cells beside it half a cell (between their centres and the edge)
without diagonals or edges across: there the x-edges (along a free side) carry the inner
half as inside, bending k_bx / 2 and twist k_tx / 2, plus the outer half strip, which bends
freely (M_y = 0, so k_y = -nu k_x and the energy is (E t^3 / 12) k_x^2 / 2: bending
D (1 - nu^2) hy / (2 hx)) and twists as everywhere (D (1 - nu) hy / hx); the y-edges of the
last column, along the free end, likewise.  Without it the two free side rows miss half of
their Poisson share and the plate is about nu / N_y too soft (-8% at the tip, 8 x 6 cells).

In the plane (which a tool's normal push barely loads) the edges are the plate's membrane
and transverse shear over the cell: axial E t w / s, in-plane shear G t w / s, transverse
shear (5/6) G t w / s (w the edge's length, s the centres' distance) and in-plane rotation
E t w^3 / (12 s); the diagonals carry none of it.  The transverse shear is Mindlin's, not
Kirchhoff's infinite one: it adds (t / h)^2-order compliance, 1e-4 of the bending's here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drake_clamp.physics.beams import shear_modulus_Pa

SHEAR_CORRECTION = 5.0 / 6.0
# Timoshenko & Woinowsky-Krieger, *Theory of Plates and Shells* (2nd ed., 1959), table 23
# (section 35): the centre deflection of a simply supported square plate under a central
# point load P, w = alpha P a^2 / D, alpha = 0.01160 (independent of nu).
SIMPLY_SUPPORTED_SQUARE_CENTRE_COEFFICIENT = 0.01160


def flexural_rigidity_Nm(youngs_modulus_Pa: float, thickness_m: float, poissons_ratio: float) -> float:
    """A plate's D = E t^3 / (12 (1 - nu^2)), N m."""
    return youngs_modulus_Pa * thickness_m**3 / (12.0 * (1.0 - poissons_ratio**2))


def simply_supported_square_centre_compliance_m_per_N(side_m: float, flexural_rigidity: float) -> float:
    """Timoshenko's 0.01160 a^2 / D: the centre deflection per newton of a central point load
    on a simply supported square plate of side a."""
    return SIMPLY_SUPPORTED_SQUARE_CENTRE_COEFFICIENT * side_m**2 / flexural_rigidity


@dataclass(frozen=True)
class LatticeSprings:
    """The bushings' stiffnesses of a grid of rigid plate cells (module docstring): rotational
    in N m/rad, translational in N/m.  ``x_edge``/``y_edge``: (twist, bending, in-plane
    rotation) about the bushing's (normal-direction, edge, plate-normal) axes and (axial,
    in-plane shear, transverse shear) along them; ``diagonal``: bending about the in-plane
    normal to the diagonal."""

    x_edge_torque: tuple[float, float, float]
    x_edge_force: tuple[float, float, float]
    y_edge_torque: tuple[float, float, float]
    y_edge_force: tuple[float, float, float]
    diagonal_bending: float
    x_edge_free_torque: tuple[float, float, float]  # in the rows along a free side edge
    y_edge_free_torque: tuple[float, float, float]  # in the column along the free end


def lattice_springs(youngs_modulus_Pa: float, poissons_ratio: float, thickness_m: float,
                    cell_x_m: float, cell_y_m: float) -> LatticeSprings:
    """The bushings of a cell grid that store Kirchhoff's energy (module docstring)."""
    nu, hx, hy, t, E = poissons_ratio, cell_x_m, cell_y_m, thickness_m, youngs_modulus_Pa
    if nu > 1.0 / 3.0 + 1e-12:
        raise ValueError(f"a cell lattice carries Poisson's ratio up to 1/3, not {nu}")
    if nu * hx**2 > hy**2 * (1 + 1e-12) or nu * hy**2 > hx**2 * (1 + 1e-12):
        raise ValueError(f"cells of {hx:.4g} m by {hy:.4g} m are too elongated for nu = {nu}: "
                         f"the aspect must stay within 1/sqrt(nu) = {1 / math.sqrt(nu):.3g}"
                         if nu > 0 else "")
    D = flexural_rigidity_Nm(E, t, nu)
    G = shear_modulus_Pa(E, nu)
    sd2 = hx**2 + hy**2
    c2, s2 = hx**2 / sd2, hy**2 / sd2
    k_d = nu * D * hx * hy / (2.0 * c2 * s2 * sd2)

    def edge(w, s):
        bending = D * (1.0 - nu * s**2 / w**2) * w / s
        torque = (D * (1.0 - 3.0 * nu) * w / s, bending, E * t * w**3 / (12.0 * s))
        force = (E * t * w / s, G * t * w / s, SHEAR_CORRECTION * G * t * w / s)
        # Beside a free edge: the inner half of the cell as inside, the outer half strip
        # (no diagonals, no edges across) free to bend anticlastically, M = E t^3/12 k, and
        # twisting as everywhere, D (1 - nu) k_xy^2.
        free = (torque[0] / 2 + D * (1.0 - nu) * w / s,
                bending / 2 + D * (1.0 - nu**2) * w / (2.0 * s), torque[2])
        return torque, force, free

    x_torque, x_force, x_free = edge(hy, hx)
    y_torque, y_force, y_free = edge(hx, hy)
    return LatticeSprings(x_torque, x_force, y_torque, y_force, k_d, x_free, y_free)
