"""Drilling thrust and torque on a twist drill, with entry and breakthrough, on plain numbers.

No Drake here (``drake_clamp.systems.drill`` wraps it in a LeafSystem).  SI units at the
interface (m, m/s, rev/min, N, N m); the published formulas below are in the catalogue's
units (mm, mm/rev, N/mm^2), converted inside.

The published model (a manufacturer's, not a peer-reviewed one; see docs/spatial.md, "The
drill"):

* ISCAR, *Rotating Tools* catalogue (2017), User Guide "General - Calculations" (drilling;
  the formulas are labelled, not numbered), for drill diameter D (mm), feed f (mm/rev),
  entering angle kappa = point angle / 2 and specific cutting force k_c (N/mm^2):

      torque        M_c = (f k_c / 1000) (D^2 / 8) sin(kappa) k_m          (N m)
      feed force    F_f = 0.63 (D / 2) f k_c sin(kappa) k_f                (N)

  with the drill-geometry coefficients k_m = k_f = 1 (0.85 for ISCAR's solid carbide drills).
* the specific cutting force from the chip thickness per lip h = (f / 2) sin(kappa) (mm),
  Kienzle's form as the same maker tabulates it (ISCAR *Turning Tools* catalogue (2017),
  "Material groups according to DIN/ISO 513 and VDI 3323": k_c1, the specific cutting force
  for a 1 mm^2 chip 1 mm thick, and m_c):

      k_c = k_c1 h^(-m_c)

  Aluminium wrought alloy, age-hardened ("cured", group 22, about 100 HB: 6061-T6, 2024-T3):
  k_c1 = 800 N/mm^2, m_c = 0.25 (``ALUMINIUM_WROUGHT_AGED``).

Where the model is used: at a catalogue's feed.  Kienzle's constants are fitted on chips
far thicker than a small drill's (turning data, h of tenths of a mm), so the model is used only
where its maker applies it, at a feed a tool maker recommends for the drill and material
(``catalogue_feed_range_m``): Protocutter, "Speed & Feed Rates: Feed Rates Light Metals"
(protocutter.com/feed-rates-light-metals), "Feeds for Drilling", by drill diameter:
0.001-0.003 in/rev up to 1/8 in, 0.002-0.006 to 1/4 in, 0.004-0.010 to 1/2 in, 0.007-0.015
to 1 in, 0.010-0.025 above (the same 0.001 in/rev at the low end up to 1/8 in as the JET
J-2221VS drill press manual's "Feeds for Drilling", which gives 0.001-0.002 in/rev under
1/8 in for all materials).  At 0.001 in/rev the chip per lip is 11 um thick: still below
Kienzle's fitted range, so the thrust is the catalogue's figure at its own feed, not a
validated mechanistic one (docs/spatial.md, "The drill").

Spindle speed n enters through the feed per revolution, f = 60 v_f / n for a feed rate v_f;
the catalogue's formulas have no cutting-speed term of their own.

Entry and breakthrough (geometry, not from the catalogue).  The point is a cone of
half-angle kappa and height L_p = (D/2) / tan(kappa).  With the point's tip at depth z below
the entry surface of a workpiece of thickness t, the lips are in material between the radii

    r_in = clip((z - t) tan(kappa), 0, R),   r_out = clip(z tan(kappa), 0, R),   R = D/2:

the outer corners enter last (z = L_p) and the tip leaves first (z = t), so breakthrough
runs from z = t to z = t + L_p.  The chip thickness is the same along a straight lip, so the
load per unit lip length is uniform: the thrust scales with the engaged lip length,
(r_out - r_in) / R, and the torque with its moment about the axis, (r_out^2 - r_in^2) / R^2.
Both are 1 at full engagement, which gives the catalogue's numbers.  An optional chisel-edge
thrust (``chisel_edge_thrust_fraction`` of the lips' full thrust, over the radii below
``chisel_edge_width_m / 2``; 0 by default, since the catalogue's feed force is the whole
drill's) enters and leaves first, by the same geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def _check(name, value, low=None, high=None, low_open=True, high_open=True):
    """Raises ValueError naming ``name`` unless ``value`` is finite and within the bounds
    (open unless ``low_open`` / ``high_open`` is False)."""
    value = float(value)
    ok = math.isfinite(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value < high if high_open else value <= high
    if not ok:
        bounds = []
        if low is not None:
            bounds.append(f"{'>' if low_open else '>='} {low}")
        if high is not None:
            bounds.append(f"{'<' if high_open else '<='} {high}")
        raise ValueError(f"{name} must be finite and {' and '.join(bounds)} (got {value})")


@dataclass(frozen=True)
class DrillMaterial:
    """A workpiece material's Kienzle constants: ``kc1_N_per_mm2`` (the specific cutting
    force for a 1 mm thick chip) and ``mc`` (the exponent of the chip thickness)."""

    name: str
    kc1_N_per_mm2: float
    mc: float

    def __post_init__(self):
        _check("material.kc1_N_per_mm2", self.kc1_N_per_mm2, low=0.0)
        _check("material.mc", self.mc, low=0.0, high=1.0, low_open=False)

    def specific_cutting_force_N_per_mm2(self, chip_thickness_mm: float) -> float:
        """k_c = k_c1 h^(-m_c) at the chip thickness ``chip_thickness_mm`` h > 0 (mm)."""
        if not chip_thickness_mm > 0:
            raise ValueError(f"chip_thickness_mm must be > 0 (got {chip_thickness_mm})")
        return self.kc1_N_per_mm2 * chip_thickness_mm ** (-self.mc)


# ISCAR Turning Tools catalogue (2017), material groups per DIN/ISO 513 and VDI 3323, no. 22.
ALUMINIUM_WROUGHT_AGED = DrillMaterial(
    "aluminium wrought alloy, age-hardened (VDI 3323 group 22: 6061-T6, 2024-T3)", 800.0, 0.25)


THRUST_MODEL_SOURCE = (
    "ISCAR Rotating Tools catalogue (2017), User Guide 'General - Calculations' (drilling: "
    "F_f = 0.63 (D/2) f k_c sin kappa); k_c = k_c1 h^-m_c, ISCAR Turning Tools catalogue "
    "(2017), VDI 3323 group 22 (k_c1 800 N/mm^2, m_c 0.25); at a feed within Protocutter's "
    "'Feeds for Drilling' (light metals)")

_INCH = 0.0254
# Protocutter, "Feed Rates Light Metals", "Feeds for Drilling": (largest drill diameter,
# feed range), inches and inches per revolution.
_LIGHT_METAL_FEEDS_IN = ((0.125, (0.001, 0.003)), (0.250, (0.002, 0.006)),
                         (0.500, (0.004, 0.010)), (1.00, (0.007, 0.015)),
                         (math.inf, (0.010, 0.025)))


def catalogue_feed_range_m(diameter_m: float) -> tuple[float, float]:
    """(lowest, highest) feed per revolution (m/rev) a tool maker recommends for drilling
    light metals with a drill of ``diameter_m`` (module docstring: Protocutter's table)."""
    _check("diameter_m", diameter_m, low=0.0)
    for largest_in, (low, high) in _LIGHT_METAL_FEEDS_IN:
        if diameter_m <= largest_in * _INCH + 1e-12:
            return low * _INCH, high * _INCH
    raise AssertionError("unreachable: the table ends at infinity")


@dataclass(frozen=True)
class DrillParameters:
    """A twist drill and the plate it goes through.

    ``diameter_m`` D; ``point_angle_deg`` (118 for a general-purpose twist drill; kappa is
    half of it); ``spindle_speed_rpm`` n (rev/min); ``workpiece_thickness_m`` t (the default
    is the thesis beam's 3.15 mm); ``material``; ``torque_factor`` k_m and ``thrust_factor``
    k_f, the catalogue's drill-geometry coefficients; ``chisel_edge_width_m`` and
    ``chisel_edge_thrust_fraction``, the optional chisel-edge thrust (module docstring).
    Raises ValueError naming the parameter that is out of range."""

    diameter_m: float = 0.006
    point_angle_deg: float = 118.0
    spindle_speed_rpm: float = 3000.0
    workpiece_thickness_m: float = 0.00315
    material: DrillMaterial = field(default=ALUMINIUM_WROUGHT_AGED)
    torque_factor: float = 1.0
    thrust_factor: float = 1.0
    chisel_edge_width_m: float = 0.0
    chisel_edge_thrust_fraction: float = 0.0

    def __post_init__(self):
        _check("diameter_m", self.diameter_m, low=0.0, high=0.1)
        _check("point_angle_deg", self.point_angle_deg, low=0.0, high=180.0)
        _check("spindle_speed_rpm", self.spindle_speed_rpm, low=0.0)
        _check("workpiece_thickness_m", self.workpiece_thickness_m, low=0.0)
        _check("torque_factor", self.torque_factor, low=0.0)
        _check("thrust_factor", self.thrust_factor, low=0.0)
        _check("chisel_edge_width_m", self.chisel_edge_width_m, low=0.0,
               high=self.diameter_m, low_open=False, high_open=True)
        _check("chisel_edge_thrust_fraction", self.chisel_edge_thrust_fraction, low=0.0,
               low_open=False)
        if self.chisel_edge_thrust_fraction > 0 and self.chisel_edge_width_m == 0:
            raise ValueError("chisel_edge_width_m must be > 0 when "
                             "chisel_edge_thrust_fraction is > 0")
        if not isinstance(self.material, DrillMaterial):
            raise ValueError(f"material must be a DrillMaterial (got {self.material!r})")

    @property
    def radius_m(self) -> float:
        return self.diameter_m / 2

    @property
    def entering_angle_rad(self) -> float:
        """kappa, half the point angle (rad)."""
        return math.radians(self.point_angle_deg) / 2

    @property
    def point_length_m(self) -> float:
        """L_p = (D/2) / tan(kappa): the cone's height, over which the lips enter and exit."""
        return self.radius_m / math.tan(self.entering_angle_rad)

    @property
    def exit_depth_m(self) -> float:
        """The tip's depth at which the last of the lips leaves the plate, t + L_p."""
        return self.workpiece_thickness_m + self.point_length_m

    def feed_per_rev_m(self, feed_rate_m_per_s: float) -> float:
        """f = 60 v_f / n (m/rev) for the feed rate ``feed_rate_m_per_s`` v_f."""
        return 60.0 * feed_rate_m_per_s / self.spindle_speed_rpm


def full_engagement_wrench(params: DrillParameters, feed_per_rev_m: float) -> np.ndarray:
    """[F_f N, M_c N m], the catalogue's thrust and torque with the whole lips in the cut, at
    the feed ``feed_per_rev_m`` (m/rev; 0 or less gives zeros: a drill that does not advance
    cuts no chip)."""
    if feed_per_rev_m <= 0:
        return np.zeros(2)
    f_mm = feed_per_rev_m * 1e3
    d_mm = params.diameter_m * 1e3
    sin_k = math.sin(params.entering_angle_rad)
    kc = params.material.specific_cutting_force_N_per_mm2(f_mm / 2 * sin_k)
    torque = (f_mm * kc / 1000) * (d_mm**2 / 8) * sin_k * params.torque_factor
    thrust = 0.63 * (d_mm / 2) * f_mm * kc * sin_k * params.thrust_factor
    return np.array([thrust, torque])


def engaged_radii(params: DrillParameters, depth_m: float) -> tuple[float, float]:
    """(r_in, r_out) (m): the lips are in material between these radii with the tip at
    ``depth_m`` below the entry surface (negative: above it); r_in = r_out when none is."""
    R, tan_k = params.radius_m, math.tan(params.entering_angle_rad)
    r_out = min(max(depth_m * tan_k, 0.0), R)
    r_in = min(max((depth_m - params.workpiece_thickness_m) * tan_k, 0.0), R)
    return r_in, r_out


def engagement(params: DrillParameters, depth_m: float) -> tuple[float, float, float]:
    """(thrust, torque, chisel) fractions in [0, 1] at the tip's depth ``depth_m``: the
    engaged lip length (r_out - r_in) / R, its moment (r_out^2 - r_in^2) / R^2, and the
    engaged share of the chisel edge's radii (0 without a chisel edge)."""
    r_in, r_out = engaged_radii(params, depth_m)
    R = params.radius_m
    chisel = 0.0
    if params.chisel_edge_width_m > 0:
        c = params.chisel_edge_width_m / 2
        chisel = max(min(r_out, c) - min(r_in, c), 0.0) / c
    return (r_out - r_in) / R, (r_out**2 - r_in**2) / R**2, chisel


def drill_wrench(params: DrillParameters, depth_m: float, feed_rate_m_per_s: float) -> np.ndarray:
    """[F_thrust N, T_spindle N m] on the drill from the plate, as magnitudes (the thrust
    opposes the feed, the torque the spindle's rotation), with the tip at ``depth_m`` below
    the entry surface, feeding at ``feed_rate_m_per_s`` (m/s, + into the plate) at the
    parameters' spindle speed."""
    full = full_engagement_wrench(params, params.feed_per_rev_m(feed_rate_m_per_s))
    thrust_share, torque_share, chisel_share = engagement(params, depth_m)
    thrust = full[0] * (thrust_share + params.chisel_edge_thrust_fraction * chisel_share)
    return np.array([thrust, full[1] * torque_share])
