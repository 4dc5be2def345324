"""What ROS 2 adds to the bridge's tick and to a command's way in (docs/ros2.md).

    python bench/bench_ros2.py [--repeats 3000] [--json]

Per tick with ``--ros2`` the arm encodes one JointState and one 128x128 rgb8 Image in CDR on top of its native
JOINT_STATE and CAMERA_IMAGE payloads; each ROS 2 command is decoded from CDR (and its attachment) instead of the
native JOINT_COMMAND. Medians and p99 in microseconds, and each ROS 2 cost as a ratio of the native one measured in
the same run.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from hypergoal import ros2
from hypergoal import wire as w
from hypergoal.robot import load_robot


def timed(fn, repeats: int) -> np.ndarray:
    out = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter_ns()
        fn()
        out[i] = (time.perf_counter_ns() - start) / 1e3
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3000)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    robot = load_robot("panda")
    joints = np.asarray(robot.home_rad)
    image = np.random.default_rng(0).integers(0, 256, (128, 128, 3), dtype=np.uint8)
    native_cmd = w.encode_joints(w.Kind.JOINT_COMMAND, joints, 1.0, source=1, seq=1, stamp_ns=0)
    ros_cmd = ros2.encode_cdr(ros2.FLOAT64_MULTI_ARRAY, {"layout": {"dim": [], "data_offset": 0},
                                                          "data": [*joints, 0.08]})
    attachment = ros2.encode_attachment(1, time.time_ns(), bytes(16))
    pairs = {
        "joint state encode": (
            lambda: w.encode_joints(w.Kind.JOINT_STATE, joints, 1.0, source=1, seq=1, stamp_ns=0),
            lambda: ros2.encode_joint_state(robot.joint_names, joints, 0.08, time.time_ns())),
        "image encode": (lambda: w.encode_image(image, source=1, seq=1, stamp_ns=0),
                         lambda: ros2.encode_image(image, time.time_ns(), "front_optical_frame")),
        "command decode": (lambda: w.decode_joints(native_cmd, w.Kind.JOINT_COMMAND, 7),
                           lambda: (ros2.decode_joint_command(ros2.FLOAT64_MULTI_ARRAY, ros_cmd, robot.joint_names),
                                    ros2.decode_attachment(attachment))),
    }
    report = {}
    for name, (native, ros) in pairs.items():
        a, b = timed(native, args.repeats), timed(ros, args.repeats)
        report[name] = {"native_us_median": round(float(np.median(a)), 2), "native_us_p99": round(float(np.percentile(
            a, 99)), 2), "ros2_us_median": round(float(np.median(b)), 2),
            "ros2_us_p99": round(float(np.percentile(b, 99)), 2),
            "ratio_median": round(float(np.median(b) / np.median(a)), 2)}
    if args.json:
        print(json.dumps(report, indent=2))
        return
    for name, r in report.items():
        print(f"{name:20s} native {r['native_us_median']:8.2f} us (p99 {r['native_us_p99']:8.2f})   ROS 2 "
              f"{r['ros2_us_median']:8.2f} us (p99 {r['ros2_us_p99']:8.2f})   x{r['ratio_median']}")


if __name__ == "__main__":
    main()
