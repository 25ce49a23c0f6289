"""The real arm's section of a scenario (``robot:``): how ``learn --robot lcm`` and
``replay --robot lcm`` reach a Kinova Gen2 arm over Drake's LCM protocol, and what the
simulated driver (``drake-clamp sim-driver``) publishes.  ``drake_clamp.station.kinova``
reads it."""


# no "from __future__ import annotations": Drake's YAML reads the real types
from dataclasses import dataclass

from drake_clamp.scenario.fields import (ScenarioError, integer, non_negative, positive, signed,
                                         text)

# The tool's weight and the contact point, from the station's model (models/mico_planar.sdf):
# the 3D-printed tool, 40 g, 60 mm long, its centre of mass half-way along it.
TOOL_MASS_KG = 0.040
TOOL_LENGTH_M = 0.060


@dataclass
class RobotConfig:
    """A Kinova Gen2 (MICO) arm behind Drake's Kinova LCM driver, and its F/T sensor.

    The bus: ``lcm_url`` (LCM's own default URL; ``?ttl=0`` keeps the multicast on this
    machine), ``command_channel`` and ``status_channel`` (the driver's ``lcmt_jaco_command``
    and ``lcmt_jaco_status``, Drake's names), ``ft_channel`` (``lcmt_force_torque`` from the
    F/T sensor's publisher; no standard name exists, so it is ours).

    The joints: the arm has ``num_joints`` (MICO: 6) and ``num_fingers`` (MICO: 2); the
    station's three joints (shoulder, elbow, wrist pitch) are the arm's joints
    ``station_joints`` (1-based: MICO joints 2, 3 and 5); the others are commanded zero
    velocity, so they hold the angles they had at the start.  Angles: station angle =
    ``joint_signs`` x arm angle (rad, as the driver reports it) + ``joint_offsets_rad``,
    per station joint.  Kinova's angle zeros and directions differ from the planar model's
    (every link along +x at zero); the identity default is right for ``sim-driver``, and on
    an arm a user sets the mapping once so that the seated pose reads as the model's seat
    (``start_tolerance_rad`` refuses a run where it does not).

    The F/T sensor (``lcmt_force_torque``, ATI's convention: the force and moment the tool
    applies to the sensor's tool side, at the sensor frame S's origin, in S).  S has its z
    along the tool axis, out of the tool; ``contact_position_m`` is the tool-contact frame
    T's origin in S and ``sensor_to_contact_rpy_rad`` the rotation R_ST (roll, pitch, yaw:
    a sensor mounted turned about the tool axis has a yaw).  The tool's weight,
    ``tool_mass_kg`` at ``tool_center_of_mass_m`` (in S), is removed from every reading at
    the arm's measured pose; the defaults are the station model's 40 g tool, 60 mm long.
    ``out_of_plane_fraction``: the mounting check (``kinova.systems.ForceTorqueReader``):
    the arm clamps in its plane, so after the tare a reading whose load out of it, |F_y|,
    is over 0.5 N (eight standard deviations of the sensor's noise) plus this fraction of
    the load in it stops the run, naming ``sensor_to_contact_rpy_rad``.  0.2: a mounting
    turned about the tool axis or tilted about its x by more than asin(0.2) = 11.5 deg
    from the one given; a workpiece aligned with the arm's plane by eye is within a few
    degrees of it (our choice).  What it cannot see, and why: a mounting off by 180 deg
    about the tool axis or tilted in the plane (it leaves the load in the plane), a wrong
    ``contact_position_m`` (it moves T_y only), and a wrong tool mass or centre of mass:
    the tare removes the weight at the seat, and its change as the tool turns over a clamp
    is mixed with the contact's load.  It is small: the tool turns 0.21 rad over the
    heuristic's clamp to 10 N, so 40 g too much or too little moves F_z by m g 0.21 =
    82 mN there, 0.8% of the target (17 mN at 2 N, measured in tests/test_lcm_bridge.py).
    Set the mounting from the sensor's drawing; the driver (``sim-driver``) places its
    sensor by these fields.

    Safety: ``start_tolerance_rad``: the largest difference, on any station joint, between
    the arm's first reported pose and the seated pose at ``station.tool_location_m``; more
    is refused before anything moves (0.02 rad is about 10 mm at the tool).
    ``late_message_s`` and ``stream_timeout_s``: the streams' watchdog
    (``station.kinova.watchdog``), by the wall clock.  A status or F/T message more than
    ``late_message_s`` after the one before is late: counted (``late_messages`` in the
    run's JSON) and ridden through, the last command held (the interface streams the
    position interface's generator, whose velocities depend on the set-point, not on the
    message).  0.05 s: about the longest gap the run's own watchdog saw on this 2-core
    machine with nothing added beside the driver and the client (41 and 53 ms in two
    minute-long runs: 0 and 2 late messages of about 12,000; the machine was shared with
    other work, so not idle), against 324 of 11,000 with two busy processes beside them
    (docs/hardware.md, ``examples/stream_timing.py``), so a late message is one a load
    made.  No new message for longer than ``stream_timeout_s``: the stream is lost, the
    run stops and commands zero velocity (``stopped_on_stream_loss``).  0.15 s, from
    what blind motion does to the workpiece: at 1x a clamp moves its joints at about 8
    mrad/s, and the station's K_m at the seat (``reference_joint_stiffness``, the thesis
    beam at 415 mm) has row norms of 176 N/rad (F_z), 4916 N/rad (F_x) and 70 N m/rad
    (T_y): moving blind in the worst direction adds 1.4 mN of F_z, 39 mN of F_x and 0.56
    mN m of T_y per ms.  Our budget is a fifth of each safety limit past the point where
    the safety stop would have stopped the run (6 N, 6 N, 0.2 N m at the defaults; a run
    so stopped still ends under a quarter of the Mini45's calibrated range, which the
    limits are well inside of): F_x's 6 N in 153 ms is the tightest (T_y's in 356 ms,
    F_z's in 4.3 s).  Over a clamp to 10 N the F_x row changes by about 2% and the F_z
    row by up to 87% (docs/chapter4.md), which leaves F_x's the tightest.  Along the
    clamp's own path (K_m^-1 along F_z) 150 ms at 8 mrad/s adds 27 mN of F_z, under half
    a count of the sensor.  It is 1.7 times the longest gap measured with two busy
    processes beside the driver and the client (68, 88 and 55 ms in three runs, the last
    the full 10 N run).  The figures
    are for 1x: a replay at s x moves s times as far per ms.  ``connect_timeout_s``: how
    long to wait for the first status and F/T messages before refusing to start."""

    lcm_url: str = text("udpm://239.255.76.67:7667?ttl=0")
    command_channel: str = text("KINOVA_JACO_COMMAND")
    status_channel: str = text("KINOVA_JACO_STATUS")
    ft_channel: str = text("FT_SENSOR")
    num_joints: int = integer(6, minimum=3)
    num_fingers: int = integer(2, minimum=0)
    station_joints: list[int] = integer(minimum=1, factory=lambda: [2, 3, 5],
                                        length3=", one arm joint per station joint")
    joint_signs: list[float] = signed(factory=lambda: [1.0, 1.0, 1.0],
                                      length3=", one per station joint")
    joint_offsets_rad: list[float] = signed(factory=lambda: [0.0, 0.0, 0.0],
                                            length3=", one per station joint")
    tool_mass_kg: float = non_negative(TOOL_MASS_KG)
    tool_center_of_mass_m: list[float] = signed(
        factory=lambda: [0.0, 0.0, TOOL_LENGTH_M / 2], length3=": x, y, z in the sensor frame")
    contact_position_m: list[float] = signed(
        factory=lambda: [0.0, 0.0, TOOL_LENGTH_M], length3=": x, y, z in the sensor frame")
    sensor_to_contact_rpy_rad: list[float] = signed(
        factory=lambda: [0.0, 0.0, 0.0], length3=": roll, pitch, yaw")
    out_of_plane_fraction: float = non_negative(0.2)
    start_tolerance_rad: float = positive(0.02)
    late_message_s: float = positive(0.05)
    stream_timeout_s: float = positive(0.15)
    connect_timeout_s: float = positive(2.0)

    def check(self, scenario, prefix: str) -> None:
        joints = self.station_joints
        if len(set(joints)) != 3:
            raise ScenarioError(f"{prefix}station_joints", f"must name 3 different joints (got {joints})")
        if max(joints) > self.num_joints:
            raise ScenarioError(f"{prefix}station_joints",
                                f"joint {max(joints)} is beyond the arm's {self.num_joints} joints")
        if self.late_message_s >= self.stream_timeout_s:
            raise ScenarioError(f"{prefix}late_message_s",
                                f"{self.late_message_s} s must be below {prefix}stream_timeout_s "
                                f"= {self.stream_timeout_s} s (a late message comes before the "
                                "stream is lost)")
        if any(abs(abs(s) - 1.0) > 1e-12 for s in self.joint_signs):
            raise ScenarioError(f"{prefix}joint_signs", f"each must be 1 or -1 (got {self.joint_signs})")

