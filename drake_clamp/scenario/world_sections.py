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
    * ``link_length_tolerance_m``: +/- 0.5 mm on each of the upper arm (290 mm), the forearm
      (200 mm) and the wrist-to-flange segment (160 mm): ISO 2768-1's general tolerance,
      class m, for lengths of 120-400 mm (Kinova publishes nominal lengths only).
    * ``joint_zero_offset_tolerance_rad``: +/- 3.5 mrad (0.2 deg) per joint, the angle the
      arm reports against its true angle (its encoder's zero).  Kinova publishes no
      tolerance on the zeros it sets at the factory.  Our assumption: 0.2 deg at each of the
      three joints moves the tool by up to about 5 mm at its 0.65 m reach, what a lab would
      see when it seats the tool on its guide by hand, so larger offsets would have been
      found and corrected.
    * ``sensor_mounting_tolerance_rad``: +/- 2.5 mrad, the F/T sensor's measuring axes
      against the tool's axis, about y: the play of the doweled adapter plate plus the
      squareness of the 3D-printed tool's flange (about 0.1 mm over 40 mm).  Our assumption
      from that geometry; ATI gives the sensor's own axes, not the assembly's.
    * ``tool_mass_tolerance_fraction``: +/- 10% of the tool's 40 g: a 3D-printed part's
      infill and wall thickness scatter its mass by this order, and the lab's model takes
      its mass from CAD.  Our assumption.  (The tare removes the tool's weight at the start;
      what remains is the gravity compensation's model error as the wrist turns.)

    The spatial station (``station.kind: spatial``) draws its own world from the same
    section, on a random stream of its own: the panel's thickness
    (``panel_thickness_tolerance_m``: +/- 0.1 mm, ANSI H35.2's tolerance for 6061 sheet of
    0.125 in, +/- 0.0045 in, on the 3.15 mm panel), its modulus
    (``youngs_modulus_tolerance_fraction``, the same alloy), its cantilevered length
    (``clamp_length_tolerance_m``: the clamped edge set by hand against the same rule), each
    of the six servos' stiffnesses (``servo_stiffness_tolerance_fraction``) and the six
    joints' zero offsets (``joint_zero_offset_tolerance_rad``).  Not drawn there yet: the
    six-joint arm's link lengths, the F/T sensor's mounting and the tool's mass.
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
    link_length_tolerance_m: float = non_negative(5.0e-4)
    joint_zero_offset_tolerance_rad: float = non_negative(3.5e-3)
    sensor_mounting_tolerance_rad: float = non_negative(2.5e-3)
    tool_mass_tolerance_fraction: float = non_negative(0.10)
    panel_thickness_tolerance_m: float = non_negative(1.0e-4)
