"""Soak: hypergoal-run against hypergoal-bridge for a long time at a fixed rate, over Zenoh or over CAN.

    python bench/soak.py --transport zenoh|can [--seconds 3600] [--rate-hz 50] [--json FILE]

Two real processes, started as the commands are: the bridge (``hypergoal.sim_bridge.bridge.main``, its simulator at
``--rate-hz`` instead of config/sim.yaml's 20 Hz, so that the runtime's arm-rate check passes) and the runtime
(``hypergoal.runtime.cli.main``: the shipped pick_place bundle, its real policy, control loop and safety filter,
``--max-steps`` = seconds x rate). The goal is the stack example's goal image while the arm's scene is pick_place,
so the latent distance never falls below epsilon and the loop runs to its step limit (exit 3) instead of stopping at
a goal. Each arm config is a copy of the shipped one with its own robot id and free loopback ports, so a Zenoh and a
CAN soak can run at once.

Measured:
- missed ticks and tick lateness (the runtime's own ``--json`` summary), bridge overruns (``ctl/stats``);
- command latency: the runtime's send time (``time.monotonic_ns()`` taken as the loop hands each command to the
  driver's ``send``; the runtime child records it per sequence number in a preallocated array, nothing else in the
  runtime changes) against the bridge's arrival stamp for the same sequence number (``ctl/stats?arrivals``, polled
  every ``ARRIVALS_POLL_S``, which is less than the 4096 arrivals the bridge keeps); both are CLOCK_MONOTONIC on this
  host;
- RSS of both processes (``/proc/PID/status`` VmRSS) and the 1-minute load average every ``SAMPLE_S``;
- commands sent (runtime) against commands received, sequence numbers missing and out of order (bridge).

The figures and the command behind them are in docs/campaign.md.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
#: the goal shown to the pick_place policy: another task's arrangement, never reached on the pick_place scene
GOAL_IMAGE = REPO / "examples" / "stack" / "goal.png"
BUNDLE = REPO / "models" / "pick_place_full"
SAMPLE_S = 10.0
#: the bridge keeps its last 4096 arrivals (82 s at 50 Hz): polled well inside that
ARRIVALS_POLL_S = 30.0
CAN_SEQ_MODULO = 1 << 16
ZENOH_SEQ_MODULO = 1 << 32
#: the first RSS sample counted as "start": after the first minute, once the loop runs and buffers are allocated
RSS_WARMUP_S = 60.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def git_commit() -> dict:
    """The commit the processes were started from, and whether the code folders differ from it."""
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--short", "--", "runtime", "drivers", "sim_bridge", "hypergoal",
                            "config"], cwd=REPO, capture_output=True, text=True).stdout.split("\n")
    return {"commit": head, "uncommitted_code_files": [line.strip() for line in dirty if line.strip()]}


# -- the two children -------------------------------------------------------------------------------------------------
#: set to "off" (bench/link_faults.py does): the children's Zenoh sessions without shared memory, so that every
#: byte, camera frames included, crosses the network link; Zenoh otherwise hands payloads over 3 KiB to a peer on
#: the same host through /dev/shm
NO_SHM_ENV = "HYPERGOAL_BENCH_ZENOH_SHM"


def _zenoh_without_shm() -> None:
    if os.environ.get(NO_SHM_ENV) != "off":
        return
    from hypergoal.drivers import zenoh_session

    make = zenoh_session.session_config

    def without_shm(*args, **kwargs):
        config = make(*args, **kwargs)
        config.insert_json5("transport/shared_memory/enabled", "false")
        return config
    zenoh_session.session_config = without_shm


def bridge_child(sim_config: str, argv: list[str]) -> int:
    """hypergoal-bridge with its simulator config read from ``sim_config``."""
    import hypergoal.sim_bridge.bridge as bridge
    from hypergoal.config import load_sim_config

    bridge.load_sim_config = lambda path=None: load_sim_config(path or sim_config)
    _zenoh_without_shm()
    return bridge.main(argv)


def runtime_child(sends_file: str, max_sends: int, argv: list[str]) -> int:
    """hypergoal-run, with each command's send time recorded by sequence number into ``sends_file`` (.npy, rows of
    (seq, send [ns])) at exit. The arrays are filled up front so that their pages do not grow RSS during the soak."""
    from hypergoal.drivers.can_arm import CanArm
    from hypergoal.drivers.zenoh_arm import ZenohArm
    from hypergoal.runtime import cli

    sends = np.full((max_sends, 2), -1, dtype=np.int64)
    count = [0]

    def recording(send):
        def wrapped(self, joint_targets_rad, gripper):
            t_ns = time.monotonic_ns()
            sent = send(self, joint_targets_rad, gripper)
            if count[0] < max_sends:
                sends[count[0]] = (sent.seq, t_ns)
                count[0] += 1
            return sent
        return wrapped

    for cls in (ZenohArm, CanArm):
        cls.send = recording(cls.send)
    _zenoh_without_shm()
    try:
        return cli.main(argv)
    finally:
        np.save(sends_file, sends[:count[0]])


# -- the parent -------------------------------------------------------------------------------------------------------
def arm_config(folder: Path, transport: str) -> Path:
    """A copy of config/robots/<transport>.yaml with its own robot id and free loopback ports."""
    from hypergoal.config import config_path

    raw = yaml.safe_load(config_path(f"robots/{transport}.yaml").read_text())
    raw["description"] = str(config_path("robots/panda.yaml"))
    raw["robot_id"] = f"soak_{transport}"
    scheme = raw["zenoh"]["endpoint"].split("/", 1)[0]  # tls (mutual TLS, the default) or tcp: kept as shipped
    raw["zenoh"]["endpoint"] = f"{scheme}/127.0.0.1:{free_port()}"
    if transport == "can":
        raw["can"]["port"] = free_port()
    path = folder / f"{transport}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def secure_link(config_file: Path) -> bool:
    """Whether the config's Zenoh link is mutual TLS (``tls/`` endpoint)."""
    return yaml.safe_load(config_file.read_text())["zenoh"]["endpoint"].startswith("tls/")


