"""Link faults between the runtime and the arm: two network namespaces joined by a veth pair, faults by tc netem
and by taking the link down.

    sudo python bench/link_faults.py [--transport zenoh can] [--seconds 30] [--rate-hz 20] [--json FILE]

The bridge (``hypergoal-bridge``) runs in namespace ``hgarm<pid>`` at 10.213.<k>.1, the runtime (``hypergoal-run``,
the shipped pick_place bundle shown the stack example's goal so that it never stops at a goal, as in
bench/soak.py) in ``hghost<pid>`` at 10.213.<k>.2; nothing else is on that link and no traffic leaves it. The
Zenoh link is mutual TLS as shipped, with fresh keys whose arm certificate names the arm's address on the veth
link (``--insecure``: plain TCP), and without Zenoh's shared memory, which would otherwise carry every camera
frame past the link (both namespaces see the same /dev/shm). Scenarios, each with a fresh bridge and runtime, the
fault applied once the runtime has run ``SETTLE_S``:

- ``baseline``: no fault;
- ``loss10``, ``loss30``: ``tc qdisc add dev <veth> root netem loss 10%|30%`` on both ends (each direction);
- ``delay50``: ``netem delay 50ms`` on both ends (50 ms each way);
- ``cut``: ``ip link set <host veth> down``: how long until the arm holds (the bridge's watchdog event or its
  missed-command stop) and until the runtime exits 4, against command_timeout_s and obs/stop_timeout_s.

Per scenario: the runtime's summary (ticks, missed ticks, lateness, safety holds, commands sent, exit code and
reason), the bridge's ``ctl/stats`` after the run (commands received, sequence numbers missing, watchdog and
missed-command holds, limiter interventions) read over the restored link, and command latency (send time in the
runtime against the bridge's arrival stamp, as in bench/soak.py). Everything it made — namespaces, the veth pair,
qdiscs, processes, files — is removed on exit, also after an error or Ctrl-C. Needs root (``ip netns``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
import soak  # noqa: E402  (bench/soak.py: the instrumented children and the latency matching)

import numpy as np  # noqa: E402

REPO = soak.REPO
SCENARIOS = ("baseline", "loss10", "loss30", "delay50", "cut")
NETEM = {"loss10": ["loss", "10%"], "loss30": ["loss", "30%"], "delay50": ["delay", "50ms"]}
#: the runtime runs this long before the fault, so that its loop is in steady state [s]
SETTLE_S = 5.0
#: after a link cut, wait at most this long for the runtime to stop [s]
CUT_WAIT_S = 20.0
SUBNET = "10.213"


def netem_available() -> bool:
    """Whether this kernel has tc's netem qdisc (tried on the loopback of a scratch namespace)."""
    ns = f"hgprobe{os.getpid() % 100000}"
    subprocess.run(["ip", "netns", "add", ns], check=True, capture_output=True)
    try:
        got = subprocess.run(["ip", "netns", "exec", ns, "tc", "qdisc", "add", "dev", "lo", "root", "netem", "loss",
                              "1%"], capture_output=True, text=True)
        return got.returncode == 0
    finally:
        subprocess.run(["ip", "netns", "del", ns], capture_output=True)


