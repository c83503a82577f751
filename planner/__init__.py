"""Planning: problem and validity, RKP tree, NPO pruning and refinement, LRK re-planning.

Imports ``dynamics``; never ``service`` or ``clients``.  Its algorithms
arrive with the RKP, NPO and LRK issues.
"""
