"""The ``record`` port shared by the controlled-interaction controllers, named.

A controller publishes its last recorded point on ``record`` (layout and codes in the
Drake-free ``drake_clamp.learning.record``); a logger on the port at the command period holds
the interaction log (``records_from_samples`` turns its samples into log rows), and the
stiffness estimator reads the same port to take its measurements.  ``Record`` is a
``namedview`` of one record vector (fields ``RECORD_FIELDS``: ``time_s``, ``kind``, ...).
"""

from __future__ import annotations

from pydrake.common.containers import namedview

from drake_clamp.learning.record import RECORD_FIELDS

Record = namedview("Record", RECORD_FIELDS)
