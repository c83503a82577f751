"""Planning: where the vehicle should go.

- :mod:`rksp.planner.core`: the scenario, the problem and its goal, validity
  (static and in space-time), the outcome vocabulary, the deadline, trajectories;
- :mod:`rksp.planner.rkp`: the kinodynamic RRT (Algorithms 1 and 2);
- :mod:`rksp.planner.npo`: pruning and the multiple-shooting refinement;
- :mod:`rksp.planner.lrk`: local re-planning around new and moving obstacles;
- :mod:`rksp.planner.pipeline`: ``plan()``, RKP then NPO under one deadline.

Imports ``rksp.dynamics`` only; stages import downwards
(pipeline -> lrk -> npo -> rkp -> core).
"""
