"""Closed-loop evaluation in the simulator: sim rollouts of exported bundles, torch rollouts of checkpoints, model
comparison and result grids. Depends on `runtime` and `sim_bridge` (and on `training` for torch rollouts); nothing
that runs on the robot imports it."""
