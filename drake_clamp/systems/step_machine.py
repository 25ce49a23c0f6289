"""What the two controlled-interaction controllers share: a step machine that runs once per
command period, waits for each move to travel and settle, stops on hard limits, and
publishes its commanded angles and last record from its discrete state."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_clamp.systems.records import RECORD_SIZE

WAITING, SETTLING, DONE, FAILED = 0, 1, 2, 3
FAILURES = ("", "normal force over its safety limit", "shear force over its safety limit",
            "torque over its safety limit", "no convergence within max_steps",
            "an initialization probe did not move its joint (is stiffness.probe_move_rad "
            "above the joint's minimum move?)")
PROBE_FAILURE = 5


class StepMachineController(LeafSystem):
    """Base of the controllers: inputs ``joint_position_measured`` (rad) and
    ``wrench_measured`` ([F_z, F_x, T_y]); outputs ``joint_position_command`` (rad) and
    ``record``.  Subclasses lay out their discrete state with the phase at ``PHASE``, the
    decision time at ``DECIDE_AT``, the failure code at ``FAILURE``, the commanded angles at
    ``Q`` and the record at ``RECORD``.  ``safety`` (``SafetyConfig``) is the safety stop,
    one set of limits shared by every controller."""

    PHASE, DECIDE_AT, FAILURE = 0, 1, 2
    Q: slice
    RECORD: slice

    def __init__(self, config, safety, state_size: int, period_s: float):
        super().__init__()
        self._config = config
        self._safety = safety
        self._q_in = self.DeclareVectorInputPort("joint_position_measured", 3)
        self._wrench_in = self.DeclareVectorInputPort("wrench_measured", 3)
        self._state = self.DeclareDiscreteState(state_size)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("joint_position_command", 3, self._output(self.Q),
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("record", RECORD_SIZE, self._output(self.RECORD),
                                     {self.xd_ticket()})

    def _output(self, part):
        def calc(context, output):
            output.SetFromVector(context.get_discrete_state(self._state).get_value()[part])
        return calc

    def phase(self, context) -> int:
        return int(context.get_discrete_state(self._state).get_value()[self.PHASE])

    def finished(self, context) -> bool:
        return self.phase(context) in (DONE, FAILED)

    def _gate(self, context, s) -> np.ndarray | None:
        """The measured wrench if the machine should decide now, else None.  Applies the
        safety stop (in ``s``) in every period once the run has started."""
        c, limits = self._config, self._safety
        if s[self.PHASE] in (DONE, FAILED):
            return None
        w = self._wrench_in.Eval(context)
        for code, over in ((1, w[0] > limits.normal_N),
                           (2, abs(w[1]) > limits.shear_N),
                           (3, abs(w[2]) > limits.torque_Nm)):
            if over and s[self.PHASE] != WAITING:
                s[self.PHASE], s[self.FAILURE] = FAILED, code
                return None
        t = context.get_time()
        if (s[self.PHASE] == WAITING and t < c.start_s - 1e-9) or \
                (s[self.PHASE] == SETTLING and t < s[self.DECIDE_AT] - 1e-9):
            return None
        return w

    def _start_move(self, s, t, dq, limits) -> None:
        """Adds ``dq`` to the commanded angles and sets when to decide next: after the move
        has travelled at the joint speed limits and settled."""
        s[self.Q] = s[self.Q] + dq
        s[self.DECIDE_AT] = t + np.max(np.abs(dq) / limits) + self._config.settle_s
        s[self.PHASE] = SETTLING
