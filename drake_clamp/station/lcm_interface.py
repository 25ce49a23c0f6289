"""Moved to ``drake_clamp.station.kinova`` (messages, watchdog, systems, interface).  Kept
only for ``jobs.py``'s ``robot_station`` import until the commands import
``drake_clamp.station.kinova``; delete it then."""

from drake_clamp.station.kinova.interface import robot_station  # noqa: F401
