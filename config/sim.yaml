# The simulated tabletop. Every number the sim, the experts and the collector use lives here.
control_hz: 20            # [Hz] joint targets are applied once per control tick
sim_dt_s: 0.002           # [s] physics step; a control tick is control period / sim_dt_s substeps
camera:
  name: front
  width_px: 128
  height_px: 128
  fovy_deg: 42.0           # vertical field of view [deg]
  pos_m: [1.05, 0.0, 0.8]  # world frame [m]; the robot base is at the origin, the table top at z = 0
  lookat_m: [0.48, 0.0, 0.05]
render:
  shadow_size_px: 1024
  offscreen_samples: 0     # multisampling (anti-aliasing) samples of the offscreen buffer; 0 = off
expert:
  speed_m_s: 0.25          # carrot speed along the waypoint path
  accel_m_s2: 0.8          # ramp of the carrot speed at start and end of a move
  blend_radius_m: 0.04     # corners of the waypoint path are rounded, never stopped at
  ik_damping: 0.05         # damped least squares: lambda added to J J^T as lambda^2 I
  ik_iterations: 4         # IK iterations per control tick, each warm-started from the last solution
  settle_s: 0.6            # arm holds home at the end so the goal frame is at rest
  grasp_dwell_s: 0.5       # gripper closes while the hand is still
  release_dwell_s: 0.5     # hand stays still until the fingers have let go
  place_approach_m: 0.03   # last stretch above a placement: servo on the measured object in the hand
  place_speed_m_s: 0.05
  place_tolerance_m: 0.004 # let go once the object is this close to its goal
  place_max_s: 1.5         # ... or after this long
  noise_above_m: 0.09      # DART noise in free space only; contact happens below this height
  miss_offset_m: 0.04      # hypergoal-collect --miss-fraction: the first grasp closes this far beside the object
max_episode_s: 20.0        # [s] an expert episode is cut off after this much simulated time
