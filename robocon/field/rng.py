"""Seeded random streams: one numpy Generator per (match seed, component name).

Every random draw of the world comes from here, so a match is a pure function of
its seed and configuration (docs/dev/HELPERS.md).
"""

import zlib

import numpy as np


def component_rng(seed: int, name: str) -> np.random.Generator:
    """The Generator of component ``name`` for match ``seed``."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed & 0xFFFFFFFF, zlib.crc32(name.encode())])))


class NormalBlock:
    """Standard normal draws handed out one by one from pre-drawn blocks.

    A scalar ``Generator.normal()`` costs about a microsecond; the gyro needs one a
    physics step, so it draws 4096 at a time and indexes them.
    """

    __slots__ = ("_rng", "_buf", "_i")

    def __init__(self, rng: np.random.Generator):
        self._rng = rng
        self._buf = rng.standard_normal(4096).tolist()
        self._i = 0

    def next(self) -> float:
        i = self._i
        if i == 4096:
            self._buf = self._rng.standard_normal(4096).tolist()
            i = 0
        self._i = i + 1
        return self._buf[i]


class UniformBlock:
    """Uniform [0, 1) draws from pre-drawn blocks (as NormalBlock)."""

    __slots__ = ("_rng", "_buf", "_i")

    def __init__(self, rng: np.random.Generator):
        self._rng = rng
        self._buf = rng.random(4096).tolist()
        self._i = 0

    def next(self) -> float:
        i = self._i
        if i == 4096:
            self._buf = self._rng.random(4096).tolist()
            i = 0
        self._i = i + 1
        return self._buf[i]
