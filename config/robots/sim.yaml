# The embedded MuJoCo arm, in the runtime's own process (sim_bridge's SimArm behind the Arm interface). Its
# driver is plugged in by the command that builds it (hypergoal-run); scene and rates come from config/sim.yaml.
driver: sim
description: panda
