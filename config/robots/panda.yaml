# Franka Panda as the runtime, the drivers and the arm side see it. Limits are the manufacturer's
# (frankaemika.github.io/docs/control_parameters.html, "Limits for Panda"), in the simulator's joint convention:
# the Panda MJCF (gymnasium-robotics kitchen_franka) puts joint 6's zero 1.6398 rad from Franka's, so
# q6 here = q6 Franka - 1.6398 (Franka's [-0.0175, 3.7525] is [-1.6573, 2.1127] here). Joint order and every
# other joint are Franka's.
name: panda
joint_names: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
joint_lower_rad: [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -1.6573, -2.8973]
joint_upper_rad: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 2.1127, 2.8973]
joint_velocity_max_rad_s: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]
joint_acceleration_max_rad_s2: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
joint_jerk_max_rad_s3: [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0]
# The arm side holds (flagged HOLDING) once this many control periods in a row brought no command while it moves.
missed_command_periods_max: 3
# The arm side clips targets this far inside the limits: in the simulator the other joints' motion carries a joint
# up to 2.1 mrad past a target at its limit (all joints driven to +-1e30 rad at once, docs/protocol.md §3).
arm_target_margin_rad: 0.005
# Home pose: gripper pointing down above the middle of the workspace.
home_rad: [0.0, -0.35, 0.0, -2.45, 0.0, 0.55, 0.0]
gripper_width_max_m: 0.08
