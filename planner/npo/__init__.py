"""NPO, path optimisation: the seed's two pruning stages over a waypoint follower, then
a CasADi direct-multiple-shooting refinement with IPOPT and its flown certificate."""
