"""drake-clamp: robots that clamp flexible structures, where the robot is as compliant as the
workpiece.  A Python/Drake implementation of the thesis in ``reference/thesis.txt``."""

__version__ = "0.1.0"