class Netns:
    """The arm's and the host's namespaces and the link between them, removed by :meth:`close` (idempotent).

    With netem (``relay`` False) one veth pair joins them and faults are netem qdiscs on both ends. Without it (a
    kernel built without sch_netem) each joins a third namespace by its own veth pair, and :func:`relay_child` there
    forwards every Ethernet frame between the two (AF_PACKET), dropping each with the loss probability and holding
    it for the delay, per direction, as netem on both ends would; the link is still one IP subnet end to end.
    """

    def __init__(self, tag: str, octet: int, relay: bool):
        self.arm, self.host, self.mid = f"hgarm{tag}", f"hghost{tag}", f"hglink{tag}"
        self.arm_dev, self.host_dev = f"hga{tag}"[:15], f"hgh{tag}"[:15]
        self.arm_ip, self.host_ip = f"{SUBNET}.{octet}.1", f"{SUBNET}.{octet}.2"
        self.relay = relay
        self.made: list[str] = []
        self.relay_proc: subprocess.Popen | None = None
        self.control: Path | None = None

    def sh(self, *cmd: str, ns: str | None = None, check: bool = True) -> subprocess.CompletedProcess:
        full = (["ip", "netns", "exec", ns] if ns else []) + list(cmd)
        return subprocess.run(full, check=check, capture_output=True, text=True)

    def open(self, folder: Path) -> Netns:
        for ns in (self.arm, self.host) + ((self.mid,) if self.relay else ()):
            self.sh("ip", "netns", "add", ns)
            self.made.append(ns)
        ends = ((self.arm, self.arm_dev, self.arm_ip), (self.host, self.host_dev, self.host_ip))
        if self.relay:
            for ns, dev, _ in ends:
                self.sh("ip", "link", "add", dev, "netns", ns, "type", "veth", "peer", "name", f"{dev}m", "netns",
                        self.mid)
                self.sh("ip", "link", "set", f"{dev}m", "up", ns=self.mid)
        else:
            self.sh("ip", "link", "add", self.arm_dev, "netns", self.arm, "type", "veth", "peer", "name",
                    self.host_dev, "netns", self.host)
        for ns, dev, ip in ends:
            self.sh("ip", "addr", "add", f"{ip}/30", "dev", dev, ns=ns)
            if self.relay:  # whole frames with their checksums, so that the relay can send each one on as it came
                self.sh(sys.executable, str(Path(__file__).resolve()), "_offload_off", dev, ns=ns)
            self.sh("ip", "link", "set", dev, "up", ns=ns)
            self.sh("ip", "link", "set", "lo", "up", ns=ns)
        if self.relay:
            self.control = folder / "relay.json"
            self.control.write_text(json.dumps({"loss": 0.0, "delay_s": 0.0}))
            self.relay_proc = subprocess.Popen(
                ["ip", "netns", "exec", self.mid, sys.executable, str(Path(__file__).resolve()), "_relay",
                 f"{self.arm_dev}m", f"{self.host_dev}m", str(self.control)],
                stdout=open(folder / "relay.out", "w"), stderr=subprocess.STDOUT)
        return self

    def netem(self, args: list[str]) -> None:
        if self.relay:
            kind, value = args
            number = float(value.rstrip("%ms"))
            fault = {"loss": number / 100, "delay_s": 0.0} if kind == "loss" else {"loss": 0.0,
                                                                                    "delay_s": number / 1000}
            self._write_control(fault)
            return
        for ns, dev in ((self.arm, self.arm_dev), (self.host, self.host_dev)):
            self.sh("tc", "qdisc", "add", "dev", dev, "root", "netem", *args, ns=ns)

    def _write_control(self, fault: dict) -> None:
        tmp = self.control.with_suffix(".tmp")
        tmp.write_text(json.dumps(fault))
        os.replace(tmp, self.control)

    def clear_netem(self) -> None:
        if self.relay:
            self._write_control({"loss": 0.0, "delay_s": 0.0})
            return
        for ns, dev in ((self.arm, self.arm_dev), (self.host, self.host_dev)):
            self.sh("tc", "qdisc", "del", "dev", dev, "root", ns=ns, check=False)

    def relay_counts(self) -> dict:
        """The relay's counts so far (empty without a relay)."""
        if not self.relay:
            return {}
        try:
            return json.loads(self.control.with_name("relay_counts.json").read_text())
        except (OSError, ValueError):
            return {}

    def link(self, up: bool) -> None:
        self.sh("ip", "link", "set", self.host_dev, "up" if up else "down", ns=self.host)

    def close(self) -> None:
        if self.relay_proc is not None and self.relay_proc.poll() is None:
            self.relay_proc.terminate()
            try:
                self.relay_proc.wait(5)
            except subprocess.TimeoutExpired:
                self.relay_proc.kill()
        for ns in reversed(self.made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)  # takes its veth ends along
        self.made = []


