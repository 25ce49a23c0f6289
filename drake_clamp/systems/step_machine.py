"""What the two controlled-interaction controllers share: a step machine that runs once per
command period, waits for each move to travel and settle, stops on hard limits, and
publishes its commanded angles and last record from its discrete state.

The codes in the state (``Phase``, ``StepKind``, ``Failure``) are defined once, in
``drake_clamp.learning.record``, and re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from drake_clamp.learning.record import NO_RECORD, Failure, Phase, StepKind  # noqa: F401
from drake_clamp.systems.safety import bounded_channels, safety_violation

# The fields every controller's ``machine`` state starts with.
MACHINE_FIELDS = ("phase", "decide_at", "failure", "kind")
_FINISHED = (int(Phase.DONE), int(Phase.FAILED))
_WAITING, _SETTLING = int(Phase.WAITING), int(Phase.SETTLING)


class StepMachineController(LeafSystem):
    """Base of the controllers: inputs ``joint_position_measured`` (rad) and
    ``wrench_measured`` ([F_z, F_x, T_y] in N, N, N m, tool-contact frame); outputs
    ``joint_position_command`` (rad) and ``record`` (``drake_clamp.systems.records.Record``),
    each a discrete state group.

    Discrete state, all initialized at construction: ``machine`` (a ``namedview``, the
    subclass's ``State``: ``phase`` (Phase), ``decide_at`` (s), ``failure`` (Failure),
    ``kind`` (StepKind of the move under way), then the subclass's own fields; zero but where
    ``machine_defaults`` says), the commanded angles (``initial_position``, rad) and the last
    record (none yet).  ``safety`` (``SafetyConfig``) is the safety stop, one set of limits
    shared by every controller.

    ``joints`` and ``wrench_size`` size the inputs (the planar station's 3 and 3; the
    spatial station's 6 joints and six-axis wrench [F_x, F_y, F_z, T_x, T_y, T_z], whose
    safety stop reads ``bounded_channels``); ``record=False`` declares no ``record`` state
    or port (the spatial clamp, whose settled points do not fit the planar record).

    .. pydrake_system::

        name: StepMachineController
        input_ports:
        - joint_position_measured
        - wrench_measured
        output_ports:
        - joint_position_command
        - record (unless declared without)
    """

    State: type  # namedview of the machine group; its fields start with MACHINE_FIELDS

    def __init__(self, config, safety, period_s: float, initial_position,
                 machine_defaults: dict | None = None, joints: int = 3, wrench_size: int = 3,
                 record: bool = True):
        super().__init__()
        self._config = config
        self._safety = safety
        self._connection = None
        self._planar_wrench = wrench_size == 3
        self._q_in = self.DeclareVectorInputPort("joint_position_measured", joints)
        self._wrench_in = self.DeclareVectorInputPort("wrench_measured", wrench_size)
        machine = self.State.Zero()
        for name, value in (machine_defaults or {}).items():
            setattr(machine, name, value)
        self._machine = self.DeclareDiscreteState(np.asarray(machine[:], dtype=float))
        self._command = self.DeclareDiscreteState(np.asarray(initial_position, dtype=float))
        self._record = self.DeclareDiscreteState(NO_RECORD) if record else None
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("joint_position_command", self._command)
        if record:
            self.DeclareStateOutputPort("record", self._record)

    def start_from(self, position, at_s: float) -> None:
        """Before the run: at ``at_s`` (s, after the sensor's tare and before the config's
        ``start_s``) command ``position`` (rad), the pose the controller believes seats the
        tool (e.g. the inverse kinematics at the nominal location, while the true guide has
        moved), as one move of the arm's interface; the steps start from it at ``start_s``.
        A parameter of the controller, like its config, not state."""
        if not at_s <= self._config.start_s:
            raise ValueError(f"the connection at {at_s} s must not come after start_s = "
                             f"{self._config.start_s} s")
        self._connection = (np.asarray(position, dtype=float).copy(), float(at_s))

    # ---- reading the state ---------------------------------------------------------------
    def state(self, context):
        """The machine state (a copy, as ``State``: read ``.phase``, ``.decide_at``, ...)."""
        return self.State(context.get_discrete_state(self._machine).get_value().copy())

    def phase(self, context) -> Phase:
        return Phase(int(self.state(context).phase))

    def finished(self, context) -> bool:
        return self.phase(context) in (Phase.DONE, Phase.FAILED)

    def _counters(self, s) -> dict:
        return {"succeeded": int(s.phase) == Phase.DONE,
                "failure_reason": Failure(int(s.failure)).reason}

    # ---- the step machine ------------------------------------------------------------------
    def _update(self, context, discrete_state):
        s = self.State(discrete_state.get_mutable_value(self._machine))
        q_cmd = discrete_state.get_mutable_value(self._command)
        record = (discrete_state.get_mutable_value(self._record)
                  if self._record is not None else None)
        if self._connection is not None and int(s.phase) == _WAITING and \
                context.get_time() >= self._connection[1] - 1e-9:
            q_cmd[:] = self._connection[0]  # the move to the believed seat (idempotent)
        w = self._gate(context, s)
        if w is not None:
            self._step(context, w, s, q_cmd, record, discrete_state)

    def _step(self, context, w, s, q_cmd, record, discrete_state) -> None:
        """One decision with the measured wrench ``w``; ``s``, ``q_cmd`` and ``record`` alias
        the next state, to be changed in place (``record`` None without a record port)."""
        raise NotImplementedError

    def _fail(self, s, failure: Failure) -> None:
        s.phase, s.failure = Phase.FAILED, failure

    def _gate(self, context, s) -> np.ndarray | None:
        """The measured wrench if the machine should decide now, else None.  Applies the
        safety stop (``safety_violation``, the test the run's ``SafetyStop`` applies) in every
        period once the run has started.  Runs every command
        period, so the phase is compared as a plain int (an IntEnum member lookup and a
        NumPy-scalar-to-enum comparison each cost more than the rest of the check)."""
        phase = int(s.phase)
        if phase in _FINISHED:
            return None
        w = self._wrench_in.Eval(context)
        t = context.get_time()
        if phase != _WAITING:
            failure = safety_violation(*(w.tolist() if self._planar_wrench
                                         else bounded_channels(w)), self._safety)
            if failure:
                self._fail(s, failure)
                return None
        if (phase == _WAITING and t < self._config.start_s - 1e-9) or \
                (phase == _SETTLING and t < s.decide_at - 1e-9):
            return None
        return w

    def _start_move(self, s, q_cmd, t, dq, limits, kind: StepKind) -> None:
        """Adds ``dq`` (rad) to the commanded angles ``q_cmd`` and sets when to decide next:
        after the move has travelled at the joint speed ``limits`` (rad/s) and settled."""
        q_cmd += dq
        s.decide_at = t + np.max(np.abs(dq) / limits) + self._config.settle_s
        s.phase = Phase.SETTLING
        s.kind = kind


@dataclass(frozen=True)
class InteractionHandles:
    """What an ``add_*_controller`` function added to a builder: the controller (a
    ``StepMachineController``) and, for a controller that estimates the stiffness, its
    estimator (else None)."""

    controller: StepMachineController
    estimator: LeafSystem | None = None


def connect_to_station(builder: DiagramBuilder, station, controller: LeafSystem) -> None:
    """Wires ``controller`` (any system with these ports) to ``station`` (a ``ClampStation`` on the position interface,
    already in ``builder``): its ``joint_position_command`` drives the station's, and the
    station's ``joint_position_measured`` (rad) and ``wrench_measured`` ([F_z, F_x, T_y])
    feed it."""
    diagram = station.diagram
    builder.Connect(controller.GetOutputPort("joint_position_command"),
                    diagram.GetInputPort("joint_position_command"))
    for name in ("joint_position_measured", "wrench_measured"):
        builder.Connect(diagram.GetOutputPort(name), controller.GetInputPort(name))