def make_keys(folder: Path) -> Path:
    """A fresh CA, arm and host certificate in ``folder/keys`` (hypergoal-keys init), used through $HYPERGOAL_KEYS
    by both children and by this process's ctl/stats session."""
    keys = folder / "keys"
    subprocess.run([sys.executable, "-m", "hypergoal.drivers.keys", "init", str(keys)], check=True,
                   capture_output=True)
    os.environ["HYPERGOAL_KEYS"] = str(keys)
    return keys


def sim_config(folder: Path, rate_hz: float) -> Path:
    from hypergoal.config import config_path

    raw = yaml.safe_load(config_path("sim.yaml").read_text())
    raw["control_hz"] = rate_hz
    path = folder / "sim.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def security_args(command: str, insecure: bool) -> list[str]:
    """``--insecure`` when asked for and this checkout's command has the option, else nothing."""
    if not insecure:
        return []
    helptext = subprocess.run([sys.executable, "-m", command, "--help"], capture_output=True, text=True).stdout
    return ["--insecure"] if "--insecure" in helptext else []


def rss_kb(pid: int) -> int | None:
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


class StatsClient:
    """ctl/stats of the soaked arm over its own Zenoh session (a client, as the runtime is)."""

    def __init__(self, config_file: Path, insecure: bool):
        from hypergoal.drivers.arm_config import load_arm_config
        from hypergoal.drivers.zenoh_session import open_session
        from hypergoal.wire import DropCounter, ZenohKeys

        try:
            self.config = load_arm_config(config_file, insecure=insecure)
        except TypeError:  # a checkout without the insecure option
            self.config = load_arm_config(config_file)
        self.session = open_session(self.config.zenoh)
        self.keys = ZenohKeys(self.config.robot_id)
        self.drops = DropCounter()

    def stats(self, arrivals: bool = False) -> dict:
        from hypergoal.drivers.zenoh_session import query

        return query(self.session, self.keys.ctl("stats" + ("?arrivals" if arrivals else "")), None,
                     self.config.query_timeout_s, self.drops)

    def close(self) -> None:
        self.session.close()


