"""Driving a link model as the hub does, for the link tests."""

from robocon.units import MS


def run_quanta(lnk, quanta: int, recs=(), quantum: int = MS):
    """Flush ``lnk`` at the end of each of ``quanta`` quanta and gather what it returns.

    Each of ``recs`` (in time order) is fed before the first flush whose horizon lies
    beyond it, as the hub feeds a quantum's records before flushing. Returns
    (deliveries, annotations) of all flushes, in order.
    """
    pending = list(recs)
    out, notes = [], []
    i = 0
    for q in range(1, quanta + 1):
        horizon = q * quantum
        while i < len(pending) and pending[i].t_ns < horizon:
            lnk.feed(pending[i])
            i += 1
        o, n = lnk.flush(horizon)
        out += o
        notes += n
    return out, notes
