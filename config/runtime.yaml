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
