"""Playback stand-ins: a board replay streams the capture instead of loading it."""

from robocon.bus.records import UART, Record
from robocon.sim.playback import Feed, PlaybackNode
from robocon.units import MS, NEVER


def test_feed_reads_the_stream_only_up_to_the_quantum_it_plays():
    read = []

    def records():
        for i in range(1000):
            read.append(i)
            yield Record(i * MS, UART, "vision", "vision", 0, (i & 0xFF, 115200, 3))

    nodes = {"vision": None}
    feed = Feed(records(), lambda rec: nodes["vision"].add(rec))
    nodes["vision"] = node = PlaybackNode("vision", feed=feed)
    out, next_t = node.run(5 * MS, ())
    assert [r.t_ns for r in out] == [0, MS, 2 * MS, 3 * MS, 4 * MS]
    assert next_t == 5 * MS and len(read) == 6  # five played, one looked at
    node.run(1000 * MS, ())
    assert feed.horizon == NEVER and len(read) == 1000


def test_a_stand_in_with_nothing_queued_wakes_at_the_feed_horizon():
    # the hub must run it again when the stream may hold something for it
    feed = Feed([Record(7 * MS, UART, "vision", "main", 0, (1, 115200, 3))], lambda rec: None)
    node = PlaybackNode("vision", feed=feed)
    assert node.run(MS, ()) == ([], 7 * MS)