def offload_off_child(dev: str) -> int:
    """Turn off transmit checksum offload (and with it segmentation offload) on ``dev``, as ``ethtool -K DEV tx
    off`` does (SIOCETHTOOL, ETHTOOL_STXCSUM): a frame relayed through a packet socket must carry its checksum."""
    import ctypes
    import fcntl
    import socket

    siocethtool, ethtool_stxcsum, ethtool_stso, ethtool_sgso = 0x8946, 0x17, 0x1F, 0x24
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        for cmd in (ethtool_stxcsum, ethtool_stso, ethtool_sgso):
            value = ctypes.create_string_buffer(struct.pack("II", cmd, 0))
            fcntl.ioctl(sock.fileno(), siocethtool, struct.pack("16sP", dev.encode(), ctypes.addressof(value)))
    return 0


def relay_child(dev_a: str, dev_b: str, control_file: str) -> int:
    """Forward Ethernet frames between ``dev_a`` and ``dev_b`` both ways; each frame is dropped with probability
    ``loss`` and sent ``delay_s`` after it arrived, as ``control_file`` (JSON, re-read every 50 ms) says. Prints its
    counts at exit (SIGTERM)."""
    import heapq
    import random
    import select
    import socket

    eth_p_all = 0x0003
    socks = []
    for dev in (dev_a, dev_b):
        s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(eth_p_all))
        s.bind((dev, 0))
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        s.setblocking(False)
        socks.append(s)
    peer = {socks[0]: socks[1], socks[1]: socks[0]}
    rng = random.Random(0)
    counts = {"forwarded": 0, "dropped": 0, "too_large": 0, "largest_frame": 0, "kernel_dropped": 0}
    fault, read_at, queue, n = {"loss": 0.0, "delay_s": 0.0}, 0.0, [], 0
    running = [True]
    signal.signal(signal.SIGTERM, lambda *_: running.__setitem__(0, False))

    def send(sock, frame):
        try:
            sock.send(frame)
            counts["forwarded"] += 1
        except OSError:
            counts["too_large"] += 1

    counts_file = Path(control_file).with_name("relay_counts.json")
    sol_packet, packet_statistics = 263, 6
    kernel_drops = [0, 0]
    while running[0]:
        now = time.monotonic()
        if now >= read_at:
            try:
                fault = json.loads(Path(control_file).read_text())
            except (OSError, ValueError):
                pass
            read_at = now + 0.05
            for i, sock in enumerate(socks):  # frames the kernel dropped before this relay read them (reset on read)
                kernel_drops[i] += struct.unpack("II", sock.getsockopt(sol_packet, packet_statistics, 8))[1]
            counts["kernel_dropped"] = sum(kernel_drops)
            tmp = counts_file.with_suffix(".tmp")
            tmp.write_text(json.dumps(counts))
            os.replace(tmp, counts_file)
        wait = min(0.05, max(0.0, queue[0][0] - now)) if queue else 0.05
        try:
            ready, _, _ = select.select(socks, [], [], wait)
        except InterruptedError:
            continue
        now = time.monotonic()
        for sock in ready:
            while True:
                try:
                    frame, addr = sock.recvfrom(1 << 16)
                except (BlockingIOError, InterruptedError):
                    break
                if addr[2] == socket.PACKET_OUTGOING:  # what this relay itself sent on
                    continue
                counts["largest_frame"] = max(counts["largest_frame"], len(frame))
                if fault["loss"] and rng.random() < fault["loss"]:
                    counts["dropped"] += 1
                elif fault["delay_s"]:
                    n += 1
                    heapq.heappush(queue, (now + fault["delay_s"], n, peer[sock], frame))
                else:
                    send(peer[sock], frame)
        while queue and queue[0][0] <= time.monotonic():
            _, _, sock, frame = heapq.heappop(queue)
            send(sock, frame)
    print(json.dumps(counts), flush=True)
    return 0


def make_keys(folder: Path, arm_ip: str) -> Path:
    """hypergoal-keys init, with the arm's certificate valid for its address on the veth link."""
    from hypergoal.drivers import keys

    keys.ARM_IP_ADDRESSES = (*keys.ARM_IP_ADDRESSES, arm_ip)
    keys.init(folder / "keys")
    return folder / "keys"


