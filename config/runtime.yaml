# The runtime's control loop and safety filter (DESIGN §5). The control rate comes from the bundle's manifest
# unless --rate-hz overrides it.
ready_timeout_s: 10.0       # startup: the arm must be alive and have sent a state and a frame by then
obs_timeout_s: 0.25         # a state or frame older than this is stale: the arm holds position
stop_timeout_s: 1.0         # stale this long: stop with exit code 4
episode_timeout_s: 30.0     # no goal by then: exit code 3 (--max-steps overrides)
max_step_fraction: 1.5      # max |target - measured| per tick = fraction x velocity limit x period; the experts lead
                            # the measured joints by up to 0.144 rad at 20 Hz (1.3x), so 1.5 leaves their motion alone
joint_limit_margin_rad: 0.02  # targets stay this far inside the robot description's joint limits
