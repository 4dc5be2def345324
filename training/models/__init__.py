"""Policies composed from the modules: Hyper-GoalNet (full, goal-only) and the baselines GCBC and HyperZero."""