def arm_config(folder: Path, transport: str, net: Netns, keys: Path | None) -> Path:
    from hypergoal.config import config_path

    raw = yaml.safe_load(config_path(f"robots/{transport}.yaml").read_text())
    raw["description"] = str(config_path("robots/panda.yaml"))
    raw["robot_id"] = f"faults_{transport}"
    scheme = raw["zenoh"]["endpoint"].split("/", 1)[0]
    raw["zenoh"]["endpoint"] = f"{scheme}/{net.arm_ip}:7447"
    if keys is not None and isinstance(raw["zenoh"].get("tls"), dict):
        raw["zenoh"]["tls"]["keys"] = str(keys)
    if transport == "can":
        raw["can"]["host"], raw["can"]["port"] = net.arm_ip, 29536
    path = folder / f"{transport}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def stats_child(config_file: str, insecure: bool) -> int:
    """Print the arm's ctl/stats (with arrivals) as JSON: run inside the host namespace."""
    client = soak.StatsClient(Path(config_file), insecure)
    try:
        deadline = time.monotonic() + 15
        while True:
            try:
                print(json.dumps(client.stats(arrivals=True)))
                return 0
            except Exception:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
    finally:
        client.close()


_LOG_TIME = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}) .*no command for")


def watchdog_times(bridge_log: str) -> list[float]:
    """Wall-clock times [s since the epoch] of the bridge's watchdog holds, from its log."""
    out = []
    for line in bridge_log.splitlines():
        m = _LOG_TIME.match(line)
        if m:
            out.append(datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S,%f").timestamp())
    return out


def scenario(name: str, transport: str, net: Netns, folder: Path, seconds: float, rate_hz: float, insecure: bool,
             log) -> dict:
    work = folder / f"{transport}_{name}"
    work.mkdir()
    config_file = arm_config(work, transport, net, None if insecure else folder / "keys")
    sim_file = soak.sim_config(work, rate_hz)
    security = ["--insecure"] if insecure else []
    me, soak_py = str(Path(__file__).resolve()), str(Path(soak.__file__).resolve())
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), soak.NO_SHM_ENV: "off"}
    max_steps = int(round((seconds + (CUT_WAIT_S if name == "cut" else 0)) * rate_hz))
    sends_file = work / "sends.npy"
    bridge = subprocess.Popen(["ip", "netns", "exec", net.arm, sys.executable, soak_py, "_bridge", str(sim_file), "--",
                               "--transport", transport, "--config", str(config_file), "--task", "pick_place",
                               *security], env=env, stdout=open(work / "bridge.log", "w"), stderr=subprocess.STDOUT)
    runtime = None
    result: dict = {"scenario": name, "transport": transport}
    try:
        time.sleep(3.0)  # the bridge loads MuJoCo; the runtime waits ready_timeout_s for it anyway
        runtime = subprocess.Popen(
            ["ip", "netns", "exec", net.host, sys.executable, soak_py, "_runtime", str(sends_file),
             str(max_steps + 100), "--", "--goal", str(soak.GOAL_IMAGE), "--bundle", str(soak.BUNDLE), "--robot",
             str(config_file), "--rate-hz", f"{rate_hz:g}", "--max-steps", str(max_steps), "--json", "--log-level",
             "INFO", *security],
            env=env, stdout=open(work / "runtime.out", "w"), stderr=open(work / "runtime.err", "w"))
        # the fault comes SETTLE_S after the loop's first command (the runtime's ready wait varies with the load)
        started = time.monotonic()
        while runtime.poll() is None and "ready" not in (work / "runtime.err").read_text() \
                and time.monotonic() - started < 60:
            time.sleep(0.05)
        time.sleep(SETTLE_S)
        relay_at_fault = net.relay_counts()
        fault_wall, fault_mono = time.time(), time.monotonic()
        if name in NETEM:
            net.netem(NETEM[name])
        elif name == "cut":
            net.link(False)
        log(f"{transport} {name}: fault applied")
        if name == "cut":
            while runtime.poll() is None and time.monotonic() - fault_mono < CUT_WAIT_S:
                time.sleep(0.01)
            result["runtime_stopped_after_cut_s"] = (round(time.monotonic() - fault_mono, 3)
                                                     if runtime.poll() is not None else None)
        runtime.wait(seconds + CUT_WAIT_S + 60)
        relay_at_end = net.relay_counts()
        if relay_at_end:
            result["relay_after_fault"] = {k: relay_at_end[k] - relay_at_fault.get(k, 0) for k in
                                           ("forwarded", "dropped", "too_large", "kernel_dropped")}
        net.clear_netem()
        net.link(True)
        got = net.sh(sys.executable, me, "_stats", str(config_file), *(["--insecure"] if insecure else []),
                     ns=net.host, check=False)
        stats = json.loads(got.stdout) if got.returncode == 0 and got.stdout.strip() else {}
        if not stats:
            result["stats_error"] = got.stderr[-500:]
    finally:
        if runtime is not None and runtime.poll() is None:
            runtime.send_signal(signal.SIGINT)
            try:
                runtime.wait(20)
            except subprocess.TimeoutExpired:
                runtime.kill()
        bridge.send_signal(signal.SIGINT)
        try:
            bridge.wait(20)
        except subprocess.TimeoutExpired:
            bridge.kill()
        net.clear_netem()
        net.link(True)
    text = (work / "runtime.out").read_text()
    try:
        summary = json.loads(text)
    except json.JSONDecodeError:
        summary = {"stderr_tail": (work / "runtime.err").read_text()[-800:]}
    result["runtime_exit_code"] = runtime.returncode
    result["runtime"] = {k: summary.get(k) for k in ("result", "reason", "steps", "missed_ticks", "lateness_ms_median",
                                                     "lateness_ms_p99", "commands_sent", "safety", "stderr_tail")
                         if k in summary}
    if stats:
        arrivals = sorted((tuple(a) for a in stats.pop("arrivals")), key=lambda a: a[2])
        sends = np.load(sends_file) if sends_file.exists() else np.zeros((0, 2), np.int64)
        modulo = soak.CAN_SEQ_MODULO if transport == "can" else soak.ZENOH_SEQ_MODULO
        after = [a for a in arrivals if a[2] >= _mono_ns_of(fault_mono)] if name != "baseline" else arrivals
        result["latency_after_fault"] = soak.ms(soak.match_latency_ns(sends, after, modulo)) if len(sends) else {}
        result["bridge"] = {k: stats.get(k) for k in ("commands_received", "seq_missing", "out_of_order",
                                                      "watchdog_holds", "ticks", "overruns", "limits", "lease")}
    bridge_log = (work / "bridge.log").read_text()
    if name == "cut" and sends_file.exists():  # the loop sends a hold every tick while stale, until it stops
        sends = np.load(sends_file)
        if len(sends):
            result["runtime_last_command_after_cut_s"] = round(sends[-1, 1] / 1e9 - fault_mono, 3)
    if name == "cut":
        holds = [t - fault_wall for t in watchdog_times(bridge_log) if t >= fault_wall - 0.002]
        result["arm_watchdog_hold_after_cut_s"] = round(holds[0], 3) if holds else None
    result["bridge_log_tail"] = bridge_log[-600:] if not stats else None
    return result


