"""What each step of the vision program costs on the laptop's Celeron M (thesis 2.3.2, 7.3).

The pipeline runs for real on the host; the virtual time it takes is this model's. A
routine costs a number of core cycles per pixel it touches, for the OpenCV 1.0 of 2008
(plain C loops, no SIMD) on a 900 MHz Celeron M: ``CYCLES_PER_PX`` below. Those figures
are ours, estimated from each routine's inner loop (the operations a pixel, a memory
access counted as one) and are the same for every frame: the steps' costs hardly depend
on what a frame shows. Only their ratios matter, because one factor (``vision.cost_scale``)
scales them all to the laptop, calibrated once from one figure, Table 7.2's single loop
(150 frames in 24.7 s): the factor takes in what the count leaves out (cache misses on a
512 KB L2, the MFC dialog's own work) and is the same for every other row.

``FRAME`` is the webcam's 320 x 240 frame, ``SMALL`` the block search's 160 x 120
(searchbox.WIDTH x HEIGHT).
"""

from robocon.vision import searchbox

FRAME = 320 * 240
SMALL = searchbox.WIDTH * searchbox.HEIGHT

#: core cycles a pixel of each routine (ours, from its inner loop; docs/VISION.md)
CYCLES_PER_PX = {
    "cvQueryFrame": 6,  # the driver's frame copied out and flipped upright (VFW's bottom-up DIB), 3 bytes a pixel
    "cvCopy": 3,  # a frame copied for a thread of its own (multithreaded program), 3 bytes a pixel
    "cvResize": 36,  # CV_INTER_LINEAR, per output pixel: 4 taps x 3 channels of multiply-add
    "cvCvtColor_HSV2BGR": 60,  # per pixel: to float, the hue sector, 3 products, back to 8 bits
    "cvCvtPixToPlane": 6,  # the three planes split out
    "thresh": 4,  # the larger of s and v, compared with THRESH
    "run_filter": 8,  # one of XErode .. YLongErode: a pass along rows or columns, runs measured and painted
    "serch": 4,  # x_serch / y_serch: a pass for the widest run
    "histogram": 3,  # CountLineNum's row counts in the middle band
    "cvCvtColor_BGR2GRAY": 8,  # 3 products and a shift
    "cvCanny": 120,  # two 3x3 Sobels, the magnitude, non-maximum suppression, hysteresis
    "detectComplex": 2,  # the edge pixels counted into 20 x 20 cells
}
#: cycles of the few steps that do not scale with pixels (a Judge, a few trans2real2, cells joined)
PER_CALL_CYCLES = {"Judge+trans2real2": 20_000, "localComplex": 20_000, "CountLineNum": 10_000,
                   "ReadAdrPort": 18_000, "WriteAdrPort": 9_000}  # the two port calls: a system call each


def _px(name: str, n: int) -> int:
    return CYCLES_PER_PX[name] * n


def step_cycles() -> dict:
    """Model cycles of each of the program's steps on one frame (before ``cost_scale``)."""
    mask = (_px("cvResize", SMALL) + _px("cvCvtColor_HSV2BGR", SMALL) + _px("cvCvtPixToPlane", SMALL)
            + _px("thresh", SMALL))
    return {
        "cvQueryFrame": _px("cvQueryFrame", FRAME),
        "cvCopy": _px("cvCopy", FRAME),
        # 7.2.1: the mask, six run filters, two searches, Judge and trans2real2
        "SearchBox": mask + 6 * _px("run_filter", SMALL) + 2 * _px("serch", SMALL) + PER_CALL_CYCLES["Judge+trans2real2"],
        # 7.2.3: its own mask (the thesis's functions each start from the frame), the histogram
        "Localize": mask + _px("histogram", SMALL) + PER_CALL_CYCLES["CountLineNum"],
        # 7.2.2: grey, Canny, the cells, the obstacles located
        "AvoidCollison": (_px("cvCvtColor_BGR2GRAY", FRAME) + _px("cvCanny", FRAME) + _px("detectComplex", FRAME)
                          + PER_CALL_CYCLES["localComplex"]),
        "ReadAdrPort": PER_CALL_CYCLES["ReadAdrPort"],
        "WriteAdrPort": PER_CALL_CYCLES["WriteAdrPort"],
    }


def single_loop_cycles() -> int:
    """Model cycles of one pass of 7.3.2's loop: a frame taken, Localize, SearchBox, AvoidCollison."""
    c = step_cycles()
    return c["cvQueryFrame"] + c["Localize"] + c["SearchBox"] + c["AvoidCollison"]


def calibrated_scale(seconds: float, frames: int, cpu_hz: int) -> float:
    """The factor that makes ``frames`` passes of the single loop take ``seconds`` of the
    core's time (Table 7.2's single thread: 150 frames, 24.7 s)."""
    return seconds / frames * cpu_hz / single_loop_cycles()


class Costs:
    """Each step's virtual time on the laptop, ns: model cycles x ``scale`` at ``cpu_hz``."""

    def __init__(self, scale: float, cpu_hz: int):
        if not scale > 0:
            raise ValueError("vision.cost_scale must be positive")
        self.ns = {name: round(c * scale * 1e9 / cpu_hz) for name, c in step_cycles().items()}
