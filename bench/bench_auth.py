"""What the Zenoh link's mutual TLS and access control cost (docs/security.md): the bridge over ``tls/`` as shipped
against the same bridge with ``--insecure`` (plain TCP), measured in one run.

    python bench/bench_auth.py [--rounds 3] [--json]

Per link and round: the time from opening a host session to ``wait_ready`` returning (TLS handshake, access
control, routes, the command lease), and the one-way command latency host -> bridge (bench_wire.py's measurement:
the client's send stamp against the bridge's arrival stamp, both CLOCK_MONOTONIC on this host). Printed as medians
and p99 over all rounds, and as the ratio TLS / plain TCP. Keys: a fresh ``hypergoal-keys init`` in a temporary
folder.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_wire import command_latency, free_port, normal_priority  # noqa: E402

from hypergoal.config import config_path  # noqa: E402
from hypergoal.drivers.arm_config import load_arm_config  # noqa: E402
from hypergoal.drivers.keys import KEYS_ENV, init  # noqa: E402
from hypergoal.drivers.registry import open_arm  # noqa: E402

LINKS = ("tls", "tcp")


def start_bridge(folder: Path, insecure: bool) -> tuple[Path, subprocess.Popen]:
    raw = yaml.safe_load(config_path("robots/zenoh.yaml").read_text())
    raw["description"] = str(config_path("robots/panda.yaml"))
    raw["zenoh"]["endpoint"] = f"tls/127.0.0.1:{free_port()}"
    path = folder / f"zenoh_{'tcp' if insecure else 'tls'}.yaml"
    path.write_text(yaml.safe_dump(raw))
    proc = subprocess.Popen([sys.executable, "-m", "hypergoal.sim_bridge.bridge", "--transport", "zenoh",
                             "--config", str(path), "--task", "reach", *(["--insecure"] if insecure else [])],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, preexec_fn=normal_priority)
    return path, proc


def one_round(path: Path, insecure: bool) -> tuple[float, list[float]]:
    """(connect to ready [ms], one-way command latencies [ms])."""
    arm = open_arm(load_arm_config(path, insecure=insecure))
    t0 = time.monotonic()
    arm.connect()
    try:
        arm.wait_ready(30)
        ready_ms = (time.monotonic() - t0) * 1e3
        latency, _cost = command_latency(arm, "zenoh")
        return ready_ms, latency
    finally:
        arm.close()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3, help="host sessions per link (default 3)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        init(folder / "keys")
        os.environ[KEYS_ENV] = str(folder / "keys")
        for link in LINKS:
            path, proc = start_bridge(folder, insecure=link == "tcp")
            try:
                one_round(path, link == "tcp")  # warm-up: the bridge's first second is not measured
                rounds = [one_round(path, link == "tcp") for _ in range(args.rounds)]
            finally:
                proc.terminate()
                proc.wait(10)
            ready = [r[0] for r in rounds]
            latency = [r[1] for r in rounds]
            results[link] = {"ready_ms": ready, "latency": latency}
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {args.rounds} host sessions per link")
    summary = {}
    for link in LINKS:
        ready = np.asarray(results[link]["ready_ms"])
        medians = [r["median_ms"] for r in results[link]["latency"]]
        p99s = [r["p99_ms"] for r in results[link]["latency"]]
        summary[link] = {"ready_median_ms": float(np.median(ready)), "latency_median_ms": float(np.median(medians)),
                         "latency_p99_ms": float(np.median(p99s))}
        s = summary[link]
        print(f"{link}: connect to ready median {s['ready_median_ms']:.0f} ms; command latency median "
              f"{s['latency_median_ms']:.3f} ms, p99 {s['latency_p99_ms']:.3f} ms (median over rounds)")
    tls, tcp = summary["tls"], summary["tcp"]
    print(f"TLS / plain TCP: connect to ready {tls['ready_median_ms'] / tcp['ready_median_ms']:.2f}x, command "
          f"latency {tls['latency_median_ms'] / tcp['latency_median_ms']:.2f}x median, "
          f"{tls['latency_p99_ms'] / tcp['latency_p99_ms']:.2f}x p99")
    if args.json:
        print(json.dumps({"summary": summary, "rounds": results}, sort_keys=True))


if __name__ == "__main__":
    main()
