"""hypergoal: deploy goal-conditioned (Hyper-GoalNet) manipulation policies on a 7-DoF arm.

The core package holds what every side shares: the robot description, config loading and errors.
"""

__version__ = "0.1.0"
