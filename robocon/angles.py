"""Angles in degrees, as the thesis measures them (from +x, counter-clockwise positive, 4.2.2).

Imports nothing of the project: firmware may use it as it uses ``units``.
"""

from math import atan2, degrees


def heading_deg(a, b) -> float:
    """The heading (deg, (-180, 180]) of travel from point a to point b."""
    return degrees(atan2(b[1] - a[1], b[0] - a[0]))


def wrap180(deg: float) -> float:
    """``deg`` brought into [-180, 180)."""
    return (deg + 180.0) % 360.0 - 180.0
