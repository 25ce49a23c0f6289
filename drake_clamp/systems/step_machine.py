"""What the two controlled-interaction controllers share: a step machine that runs once per
command period, waits for each move to travel and settle, stops on hard limits, and
publishes its commanded angles and last record from its discrete state."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_clamp.systems.records import RECORD_SIZE

WAITING, SETTLING, DONE, FAILED = 0, 1, 2, 3
FAILURES = ("", "normal force over its hard limit", "shear force over its hard limit",
            "torque over its hard limit", "no convergence within max_steps")


class StepMachineController(LeafSystem):
    """Base of the controllers: inputs ``joint_position_measured`` (rad) and
    ``wrench_measured`` ([F_z, F_x, T_y]); outputs ``joint_position_command`` (rad) and
    ``record``.  Subclasses lay out their discrete state with the phase at ``PHASE``, the
    decision time at ``DECIDE_AT``, the failure code at ``FAILURE``, the commanded angles at
    ``Q`` and the record at ``RECORD``."""

    PHASE, DECIDE_AT, FAILURE = 0, 1, 2
    Q: slice
    RECORD: slice

    def __init__(self, config, state_size: int, period_s: float):
        super().__init__()
        self._config = config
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
        c = self._config
        if s[self.PHASE] in (DONE, FAILED):
            return None
        w = self._wrench_in.Eval(context)
        for code, over in ((1, w[0] > c.hard_limit_normal_N),
                           (2, abs(w[1]) > c.hard_limit_shear_N),
                           (3, abs(w[2]) > c.hard_limit_torque_Nm)):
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
