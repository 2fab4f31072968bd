"""robocon: a firmware-faithful simulation of a 2008 Robocon robot's control system."""

__version__ = "0.1.0"
