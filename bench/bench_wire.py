"""Wire benchmarks against the bridge in its own process (DESIGN §6: loop jitter at 50 Hz over Zenoh p99 <= 1 ms,
no missed ticks).

    python bench/bench_wire.py [--seconds 8] [--realtime] [--json]

Per transport (Zenoh, CAN over socketcand): command latency runtime -> bridge (the client's send stamp against the
bridge's arrival stamp, both CLOCK_MONOTONIC on this host, from ctl/stats?arrivals), the cost of ``send``, the
lateness of a fixed-rate sender loop at 20, 50 and 100 Hz (read state + frame, send; the runtime's sleep-to-deadline
loop) with its missed ticks, and the camera frame age at the client. Baseline in the same run: a raw TCP loopback
round trip between two processes (TCP_NODELAY, 56-byte messages), one way = half of it. ``--realtime`` runs this
process (its loop and every thread it starts, Zenoh's and python-can's included) under SCHED_FIFO, as a robot
computer runs its control loop; the bridge keeps normal priority. Needs root or CAP_SYS_NICE.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from hypergoal.config import config_path
from hypergoal.drivers.registry import open_arm

RATES_HZ = (20, 50, 100)
LATENCY_COMMANDS = 1000
LATENCY_RATE_HZ = 100
TCP_ROUND_TRIPS = 2000
COMMAND_BYTES = 56  # a 7-joint JOINT_COMMAND payload
REALTIME_PRIORITY = 20


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def pct(values, q: float) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q))


def summary_ms(values_ns) -> dict:
    values = np.asarray(values_ns, dtype=float) / 1e6
    return {"median_ms": round(pct(values, 50), 4), "p99_ms": round(pct(values, 99), 4),
            "max_ms": round(float(values.max()), 4), "n": int(values.size)}


# -- baseline ---------------------------------------------------------------------------------------------------------
def normal_priority() -> None:
    """Children (the echo server, the bridge) run at normal priority whatever this process runs at."""
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def _echo(port: int) -> None:
    normal_priority()
    with socket.create_server(("127.0.0.1", port)) as server:
        conn, _ = server.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        while data := conn.recv(4096):
            conn.sendall(data)


def tcp_round_trip_ns() -> list[int]:
    port = free_port()
    echo = multiprocessing.Process(target=_echo, args=(port,), daemon=True)
    echo.start()
    deadline = time.monotonic() + 10
    while True:
        try:
            sock = socket.create_connection(("127.0.0.1", port))
            break
        except ConnectionRefusedError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.01)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    payload, out = b"x" * COMMAND_BYTES, []
    for _ in range(TCP_ROUND_TRIPS):
        t0 = time.monotonic_ns()
        sock.sendall(payload)
        got = 0
        while got < COMMAND_BYTES:
            got += len(sock.recv(4096))
        out.append(time.monotonic_ns() - t0)
    sock.close()
    echo.join(5)
    return out


# -- against the bridge ------------------------------------------------------------------------------------------------
def start_bridge(folder: Path, transport: str) -> tuple[Path, subprocess.Popen]:
    raw = yaml.safe_load(config_path(f"robots/{transport}.yaml").read_text())
    raw["description"] = str(config_path("robots/panda.yaml"))
    raw["zenoh"]["endpoint"] = f"{raw['zenoh']['endpoint'].split('/')[0]}/127.0.0.1:{free_port()}"  # tls/ as shipped
    if transport == "can":
        raw["can"]["port"] = free_port()
    path = folder / f"{transport}.yaml"
    path.write_text(yaml.safe_dump(raw))
    proc = subprocess.Popen([sys.executable, "-m", "hypergoal.sim_bridge.bridge", "--transport", transport,
                             "--config", str(path), "--task", "reach"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, preexec_fn=normal_priority)
    return path, proc


def command_latency(arm, transport: str) -> tuple[dict, dict]:
    """One-way latency of LATENCY_COMMANDS commands sent at LATENCY_RATE_HZ, and the cost of each send."""
    before = set(arm.control("stats")["sources"])
    sent_ns, cost_ns = {}, []
    period_ns, next_ns = int(1e9 / LATENCY_RATE_HZ), time.monotonic_ns()
    target = np.asarray(arm.robot.home_rad)
    for _ in range(LATENCY_COMMANDS):
        next_ns += period_ns
        time.sleep(max(0, next_ns - time.monotonic_ns()) / 1e9)
        t0 = time.monotonic_ns()
        sent = arm.send(target, 1.0)
        cost_ns.append(time.monotonic_ns() - t0)
        sent_ns[sent.seq % (65536 if transport == "can" else 2**32)] = t0
    deadline = time.monotonic() + 5
    while arm.control("stats")["commands_received"] < LATENCY_COMMANDS and time.monotonic() < deadline:
        time.sleep(0.01)  # the last commands may still be in flight
    arrivals = arm.control("stats?arrivals")["arrivals"]  # (source, seq, arrival_ns) of the last 4096
    latency = [arrival - sent_ns[seq] for source, seq, arrival in arrivals if source not in before]
    return summary_ms(latency), summary_ms(cost_ns)


def loop_jitter(arm, rate_hz: float, seconds: float) -> dict:
    """The runtime's fixed-rate loop shape: sleep to the deadline, read state and frame, send."""
    period_ns = int(round(1e9 / rate_hz))
    ticks = int(seconds * rate_hz)
    late_ns, frame_age_ns, frame_transit_ns, missed = [], [], [], 0
    target = np.asarray(arm.robot.home_rad)
    next_ns = time.monotonic_ns() + period_ns
    for _ in range(ticks):
        wait_ns = next_ns - time.monotonic_ns()
        if wait_ns > 0:
            time.sleep(wait_ns / 1e9)
        now = time.monotonic_ns()
        late = now - next_ns
        if late >= period_ns:
            skipped = late // period_ns
            missed += int(skipped)
            next_ns += skipped * period_ns
            late -= skipped * period_ns
        late_ns.append(late)
        next_ns += period_ns
        state, frame = arm.read_state(), arm.read_image()
        if frame is not None and frame.source_stamp_ns:
            frame_age_ns.append(now - frame.source_stamp_ns)
            frame_transit_ns.append(frame.stamp_ns - frame.source_stamp_ns)
        arm.send(state.joint_pos_rad if state is not None else target, 1.0)
    return {"lateness": summary_ms(late_ns), "missed_ticks": missed, "ticks": ticks,
            "frame_age": summary_ms(frame_age_ns), "frame_transit": summary_ms(frame_transit_ns)}


