"""What every planning stage shares: scenario, problem and goal, validity, outcomes,
deadline, trajectories and their JSON form."""
