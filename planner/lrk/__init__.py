"""LRK, local re-planning (sections 3.3 and 3.4 of the seed): conflicts in space-time,
the four methods in order, sections spliced continuously, the safe fallback."""
