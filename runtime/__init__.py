"""Torch-free runtime: Policy, control loop, safety filter, goal detection (issue: runtime)."""
