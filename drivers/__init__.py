"""Arm drivers: the Arm interface and its Zenoh, CAN and camera implementations (issue: drivers)."""
