"""The registry of methods: every interaction controller, replay method and pose-map method,
one record each.

Experiments, the report, the sweep and the hardware commands look a method up here by its
name (the name the CLI takes and the JSON files carry) and read what they need from its
record: the scenario section of its config, the ``add_*`` function that wires it into a
``DiagramBuilder`` beside the station, its label, its colour in plots.  Nothing outside this
module branches on a method's name.

* **Interaction controllers** (``INTERACTIONS``): a controller LeafSystem that moves the arm
  in steps on the position interface until it reaches the force target, fails, or runs out
  of time (``experiments.interaction.run_interaction``).  ``heuristic`` is Algorithms 1/2
  (``systems/heuristic.py``), ``stiffness`` Algorithm 3 with its Kalman-filter estimator
  (``systems/stiffness.py``).
* **Replay methods** (``REPLAYS``): a sigmoid force profile run at a speed on the velocity
  interface (``experiments.control``): ``map``, the pose map's joint trajectory tracked on
  the joint sensor (``systems/pose_map_source.py``); ``admittance``, the admittance controller
  on the wrench error (``systems/admittance.py``); ``map_admittance``, both.
* **Pose-map methods** (``MAPS``): how a pose map is learned and which trajectory source
  replays it: ``loess`` (chapter 3, one location) and ``gp`` (chapter 5, force and location).
* **Chapter 4's setups** (``CAMPAIGN_SETUPS``): the rows of Table 4.2, each an interaction
  controller with its variant, its estimator's start and probes per joint
  (``experiments.chapter4``).
* **Control-comparison cases** (``CONTROL_CASES``): where ``compare-control`` clamps
  (``experiments.control``): ``learned``, ``unmeasured`` and ``shifted``; the ``showcase``
  case and replay method (``showcase``) are the run ``compare-control`` shows in Meshcat.
* **Drilling methods** (``DRILLS``): how the spatial clamp is held while a drill goes
  through the panel (``experiments.drill_through``): ``hold``, the finished clamp's last
  command; ``admittance``, the admittance on the three forces
  (``systems/spatial_admittance.py``) through the clamp's learned stiffness.

A new interaction controller is one module in ``systems/`` (its LeafSystem, a subclass of
``StepMachineController``, and its ``add_*_controller`` function), its config section in
the scenario, and one ``InteractionMethod`` entry here.

The registry imports downward only: ``learning``, ``systems`` and ``drake_clamp.diagnosis``
(the failure advice its interaction records carry), never ``experiments``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

from drake_clamp.diagnosis import explain_heuristic_failure, explain_stiffness_failure
from drake_clamp.errors import UserError
from drake_clamp.learning.map_file import GpMethod, LoessMethod, PoseMapMethod
from drake_clamp.systems.heuristic import add_heuristic_controller
from drake_clamp.systems.pose_map_source import GpPoseMapTrajectorySource, PoseMapTrajectorySource
from drake_clamp.systems.step_machine import InteractionHandles
from drake_clamp.systems.stiffness import add_stiffness_controller


class UnknownMethodError(UserError):
    """A method name the registry does not hold (a user error: one line, exit status 2)."""


@dataclass(frozen=True)
class InteractionMethod:
    """A controlled interaction (a controller run until it finishes).

    ``name``: the CLI's ``--algorithm`` value and the JSON's ``algorithm``; ``label`` for
    titles; ``section``: the scenario section of its config (``scenario.<section>``);
    ``add(builder, station, config, safety) -> InteractionHandles`` wires it to a station on
    the position interface; ``increment_field``: the dotted scenario field of its increment
    (chapter 4's Table 4.2 cells), and ``increment_sets_force`` whether that increment is a
    force step dF_z (else a distance, whose dF_z is measured); ``variant_field``: the field
    that picks its variant, if it has variants; ``figure``: the thesis's figure of one of its
    trials; ``estimates_stiffness``: it runs a stiffness estimator (its handles hold it);
    ``explain_failure(reason, counters, rows, trace, command, scenario) -> str``: one line on
    why a failed run stopped and which scenario field to change (``drake_clamp.diagnosis``)."""

    name: str
    label: str
    section: str
    add: Callable[..., InteractionHandles]
    explain_failure: Callable[..., str]
    increment_field: str
    increment_sets_force: bool
    figure: str
    color: str
    variant_field: str | None = None
    estimates_stiffness: bool = False

    def config(self, scenario):
        """This method's config section of ``scenario``."""
        return getattr(scenario, self.section)

    def title(self, scenario) -> str:
        """The label with the scenario's variant: ``Stiffness-based (joint-by-joint)``."""
        if self.variant_field is None:
            return self.label
        variant = getattr(self.config(scenario), self.variant_field.split(".")[-1])
        return f"{self.label} ({variant.replace('_', '-')})"


@dataclass(frozen=True)
class ReplayMethod:
    """A force profile run at a speed on the velocity interface.  ``follows_map``: the pose
    map's joint velocities drive the arm (tracked on the joint sensor unless the admittance
    runs too); ``admittance``: the admittance controller acts on the wrench error (with the
    map as its feed-forward when ``follows_map``)."""

    name: str
    label: str
    color: str
    follows_map: bool
    admittance: bool
    showcase: bool = False  # the one compare-control shows in Meshcat (``showcase``)


@dataclass(frozen=True)
class MapMethod:
    """A pose-map method: ``name`` (``fit --method`` and the map file's ``method``),
    ``label``, the trajectory source that replays its map (``source``) and how a map file
    fits, stores and evaluates it (``file``, Drake-free: ``learning.map_file``)."""

    name: str
    label: str
    source: type
    file: type[PoseMapMethod]


@dataclass(frozen=True)
class DrillMethod:
    """How the clamp is held while the drill goes through: ``feedback`` engages the
    admittance (on the forces) at the clamp's end; without it the arm holds the clamp's last command."""

    name: str
    label: str
    color: str
    feedback: bool


HEURISTIC = InteractionMethod(
    name="heuristic", label="Heuristic", section="heuristic", add=add_heuristic_controller,
    explain_failure=explain_heuristic_failure,
    increment_field="heuristic.increment_m", increment_sets_force=False, figure="4.4",
    color="C3")
STIFFNESS = InteractionMethod(
    name="stiffness", label="Stiffness-based", section="stiffness", add=add_stiffness_controller,
    explain_failure=explain_stiffness_failure,
    increment_field="stiffness.normal_force_increment_N", increment_sets_force=True,
    figure="4.5", color="C0", variant_field="stiffness.variant", estimates_stiffness=True)
INTERACTIONS = {m.name: m for m in (HEURISTIC, STIFFNESS)}

REPLAYS = {m.name: m for m in (
    ReplayMethod("map", "map replay", "C1", follows_map=True, admittance=False),
    ReplayMethod("admittance", "admittance", "C4", follows_map=False, admittance=True),
    ReplayMethod("map_admittance", "map + admittance", "C2", follows_map=True, admittance=True,
                 showcase=True))}

LOESS = MapMethod(LoessMethod.name, "LOESS", PoseMapTrajectorySource, LoessMethod)
GP = MapMethod(GpMethod.name, "GP", GpPoseMapTrajectorySource, GpMethod)
MAPS = {m.name: m for m in (LOESS, GP)}

class CampaignSetup(NamedTuple):
    """A setup of chapter 4's campaign (a group of Table 4.2's rows): the interaction
    controller ``algorithm`` (``INTERACTIONS``) in its ``variant``, with its estimator's
    ``start`` and ``probes_per_joint`` (None for a controller without an estimator)."""

    algorithm: str
    variant: str
    start: str | None
    probes_per_joint: int | None


# The heuristic; Algorithm 3 as written; ours, synchronized, from the thesis's twelve probes,
# from six (one +/- pair per joint, enough for the matrix filter's least squares) and from the
# model with no probes.  The first is the heuristic's (its cells are distances).
CAMPAIGN_SETUPS = (CampaignSetup(HEURISTIC.name, "as_written", None, None),
                   CampaignSetup(STIFFNESS.name, "joint_by_joint", "probes", 2),
                   CampaignSetup(STIFFNESS.name, "synchronized", "probes", 2),
                   CampaignSetup(STIFFNESS.name, "synchronized", "probes", 1),
                   CampaignSetup(STIFFNESS.name, "synchronized", "model", 0))


@dataclass(frozen=True)
class ControlCaseKind:
    """A case of the control comparison (``experiments.control.ControlCase`` is one built):
    ``name`` (the JSON's ``case``), ``label``; ``showcase``: the case whose run
    ``compare-control`` shows in Meshcat (``showcase``)."""

    name: str
    label: str
    showcase: bool = False


LEARNED = ControlCaseKind("learned", "where the map was learned")
UNMEASURED = ControlCaseKind("unmeasured", "where nothing was measured (the GP map)",
                             showcase=True)
SHIFTED = ControlCaseKind("shifted", "the learned map at a shifted contact")
CONTROL_CASES = {c.name: c for c in (LEARNED, UNMEASURED, SHIFTED)}

DRILLS = {m.name: m for m in (
    DrillMethod("hold", "held still", "tab:gray", feedback=False),
    DrillMethod("admittance", "force admittance", "tab:blue", feedback=True))}


def _lookup(table: dict, kind: str, name: str):
    try:
        return table[name]
    except KeyError:
        raise UnknownMethodError(f"unknown {kind} {name!r}: one of "
                                 f"{', '.join(table)}") from None


def interaction(name: str) -> InteractionMethod:
    """The interaction controller called ``name`` (``heuristic``, ``stiffness``)."""
    return _lookup(INTERACTIONS, "interaction controller", name)


def replay_method(name: str) -> ReplayMethod:
    """The replay method called ``name`` (``map``, ``admittance``, ``map_admittance``)."""
    return _lookup(REPLAYS, "replay method", name)


def map_method(name: str) -> MapMethod:
    """The pose-map method called ``name`` (``loess``, ``gp``)."""
    return _lookup(MAPS, "pose-map method", name)


def drill_method(name: str) -> DrillMethod:
    """The drilling method called ``name`` (``hold``, ``admittance``)."""
    return _lookup(DRILLS, "drilling method", name)


def showcase() -> tuple[ReplayMethod, ControlCaseKind]:
    """The replay method and the case of the run ``compare-control`` shows in Meshcat
    (``control.html``): its fastest acceptable map + admittance run where nothing was
    measured."""
    return (next(m for m in REPLAYS.values() if m.showcase),
            next(c for c in CONTROL_CASES.values() if c.showcase))


def color(name: str) -> str:
    """The plot colour of the interaction or replay method called ``name``."""
    return {**INTERACTIONS, **REPLAYS}[name].color
