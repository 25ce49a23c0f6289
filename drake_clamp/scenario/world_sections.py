"""The world: the true station, drawn about the nominal one from tolerances.

The station sections (``station:``) are the *nominal* station, what a lab has from drawings,
datasheets and its own calibration; every controller, estimator, prior mean, model start and
inverse kinematics reads them.  ``world:`` says how far the *true* station, the one the
physics simulates, may lie from it: one draw per ``world.seed``, each parameter uniform
within +/- its tolerance (a tolerance is a bound, not a standard deviation).
``drake_clamp.scenario.world.draw_world`` makes the draw; only the station factory reads it.
``tolerances: none`` (the default) is the nominal station itself, today's figures.

The section sits in the station's (``station.world``), so ``--set`` and sweeps reach it
(``--set station.world.tolerances=published --set station.world.seed=3``) and every run of a
scenario is on its world without a caller passing one; a learner that reads
``scenario.station`` sees the tolerances and the seed, never the drawn values, which only
``draw_world`` makes (called by the station factory, and by the reports).  The constraints
against the nominal station (a tolerance under half its value) are ``StationConfig.check``'s.
"""

# no "from __future__ import annotations": Drake's YAML reads the real types
from dataclasses import dataclass

from drake_clamp.scenario.fields import choice, integer, non_negative

WORLD_TOLERANCES = ("none", "published")


@dataclass
class WorldConfig:
    """How the true station is drawn about the nominal one (``tolerances: published``), or
    not at all (``none``: the true station is the nominal one).

    Each tolerance, with its source:

    * ``beam_thickness_tolerance_m``, ``beam_width_tolerance_m``: +/- 0.1 mm.  The beam is
      6061-T6 flat bar, 18.9 x 3.15 mm; the Aluminum Association's *Aluminum Standards and
      Data* (ANSI H35.2 dimensional tolerances for mill products) allows about
      +/- 0.1-0.2 mm on a bar of this size; the smaller end is taken, a bar measured with
      calipers at delivery.
    * ``youngs_modulus_tolerance_fraction``: +/- 2%.  Handbooks give 68.9 GPa (ASM, MatWeb)
      and 69.6 GPa (MMPDS's 10.1 Msi) for 6061-T6; lots differ by about as much again.
    * ``mount_stiffness_tolerance_fraction``: +/- 20%.  No published figure: the mount's
      axial spring is the lab's fit to one stiffness measurement (thesis 3.1.1, 0.18 N/mm at
      the beam), and a bolted clamp's stiffness changes with its preload by this order.
      Our assumption.
    * ``clamp_length_tolerance_m``: +/- 1 mm: the clamped length is set by hand against a
      rule with millimetre marks.  Our assumption.
    * ``guide_position_tolerance_m``: +/- 1 mm: where the tool guide really sits on the beam
      against the nominal X_w, the same rule (the trial variation's re-clamping,
      ``variation.contact_location_tolerance_m``, comes on top, trial by trial).  Our
      assumption.
    * ``servo_stiffness_tolerance_fraction``: +/- 5% per joint.  The joints' stiffnesses are
      the lab's own calibration (thesis appendix B: 5.17 and 6.30 N/mm at the tool, each
      from one load-deflection fit); Kinova publishes none.  5% is the scatter such a fit
      has between repeated measurements.  Our assumption.
    """

    tolerances: str = choice(WORLD_TOLERANCES, "none")
    seed: int = integer(0, minimum=0)
    beam_thickness_tolerance_m: float = non_negative(1.0e-4)
    beam_width_tolerance_m: float = non_negative(1.0e-4)
    youngs_modulus_tolerance_fraction: float = non_negative(0.02)
    mount_stiffness_tolerance_fraction: float = non_negative(0.20)
    clamp_length_tolerance_m: float = non_negative(1.0e-3)
    guide_position_tolerance_m: float = non_negative(1.0e-3)
    servo_stiffness_tolerance_fraction: float = non_negative(0.05)
