# An arm that speaks docs/protocol.md over Zenoh: the simulated one (hypergoal-bridge --transport zenoh) or a
# real arm's Zenoh node. The arm side reads this same file, so both sides agree on every number here.
driver: zenoh
description: panda          # the robot description: config/robots/panda.yaml
robot_id: panda0            # key expressions live under hypergoal/<robot_id>/
camera:
  name: front               # frames on hypergoal/<robot_id>/camera/front/image
ready_timeout_s: 10.0       # startup waits this long for the arm's liveliness, a joint state and a frame
command_timeout_s: 0.25     # the arm side holds position when no command arrived for this long (watchdog)
query_timeout_s: 2.0        # ctl/info, ctl/reset, ctl/success
zenoh:
  endpoint: tls/127.0.0.1:7447   # the arm side listens here, clients connect (peer mode, no multicast scouting)
  tls:                           # mutual TLS + access control (docs/security.md); plain TCP only with --insecure
    # keys: /path/to/keys        # default: $HYPERGOAL_KEYS, else ~/.config/hypergoal/keys (hypergoal-keys init)
    arm: arm                     # the arm presents arm.pem; a host refuses an arm without it
    host: host                   # host.pem: the one identity that may command and reset the arm
  retry_init_ms: 100             # a client retries an absent arm this often [ms] ...
  retry_max_ms: 500              # ... backing off to this
