"""OMRON 200-line encoders on the passive measuring wheels and the encoder board's
74HC14 / 74HC74 phase detector (thesis 3.5.4).

A measuring wheel rolls with the ground under it (it is passive and lightly loaded,
so it does not slip), so its encoder sees the true ground motion along its rolling
direction, including any skid of the chassis. Counting is 1x: the counter counts
the shaped channel-A pulses and the 74HC74 samples channel B on A's edge for the
direction, as the thesis describes (it counts pulses), so 200 counts a revolution.

High-speed failure (3.5.4): the RC filters added against EMI round the pulses off;
above the pulse frequency ``f_limit_hz`` the Schmitt trigger misses pulses and the
D flip-flop may latch the wrong phase. Above the limit each pulse is lost with the
probability ``loss_per_excess * (f/f_limit - 1)`` (capped at 1), and a sample's
direction bit flips with probability ``dir_glitch_p``. The default limit (4 kHz, a
rim speed of 3.14 m/s on the 50 mm wheel) lies just above the fastest runs of
Tables 4.4/4.5, matching the thesis' "accuracy was acceptable in practice".
"""

from math import floor, pi

from robocon.field.rng import UniformBlock, component_rng

ENCODER_DEFAULTS = {
    "lines": 200,  # OMRON 200-line, thesis 3.5.4
    "wheel_diameter_mm": 50.0,  # measuring wheel, assumed (what the firmware believes)
    "diameter_error": [0.0, 0.0],  # relative error of the real left/right diameter (Table 4.5's drift)
    "track_mm": 200.0,  # distance between the two measuring wheels, assumed
    "track_error_mm": 0.0,  # mounting error of that distance
    "misalign_deg": [0.0, 0.0],  # toe angle of the left/right wheel (mounting error)
    "f_limit_hz": 4000.0,  # phase detector limit set by the RC filter, assumed (see above)
    "loss_per_excess": 0.5,
    "dir_glitch_p": 0.02,
}


class MeasuringWheel:
    """One passive wheel: integrates rolling distance and turns it into counts."""

    __slots__ = ("_phase", "_pitch", "_f_per_mm_s", "_f_limit", "_loss", "_glitch", "_u", "lost")

    def __init__(self, params: dict, side_index: int, seed: int, name: str):
        p = params
        d_true = p["wheel_diameter_mm"] * (1.0 + p["diameter_error"][side_index])
        self._pitch = pi * d_true / p["lines"]  # mm of ground per pulse
        self._f_per_mm_s = 1.0 / self._pitch
        self._phase = 0.5  # start between two edges
        self._f_limit = p["f_limit_hz"]
        self._loss = p["loss_per_excess"]
        self._glitch = p["dir_glitch_p"]
        self._u = UniformBlock(component_rng(seed, name))
        self.lost = 0  # pulses the phase detector dropped (for tests and logs)

    def advance(self, dist_mm: float, dt: float) -> tuple[int, int]:
        """Roll ``dist_mm`` (signed) in ``dt`` s; return (counts, dir) of this step."""
        old = self._phase
        new = old + dist_mm / self._pitch
        self._phase = new
        n = floor(new) - floor(old)
        direction = 1 if dist_mm >= 0.0 else 0
        if n < 0:
            n = -n
        f = abs(dist_mm) / dt * self._f_per_mm_s
        if f > self._f_limit:
            p = self._loss * (f / self._f_limit - 1.0)
            if p > 1.0:
                p = 1.0
            u = self._u.next
            kept = 0
            for _ in range(n):
                if u() >= p:
                    kept += 1
            self.lost += n - kept
            n = kept
            if u() < self._glitch:
                direction ^= 1
        return n, direction
