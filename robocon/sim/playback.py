"""Stand-ins that play recorded or scripted records back into a hub.

``PlaybackNode`` takes the place of a board or device: it emits the records
queued for it when the hub's quantum passes their time, and keeps what was
delivered to it. ``PlaybackWorld`` takes the place of the world: it hands out
queued sensor samples. Replay and the board harness both use them.
"""

from collections import deque

from robocon.bus.link import make_link
from robocon.sim import wiring as wiring_mod
from robocon.sim.hub import Hub
from robocon.sim.nodes import LocalNode
from robocon.units import NEVER


class PlaybackNode:
    def __init__(self, name: str, records=()):
        self.name = name
        self.queue: deque = deque(records)
        self.received: list = []

    def add(self, record) -> None:
        """Queue a record; records must be added in time order."""
        self.queue.append(record)

    def run(self, t1: int, deliveries):
        if deliveries:
            self.received.extend(deliveries)
        queue = self.queue
        out = []
        while queue and queue[0].t_ns < t1:
            out.append(queue.popleft())
        return out, (queue[0].t_ns if queue else NEVER)


class PlaybackWorld:
    """Sensor samples ``(t_ns, board, port, values)`` handed out as the hub steps past them."""

    def __init__(self, samples=()):
        self.queue: deque = deque(samples)
        self._t = 0

    def add(self, sample) -> None:
        self.queue.append(sample)

    def step_to(self, t_ns: int) -> None:
        self._t = t_ns

    def take_samples(self) -> list:
        queue, t = self.queue, self._t
        out = []
        while queue and queue[0][0] < t:
            out.append(queue.popleft())
        return out


def solo_hub(host, wiring: dict, seed: int, faults, quantum_ns: int, world, sink):
    """A hub with one live board and every other node of the wiring played back.

    Returns the hub and the playback nodes by name; records reach the live board
    through the same link models as in a match.
    """
    peers = {name: PlaybackNode(name) for name in wiring_mod.node_names(wiring) if name != host.name}
    links = [make_link(spec, faults, seed) for spec in wiring["links"]]
    hub = Hub([LocalNode(host.name, host)], list(peers.values()), links, world, sink, quantum_ns)
    return hub, peers
