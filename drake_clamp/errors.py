"""The one base of the errors a user causes (no Drake here, so that every layer may import it).

``UserError``: bad input, a file, an option: something the user gave and can change.  Its
``str()`` is one line naming what was given and why it cannot be used; the command line
prints ``drake-clamp: <that line>`` and exits with status 2, before anything is simulated
where the check can be made beforehand.  Each module's own error subclasses it
(``ScenarioError``, ``OutputError``, ``SweepError``, ``LogError``, ``PoseMapFileError``,
``PoseMapError``, ``BagError``, ``StartPoseError``, ``SensorMountingError``,
``methods.UnknownMethodError``; an option
is an ``OptionError``), so ``except UserError`` is the one place the command line catches
them (``tests/test_cli.py`` checks the list).

Not user errors (they subclass other bases, and the command line reports each in one line
with its own status): ``experiments.runner.SimulationDiverged`` (the simulation's state went
non-finite; status 3) and ``experiments.campaign.SchedulerError`` (a Dask scheduler that is
malformed or does not answer; the preflight turns one at ``--scheduler`` into an
``OptionError``, and one lost during a run exits 2 as well); ``RunFailed`` (a run that
could not make the result it exists for, for example no learning run of the drill's map
succeeded; status 1, as a run that fails).
"""

from __future__ import annotations


def _rebuilt(cls: type, message: str, state: dict) -> "UserError":
    """A user error of class ``cls`` with ``message`` and attributes ``state``, made without
    calling its ``__init__`` (whose arguments differ from class to class)."""
    error = cls.__new__(cls)
    Exception.__init__(error, message)
    error.__dict__.update(state)
    return error


class UserError(ValueError):
    """An error the user caused: bad input, a file, an option.  The command line prints its
    one line and exits 2.  A ``ValueError`` too, so that code catching a ``ValueError`` for a
    bad value still catches it.

    Every user error pickles with its message and attributes, whatever its ``__init__``
    takes, so one raised in a campaign's worker process (joblib, Dask) reaches the command
    line as itself and its one line, not as a failure to unpickle it."""

    def __reduce__(self):
        return _rebuilt, (type(self), str(self), dict(self.__dict__))


class OptionError(UserError):
    """A command-line option that cannot be used, found before anything runs (exit status 2,
    one line)."""


class RunFailed(RuntimeError):
    """A run that could not make the result it exists for (not the user's input, not a
    diverged simulation): the command line prints its one line and exits 1."""


__all__ = ["OptionError", "RunFailed", "UserError"]