def wait_for_bridge(client: StatsClient, bridge: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if bridge.poll() is not None:
            raise SystemExit(f"the bridge exited with {bridge.returncode} before it answered ctl/stats")
        try:
            client.stats()
            return
        except Exception:  # not up yet (ArmError from the query)
            time.sleep(0.5)
    raise SystemExit(f"the bridge did not answer ctl/stats within {timeout_s:g} s")


def match_latency_ns(sends: np.ndarray, arrivals: list[tuple[str, int, int]], modulo: int) -> np.ndarray:
    """Arrival - send [ns] per arrival: the send with the arrival's sequence number (modulo the wire's) that is the
    latest one sent before the arrival."""
    seq_mod = sends[:, 0] % modulo
    order = np.lexsort((sends[:, 1], seq_mod))
    seq_sorted, t_sorted = seq_mod[order], sends[order, 1]
    out = []
    for _, seq, arrival_ns in arrivals:
        lo, hi = np.searchsorted(seq_sorted, seq, "left"), np.searchsorted(seq_sorted, seq, "right")
        if lo == hi:
            continue
        k = np.searchsorted(t_sorted[lo:hi], arrival_ns, "right") - 1
        if k >= 0:
            out.append(arrival_ns - t_sorted[lo + k])
    return np.asarray(out, dtype=np.int64)


def ms(values_ns: np.ndarray) -> dict:
    v = np.asarray(values_ns, dtype=float) / 1e6
    if not v.size:
        return {"n": 0}
    return {"median_ms": round(float(np.median(v)), 3), "p99_ms": round(float(np.percentile(v, 99)), 3),
            "p999_ms": round(float(np.percentile(v, 99.9)), 3), "max_ms": round(float(v.max()), 3), "n": int(v.size)}


def soak(transport: str, seconds: float, rate_hz: float, insecure: bool, folder: Path, log) -> dict:
    config_file, sim_file = arm_config(folder, transport), sim_config(folder, rate_hz)
    tls = secure_link(config_file) and not insecure
    if tls:
        make_keys(folder)
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    max_steps = int(round(seconds * rate_hz))
    sends_file = folder / "sends.npy"
    bridge_security = security_args("hypergoal.sim_bridge.bridge", insecure)
    run_security = security_args("hypergoal.runtime.cli", insecure)
    me = str(Path(__file__).resolve())
    bridge_cmd = [sys.executable, me, "_bridge", str(sim_file), "--", "--transport", transport, "--config",
                  str(config_file), "--task", "pick_place", *bridge_security]
    run_cmd = [sys.executable, me, "_runtime", str(sends_file), str(max_steps + 100), "--", "--goal",
               str(GOAL_IMAGE), "--bundle", str(BUNDLE), "--robot", str(config_file), "--rate-hz", f"{rate_hz:g}",
               "--max-steps", str(max_steps), "--json", *run_security]
    provenance = git_commit()
    log(f"{transport}: commit {provenance['commit'][:12]}; bridge: {' '.join(bridge_cmd)}")
    bridge = subprocess.Popen(bridge_cmd, env=env, stdout=open(folder / "bridge.out", "w"),
                              stderr=subprocess.STDOUT)
    client = runtime = None
    samples, arrivals, poll_gaps = [], {}, 0
    try:
        client = StatsClient(config_file, insecure=insecure)
        wait_for_bridge(client, bridge, 120)
        log(f"{transport}: bridge up; runtime: {' '.join(run_cmd)}")
        runtime = subprocess.Popen(run_cmd, env=env, stdout=open(folder / "runtime.out", "w"),
                                   stderr=open(folder / "runtime.err", "w"))
        started = time.monotonic()
        next_sample, next_poll, newest_seen = started, started + ARRIVALS_POLL_S, None
        while runtime.poll() is None:
            now = time.monotonic()
            if now >= next_sample:
                samples.append({"t_s": round(now - started, 1), "bridge_rss_kb": rss_kb(bridge.pid),
                                "runtime_rss_kb": rss_kb(runtime.pid), "load1": os.getloadavg()[0]})
                next_sample += SAMPLE_S
                if len(samples) % 30 == 1:
                    log(f"{transport}: {samples[-1]}")
            if now >= next_poll:
                try:
                    got = client.stats(arrivals=True)["arrivals"]
                except Exception as err:  # a missed poll is counted, the soak goes on
                    log(f"{transport}: ctl/stats?arrivals failed: {err}")
                    got = []
                if got and newest_seen is not None and got[0][2] > newest_seen:
                    poll_gaps += 1  # the bridge's ring turned over between two polls: arrivals not seen
                for source, seq, t in got:
                    arrivals[(source, seq, t)] = None
                if got:
                    newest_seen = got[-1][2]
                next_poll += ARRIVALS_POLL_S
            time.sleep(max(0.0, min(next_sample, next_poll) - time.monotonic()))
        time.sleep(1.0)  # the last commands land
        final = client.stats(arrivals=True)
        for source, seq, t in final.pop("arrivals"):
            arrivals[(source, seq, t)] = None
    finally:
        if runtime is not None and runtime.poll() is None:
            runtime.send_signal(signal.SIGINT)
            runtime.wait(30)
        if client is not None:
            client.close()
        bridge.send_signal(signal.SIGINT)
        try:
            bridge.wait(30)
        except subprocess.TimeoutExpired:
            bridge.kill()
    out_text = (folder / "runtime.out").read_text()
    try:
        summary = json.loads(out_text)
    except json.JSONDecodeError:
        raise SystemExit(f"the runtime exited {runtime.returncode} without a JSON summary: "
                         f"{(folder / 'runtime.err').read_text()[-2000:]} {out_text[-2000:]}") from None
    sends = np.load(sends_file)
    sources = set(s for s, _, _ in arrivals)
    modulo = CAN_SEQ_MODULO if transport == "can" else ZENOH_SEQ_MODULO
    latency = match_latency_ns(sends, sorted(arrivals, key=lambda a: a[2]), modulo)
    rss = [s for s in samples if s["t_s"] >= min(RSS_WARMUP_S, seconds / 4)] or samples
    received = final["commands_received"]
    return {
        "transport": transport, "seconds_planned": seconds, "rate_hz": rate_hz, **provenance,
        "zenoh_link": "mutual TLS" if tls else ("plain TCP (--insecure)" if insecure else "plain TCP"),
        "runtime_exit_code": runtime.returncode, "bridge_exit_code": bridge.returncode,
        "runtime": {k: summary.get(k) for k in ("result", "reason", "steps", "missed_ticks", "lateness_ms_median",
                                               "lateness_ms_p99", "step_ms_median", "step_ms_p99", "commands_sent",
                                               "safety")},
        "commands_sent": int(summary.get("commands_sent", len(sends))), "sends_recorded": int(len(sends)),
        "commands_received": received, "commands_lost": int(summary.get("commands_sent", len(sends))) - received,
        "seq_missing": final["seq_missing"], "out_of_order": final["out_of_order"], "command_sources": len(sources),
        "bridge_ticks": final["ticks"], "bridge_overruns": final["overruns"], "bridge_dropped": final["dropped"],
        "watchdog_holds": final["watchdog_holds"], "latency": ms(latency), "latency_matched": int(latency.size),
        "arrival_poll_gaps": poll_gaps,
        "rss_kb": {"bridge_start": rss[0]["bridge_rss_kb"], "bridge_end": rss[-1]["bridge_rss_kb"],
                   "bridge_max": max(s["bridge_rss_kb"] or 0 for s in rss),
                   "runtime_start": rss[0]["runtime_rss_kb"], "runtime_end": rss[-1]["runtime_rss_kb"],
                   "runtime_max": max(s["runtime_rss_kb"] or 0 for s in rss)},
        "load1": {"median": round(float(np.median([s["load1"] for s in samples])), 2) if samples else None,
                  "max": round(max(s["load1"] for s in samples), 2) if samples else None},
        "samples": samples,
    }


def report_lines(r: dict) -> list[str]:
    rt, lat, rss = r["runtime"], r["latency"], r["rss_kb"]
    mb = lambda kb: f"{kb / 1024:.1f} MB"  # noqa: E731
    return [
        f"{r['transport']} soak, {rt['steps']} ticks at {r['rate_hz']:g} Hz ({rt['steps'] / r['rate_hz']:.0f} s), "
        f"commit {r['commit'][:12]}, Zenoh link {r['zenoh_link']}: runtime {rt['result']} "
        f"(exit {r['runtime_exit_code']})",
        f"  missed ticks {rt['missed_ticks']}; lateness median {rt['lateness_ms_median']} ms, p99 "
        f"{rt['lateness_ms_p99']} ms; step compute median {rt['step_ms_median']} ms, p99 {rt['step_ms_p99']} ms; "
        f"bridge overruns {r['bridge_overruns']} of {r['bridge_ticks']} ticks",
        f"  command latency median {lat.get('median_ms')} ms, p99 {lat.get('p99_ms')} ms, p99.9 {lat.get('p999_ms')} "
        f"ms, max {lat.get('max_ms')} ms over {r['latency_matched']} commands ({r['arrival_poll_gaps']} poll gaps)",
        f"  commands sent {r['commands_sent']}, received {r['commands_received']}, lost {r['commands_lost']}; "
        f"sequence missing {r['seq_missing']}, out of order {r['out_of_order']}; watchdog holds "
        f"{r['watchdog_holds']}",
        f"  RSS bridge {mb(rss['bridge_start'])} -> {mb(rss['bridge_end'])} (max {mb(rss['bridge_max'])}), runtime "
        f"{mb(rss['runtime_start'])} -> {mb(rss['runtime_end'])} (max {mb(rss['runtime_max'])}); load average "
        f"median {r['load1']['median']}, max {r['load1']['max']} on {os.cpu_count()} cores",
    ]


def keep_logs(folder: Path, json_file: Path | None) -> None:
    """The children's logs next to the JSON figures (``<stem>.bridge.log``, ``<stem>.runtime.log``,
    ``<stem>.runtime_stdout.log``)."""
    if json_file is None:
        return
    json_file.parent.mkdir(parents=True, exist_ok=True)
    for name, suffix in (("bridge.out", "bridge"), ("runtime.err", "runtime"), ("runtime.out", "runtime_stdout")):
        if (folder / name).exists():
            shutil.copyfile(folder / name, json_file.with_name(f"{json_file.stem}.{suffix}.log"))


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] in ("_bridge", "_runtime"):
        child, rest = sys.argv[1], sys.argv[2:]
        split = rest.index("--")
        if child == "_bridge":
            return bridge_child(rest[0], rest[split + 1:])
        return runtime_child(rest[0], int(rest[1]), rest[split + 1:])
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--transport", choices=("zenoh", "can"), required=True)
    p.add_argument("--seconds", type=float, default=3600.0, help="soak length (default one hour)")
    p.add_argument("--rate-hz", type=float, default=50.0, help="control rate of runtime and arm (default 50)")
    p.add_argument("--insecure", action="store_true",
                   help="plain TCP for the Zenoh link (default: the shipped config's, mutual TLS with fresh keys)")
    p.add_argument("--json", type=Path, default=None, help="also write every figure and RSS sample here")
    args = p.parse_args()
    log = lambda text: print(time.strftime("%H:%M:%S"), text, flush=True)  # noqa: E731
    folder = Path(tempfile.mkdtemp(prefix=f"soak_{args.transport}_"))
    try:
        result = soak(args.transport, args.seconds, args.rate_hz, args.insecure, folder, log)
    finally:
        keep_logs(folder, args.json)
        for name in ("bridge.out", "runtime.err"):
            if (folder / name).exists():
                tail = (folder / name).read_text()[-3000:]
                if tail.strip():
                    log(f"{name} (tail):\n{tail}")
        shutil.rmtree(folder, ignore_errors=True)
    for line in report_lines(result):
        print(line, flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