def bench_transport(folder: Path, transport: str, seconds: float) -> dict:
    path, proc = start_bridge(folder, transport)
    arm = open_arm(path)
    try:
        arm.connect()
        arm.wait_ready(30)
        latency, send_cost = command_latency(arm, transport)
        jitter = {rate: loop_jitter(arm, rate, seconds) for rate in RATES_HZ}
        stats = arm.control("stats")
        return {"command_latency": latency, "send_cost": send_cost, "jitter": jitter,
                "bridge_seq_missing": stats["seq_missing"], "bridge_out_of_order": stats["out_of_order"],
                "bridge_overruns": stats["overruns"]}
    finally:
        arm.close()
        proc.terminate()
        proc.wait(10)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=8.0, help="seconds per loop rate (default 8)")
    p.add_argument("--realtime", action="store_true", help="SCHED_FIFO for this process (root or CAP_SYS_NICE)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    if args.realtime:  # before any thread starts, so that they all inherit it; children run at normal priority
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(REALTIME_PRIORITY))
    load_before = os.getloadavg()[0]
    tcp = summary_ms(tcp_round_trip_ns())
    with tempfile.TemporaryDirectory() as folder:
        results = {t: bench_transport(Path(folder), t, args.seconds) for t in ("zenoh", "can")}
    one_way = tcp["median_ms"] / 2
    z, c = results["zenoh"], results["can"]
    mode = "SCHED_FIFO" if args.realtime else "default scheduling"
    print(f"{mode}; load average at start {load_before:.2f} on {os.cpu_count()} cores")
    print(f"baseline raw TCP loopback round trip: median {tcp['median_ms']:.3f} ms, p99 {tcp['p99_ms']:.3f} ms "
          f"(one way ~{one_way:.3f} ms)")
    for name, r in results.items():
        lat, cost = r["command_latency"], r["send_cost"]
        print(f"{name}: command latency median {lat['median_ms']:.3f} ms, p99 {lat['p99_ms']:.3f} ms "
              f"({lat['median_ms'] / one_way:.1f}x raw TCP one way); send() median {cost['median_ms'] * 1e3:.0f} us, "
              f"p99 {cost['p99_ms'] * 1e3:.0f} us; bridge saw {r['bridge_seq_missing']} missing, "
              f"{r['bridge_out_of_order']} out of order")
        for rate, j in r["jitter"].items():
            print(f"  {rate:>3} Hz loop: lateness median {j['lateness']['median_ms']:.3f} ms, p99 "
                  f"{j['lateness']['p99_ms']:.3f} ms, max {j['lateness']['max_ms']:.3f} ms, missed "
                  f"{j['missed_ticks']}/{j['ticks']}; frame age median {j['frame_age']['median_ms']:.1f} ms, "
                  f"p99 {j['frame_age']['p99_ms']:.1f} ms (transit median {j['frame_transit']['median_ms']:.2f} ms)")
    print(f"CAN / Zenoh command latency: {c['command_latency']['median_ms'] / z['command_latency']['median_ms']:.2f}x "
          f"median, {c['command_latency']['p99_ms'] / z['command_latency']['p99_ms']:.2f}x p99")
    budget = z["jitter"][50]
    ok = budget["lateness"]["p99_ms"] <= 1.0 and budget["missed_ticks"] == 0
    print(f"DESIGN §6 budget, 50 Hz over Zenoh: p99 {budget['lateness']['p99_ms']:.3f} ms <= 1 ms and no missed "
          f"ticks: {'met' if ok else 'NOT met'}")
    if args.json:
        print(json.dumps({"tcp_round_trip": tcp, **results, "load_average": load_before, "realtime": args.realtime},
                         sort_keys=True))


if __name__ == "__main__":
    main()
