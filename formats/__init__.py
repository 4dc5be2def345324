"""Dataset formats other tools keep demonstrations in (LeRobot v3), converted to and from the project's
robomimic-layout HDF5. Workstation side: pyarrow and PyAV, never torch."""
