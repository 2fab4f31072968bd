"""The byte protocols the boards speak to each other.

One source of truth for frame layouts, shared by the firmware that builds and
parses them and the capture decoders that name them. The thesis gives the links
and their roles but not the frame layouts; the layouts here are our assumption
(docs/FIDELITY.md), kept small, checksummed and self-synchronising as a 2008
team would have written them.
"""
