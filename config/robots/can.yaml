# An arm whose joints are on a CAN bus (frames: config/can/hypergoal.dbc, docs/protocol.md) and whose camera is
# published over Zenoh. Here the bus is the simulated arm's socketcand endpoint (hypergoal-bridge --transport can);
# on a robot set can.interface: socketcan, can.channel: can0 (host and port are then unused), and for a local
# USB camera camera.source: opencv with camera.device (and optionally width_px, height_px, fps).
driver: can
description: panda          # the robot description: config/robots/panda.yaml
robot_id: panda0            # Zenoh keys (camera, ctl/*) live under hypergoal/<robot_id>/
camera:
  name: front
  source: zenoh             # zenoh | opencv
ready_timeout_s: 10.0       # startup waits this long for the arm's heartbeat, a joint state and a frame
command_timeout_s: 0.25     # the arm side holds position when no command arrived for this long (watchdog)
query_timeout_s: 2.0        # ctl/* over Zenoh
heartbeat_period_s: 0.2     # both sides send a heartbeat this often; 3 missed ones = the link is lost
can:
  interface: socketcand     # python-can interface
  channel: can0
  host: 127.0.0.1           # socketcand only: where the bridge serves the bus
  port: 29536
  max_connections: 8        # socketcand only: clients the bridge serves at once; more are refused and counted
zenoh:
  endpoint: tls/127.0.0.1:7448   # camera, ctl/* and liveliness; mutual TLS as in zenoh.yaml (docs/security.md)
  tls:
    arm: arm
    host: host
  retry_init_ms: 100
  retry_max_ms: 500
