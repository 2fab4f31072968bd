"""A progress bar in virtual seconds on stderr (tqdm), updated a few times a virtual second."""

from tqdm import tqdm

from robocon.units import S

_STEP_NS = S // 10


class ProgressBar:
    def __init__(self, total_s: float, enabled: bool = True):
        self._bar = tqdm(total=round(total_s, 3), unit="vs", disable=not enabled, leave=False,
                         bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} virtual s [{elapsed}<{remaining}]")
        self._next = _STEP_NS

    def update(self, t_ns: int) -> None:
        if t_ns >= self._next:
            self._next = t_ns + _STEP_NS
            self._bar.update(round(t_ns / S - self._bar.n, 3))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._bar.close()
