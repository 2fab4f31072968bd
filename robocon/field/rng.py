"""Seeded random streams: one numpy Generator per (match seed, component name).

Every random draw of the world comes from here, so a match is a pure function of
its seed and configuration (docs/dev/HELPERS.md).
"""

import zlib

import numpy as np

BLOCK = 4096  # draws fetched from the Generator at a time


def component_rng(seed: int, name: str) -> np.random.Generator:
    """The Generator of component ``name`` for match ``seed``."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed & 0xFFFFFFFF, zlib.crc32(name.encode())])))


class _DrawBlock:
    """Draws of one distribution handed out one by one from pre-drawn blocks.

    A scalar Generator draw costs about a microsecond; the gyro needs one a
    physics step, so ``BLOCK`` are drawn at a time (``draw(BLOCK)``) and indexed.
    """

    __slots__ = ("_draw", "_buf", "_i")

    def __init__(self, draw):
        self._draw = draw
        self._buf = draw(BLOCK).tolist()
        self._i = 0

    def next(self) -> float:
        i = self._i
        if i == BLOCK:
            self._buf = self._draw(BLOCK).tolist()
            i = 0
        self._i = i + 1
        return self._buf[i]


class NormalBlock(_DrawBlock):
    """Standard normal draws of ``rng``."""

    __slots__ = ()

    def __init__(self, rng: np.random.Generator):
        super().__init__(rng.standard_normal)


class UniformBlock(_DrawBlock):
    """Uniform [0, 1) draws of ``rng``."""

    __slots__ = ()

    def __init__(self, rng: np.random.Generator):
        super().__init__(rng.random)
