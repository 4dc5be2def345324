# Franka Panda as the runtime and drivers see it. Limits are the manufacturer's
# (frankaemika.github.io/docs/control_parameters.html), not the simulator's.
name: panda
joint_names: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
joint_lower_rad: [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -1.6573, -2.8973]
joint_upper_rad: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 2.1127, 2.8973]
joint_velocity_max_rad_s: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]
# Home pose: gripper pointing down above the middle of the workspace.
home_rad: [0.0, -0.35, 0.0, -2.45, 0.0, 0.55, 0.0]
gripper_width_max_m: 0.08
