"""RKP, the kinodynamic RRT of the seed (Algorithms 1 and 2), from OMPL-style parts:
start, goal, sampler, motion validator, steer and tree."""