def _mono_ns_of(mono_s: float) -> int:
    return int(mono_s * 1e9)


def timeouts(transport: str) -> dict:
    from hypergoal.config import config_path, load_runtime_settings

    arm = yaml.safe_load(config_path(f"robots/{transport}.yaml").read_text())
    rt = load_runtime_settings()
    return {"command_timeout_s": arm.get("command_timeout_s"), "obs_timeout_s": rt.obs_timeout_s,
            "stop_timeout_s": rt.stop_timeout_s}


def lines(r: dict) -> list[str]:
    rt, b = r["runtime"], r.get("bridge") or {}
    lat = r.get("latency_after_fault") or {}
    safety = {k: v for k, v in (rt.get("safety") or {}).items() if v}
    limits = {k: v for k, v in (b.get("limits") or {}).items() if v and k != "position_per_joint"}
    out = [f"{r['transport']:5s} {r['scenario']:8s} exit {r['runtime_exit_code']} {rt.get('result')}: "
           f"{rt.get('steps')} ticks, missed {rt.get('missed_ticks')}, lateness p99 {rt.get('lateness_ms_p99')} ms, "
           f"safety {safety}; sent {rt.get('commands_sent')}, arm received {b.get('commands_received')} (seq missing "
           f"{b.get('seq_missing')}, out of order {b.get('out_of_order')}), watchdog holds {b.get('watchdog_holds')}, "
           f"limits {limits}; latency after the fault median {lat.get('median_ms')} ms, p99 {lat.get('p99_ms')} ms, "
           f"max {lat.get('max_ms')} ms"]
    if r.get("relay_after_fault"):
        out.append(f"      relay from the fault on: {r['relay_after_fault']}")
    if r["scenario"] == "cut":
        out.append(f"      cut: arm holds (watchdog) {r.get('arm_watchdog_hold_after_cut_s')} s after it; the "
                   f"runtime's "
                   f"last command {r.get('runtime_last_command_after_cut_s')} s after it, its process ended "
                   f"{r.get('runtime_stopped_after_cut_s')} s after it: {rt.get('reason') or rt.get('stderr_tail')}")
    if r.get("stats_error"):
        out.append(f"      ctl/stats failed: {r['stats_error']}")
    return out


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "_stats":
        return stats_child(sys.argv[2], "--insecure" in sys.argv[3:])
    if len(sys.argv) > 1 and sys.argv[1] == "_offload_off":
        return offload_off_child(sys.argv[2])
    if len(sys.argv) > 1 and sys.argv[1] == "_relay":
        return relay_child(*sys.argv[2:5])
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--transport", nargs="+", choices=("zenoh", "can"), default=["zenoh", "can"])
    p.add_argument("--scenario", nargs="+", choices=SCENARIOS, default=list(SCENARIOS))
    p.add_argument("--seconds", type=float, default=30.0, help="each scenario's run (default 30)")
    p.add_argument("--rate-hz", type=float, default=20.0, help="control rate (default 20, the bundle's)")
    p.add_argument("--insecure", action="store_true", help="plain TCP instead of mutual TLS")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    if os.geteuid() != 0:
        print("bench/link_faults.py needs root for ip netns and tc; run it with sudo.", file=sys.stderr)
        return 1
    log = lambda text: print(time.strftime("%H:%M:%S"), text, flush=True)  # noqa: E731
    tag = str(os.getpid() % 100000)
    relay = not netem_available()
    net = Netns(tag, 1 + os.getpid() % 250, relay)
    folder = Path(tempfile.mkdtemp(prefix="link_faults_"))
    stop = lambda *_: (_ for _ in ()).throw(KeyboardInterrupt)  # noqa: E731  SIGTERM cleans up as Ctrl-C does
    signal.signal(signal.SIGTERM, stop)
    results = {**soak.git_commit(), "rate_hz": args.rate_hz, "seconds": args.seconds, "settle_s": SETTLE_S,
               "zenoh_link": "plain TCP (--insecure)" if args.insecure else "mutual TLS",
               "faults_by": "relay (no sch_netem in this kernel)" if relay else "tc netem",
               "load1_start": os.getloadavg()[0], "timeouts": {t: timeouts(t) for t in args.transport}, "runs": []}
    try:
        net.open(folder)
        if not args.insecure:
            make_keys(folder, net.arm_ip)
        for transport in args.transport:
            for name in args.scenario:
                r = scenario(name, transport, net, folder, args.seconds, args.rate_hz, args.insecure, log)
                r["load1"] = os.getloadavg()[0]
                results["runs"].append(r)
                for line in lines(r):
                    print(line, flush=True)
                if args.json:
                    args.json.parent.mkdir(parents=True, exist_ok=True)
                    args.json.write_text(json.dumps(results, indent=1, default=str) + "\n")
    finally:
        net.close()
        if (folder / "relay.out").exists():
            results["relay_counts"] = (folder / "relay.out").read_text().strip()[-500:]
            print(f"relay: {results['relay_counts']}")
            if args.json:
                args.json.write_text(json.dumps(results, indent=1, default=str) + "\n")
        shutil.rmtree(folder, ignore_errors=True)
        left = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
        if net.arm in left or net.host in left:
            print(f"could not remove the namespaces {net.arm}, {net.host}: remove them with ip netns del",
                  file=sys.stderr)
    print(f"faults by {results['faults_by']}; commit {results['commit'][:12]}, load average at start "
          f"{results['load1_start']:.2f} on "
          f"{os.cpu_count()} cores, timeouts {results['timeouts']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
