# The runtime's control loop and safety filter (DESIGN §5). The control rate comes from the bundle's manifest
# unless --rate-hz overrides it.
ready_timeout_s: 10.0       # startup: the arm must be alive and have sent a state and a frame by then
obs_timeout_s: 0.25         # a state or frame older than this is stale: the arm holds position
stop_timeout_s: 1.0         # stale this long: stop with exit code 4
episode_timeout_s: 30.0     # no goal by then: exit code 3 (--max-steps overrides)
max_step_fraction: 1.5      # max |target - measured| per tick = fraction x velocity limit x period; the experts lead
                            # the measured joints by up to 0.144 rad at 20 Hz (1.3x), so 1.5 leaves their motion alone
joint_limit_margin_rad: 0.02  # targets stay this far inside the robot description's joint limits
# Joint feedback the runtime does not trust (CAN has no sender authentication): stop with exit code 4 when a
# measured joint moves faster than this x its velocity limit between two states (the simulated Panda reaches at
# most 0.46 of it), or lies further than this many max steps from its last command (the filter keeps each
# command within one max step of both, so a following arm stays within about 1 + 1/max_step_fraction steps).
feedback_speed_fraction: 2.0
tracking_error_max_steps: 2.0
# The camera health monitor (hypergoal-run --camera-check, docs/runtime.md): the live frame against the bundle's
# camera statistics (the range of the training frames, widened by the training augmentation), with these margins.
# They pass the `standard` camera perturbation (brightness +-15 %, pixel noise sigma 4) on an unaugmented bundle and
# catch a frame at 0.3x brightness, a blown-out frame, a Gaussian blur of sigma 3 px, a frozen camera.
camera_check:
  first_ticks: 5             # every frame of the first ticks is checked,
  period_s: 1.0              # then one frame a second
  brightness_tolerance: 0.25 # a channel mean up to 25 % below / above the accepted range still passes
  saturated_tolerance: 0.2   # the share of blown-out pixels may exceed the accepted high by 0.2
  sharpness_tolerance: 0.5   # sharpness down to half the accepted low passes
  frozen_s: 0.5              # new frames with the same bytes for 0.5 s ...
  frozen_frames_min: 3       # ... and at least 3 frames,
  frozen_motion_rad: 0.005   # ... while a joint moved more than 5 mrad: a frozen camera
