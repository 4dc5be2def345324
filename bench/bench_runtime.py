"""Runtime benchmark (DESIGN §6): per-step compute of the ONNX runtime vs torch eager on the same checkpoint, in one
run, for the full variant and the G-variant; runtime RSS and start-to-first-command time.

    python bench/bench_runtime.py [--full models/pick_place_d0_full.pt] [--goal G_MODEL.pt] [--profile]

Per-step = one control tick's policy work from a raw 128x128 frame and joint state: encode (z_(t-1) cached),
the action chunk (full: the policy graph, hypernetwork and target MLP in one; G: the target MLP in numpy with the
theta of set_goal), ensembling, de-normalisation. Both sides run batch 1 on one thread. Frames are camera frames of
the simulated scene, so the inputs are realistic. "full (hypernet graph)" is the same checkpoint exported the
earlier way (a hypernet graph that gives theta, the target MLP in numpy), the baseline of the same run. Each row
also splits the step: the median of each graph run alone, and the rest (numpy, Python). ``--profile`` prints
onnxruntime's per-operator times of each head graph. The load average is printed with the figures.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch

from hypergoal.export.bundle import export_bundle
from hypergoal.manifest import EARLIER_VARIANT_GRAPHS, VARIANT_GRAPHS
from hypergoal.runtime.policy import Policy
from hypergoal.sim_bridge.episode import run_expert_episode
from hypergoal.sim_bridge.sim_arm import SimArm
from hypergoal.training.checkpoint import load_checkpoint
from hypergoal.evaluation.rollout import TorchAgent

ROOT = Path(__file__).resolve().parents[1]
#: the goal threshold the timed bundles carry (a checkpoint without its demos carries none; timing does not use it)
TIMING_EPSILON = 1.5

_RSS_PROBE = """
import sys, time, numpy as np
t0 = time.monotonic()
from hypergoal.runtime.policy import Policy
p = Policy.from_bundle(sys.argv[1])
frames = np.load(sys.argv[2])
p.set_goal(frames[-1])
for f in frames:
    p.step(f, np.zeros(7, np.float32), 1.0)
bad = sorted({'torch', 'mujoco'} & set(sys.modules))
# peak RSS of this process image (ru_maxrss would include the parent's peak: Linux keeps it across execve)
hwm_kb = next(int(line.split()[1]) for line in open('/proc/self/status') if line.startswith('VmHWM'))
print(hwm_kb / 1024, time.monotonic() - t0, ','.join(bad) or '-')
"""


def _frames(count: int) -> tuple[np.ndarray, np.ndarray]:
    with SimArm() as arm:
        ep = run_expert_episode(arm, "pick_place", "d0", 10001, record_images=True)
    idx = np.linspace(0, len(ep.images) - 1, count).astype(int)
    joints = np.asarray(ep.joint_pos)[idx]
    return np.asarray(ep.images)[idx], joints.astype(np.float32)


def _time(fn, frames, joints, repeats: int) -> np.ndarray:
    out = []
    for r in range(repeats):
        for image, q in zip(frames, joints):
            t = time.perf_counter()
            fn(image, q)
            out.append(time.perf_counter() - t)
    return np.array(out[len(frames):]) * 1e3  # drop the first pass (warm-up)


def untrained_like(ckpt_path: Path, variant: str, out: Path) -> Path:
    """A checkpoint of ``variant`` with the sizes, encoder and statistics of ``ckpt_path`` and fresh weights for
    the rest: what a trained one costs per step, for timing when no trained checkpoint of ``variant`` is at hand."""
    from hypergoal.training.checkpoint import save_checkpoint
    from hypergoal.training.config import TrainConfig
    from hypergoal.training.trainer import build_policy

    ckpt = load_checkpoint(ckpt_path)
    raw = TrainConfig.from_dict(ckpt["config"]).to_dict()
    raw["model"]["variant"] = variant
    cfg = TrainConfig.from_dict(raw)
    torch.manual_seed(0)
    policy = build_policy(cfg, ckpt["dims"])
    state = policy.state_dict()
    state.update({k: v for k, v in ckpt["state_dict"].items() if k.startswith(("encoder.", "proprio."))})
    save_checkpoint(out, {**ckpt, "config": cfg.to_dict(), "variant": variant, "state_dict": state})
    return out


def optimised_nodes(graph: Path, tmp: Path) -> int:
    """Nodes of ``graph`` as onnxruntime runs it: batch fixed to 1, after its graph optimisations (fusions)."""
    import onnx
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.add_free_dimension_override_by_name("batch", 1)
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.optimized_model_filepath = str(tmp / f"{graph.parent.name}_{graph.stem}.optimised.onnx")
    options.log_severity_level = 3
    ort.InferenceSession(str(graph), options, providers=["CPUExecutionProvider"])
    return len(onnx.load(options.optimized_model_filepath).graph.node)


def operator_profile(graph: Path, feeds: dict, runs: int, tmp: Path) -> list[tuple[str, int, float]]:
    """(operator, nodes, ms per run) of ``graph`` at batch 1 on one thread, from onnxruntime's profiler."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.add_free_dimension_override_by_name("batch", 1)
    options.intra_op_num_threads, options.inter_op_num_threads = 1, 1
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.enable_profiling, options.profile_file_prefix = True, str(tmp / f"{graph.parent.name}_{graph.stem}")
    options.log_severity_level = 3
    session = ort.InferenceSession(str(graph), options, providers=["CPUExecutionProvider"])
    for _ in range(runs):
        session.run(None, feeds)
    events = json.loads(Path(session.end_profiling()).read_text())
    time_us, count = collections.Counter(), collections.Counter()
    for e in events:
        if e.get("cat") == "Node" and e["name"].endswith("_kernel_time"):
            time_us[e["args"]["op_name"]] += e["dur"]
            count[e["args"]["op_name"]] += 1
    return [(op, count[op] // runs, us / runs / 1e3) for op, us in time_us.most_common()]


def _graph_ms(graph, repeats: int = 300) -> float:
    """Median of one bound graph run [ms] (the inputs the last step left in its buffers)."""
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        graph.run()
        out.append(time.perf_counter() - t)
    return float(np.median(out[20:]) * 1e3)


def bench_variant(name: str, ckpt_path: Path, frames, joints, repeats: int, tmp: Path, profile: bool = False,
                  earlier: bool = False) -> dict:
    bundle = tmp / name.split()[0] if not earlier else tmp / "full_hypernet_graph"
    if earlier:  # the earlier graph form of the full variant, for the baseline of this run
        saved = VARIANT_GRAPHS["full"]
        VARIANT_GRAPHS["full"] = EARLIER_VARIANT_GRAPHS["full"]
        try:
            export_bundle(ckpt_path, bundle, force=True, log=lambda *_: None, epsilon=TIMING_EPSILON)
        finally:
            VARIANT_GRAPHS["full"] = saved
    else:
        export_bundle(ckpt_path, bundle, force=True, log=lambda *_: None, epsilon=TIMING_EPSILON)
    policy = Policy.from_bundle(bundle)
    policy.set_goal(frames[-1])
    agent = TorchAgent(load_checkpoint(ckpt_path))
    agent.reset(frames[-1])
    onnx_ms = _time(lambda im, q: policy.step(im, q, 1.0), frames, joints, repeats)
    torch_ms = _time(lambda im, q: agent.act(SimpleNamespace(image=im, joint_pos_rad=q, gripper=1.0)), frames, joints,
                     repeats)
    goal_ms = _time(lambda im, q: policy.set_goal(im), frames[:20], joints[:20], 3)
    policy.set_goal(frames[-1])
    for image, q in zip(frames[:3], joints[:3]):
        policy.step(image, q, 1.0)
    graphs = {"encoder": policy._encoder, "proprio": policy._proprio}
    if policy.conditioning != "per_goal":
        graphs["head"] = policy._head
    parts = {role: _graph_ms(graph) for role, graph in graphs.items()}
    parts["rest"] = float(np.median(onnx_ms)) - sum(parts.values())
    head = next(role for role in ("policy", "hypernet", "hypernet_goal") if role in policy.manifest.doc.graphs)
    result = {"variant": name, "onnx_median_ms": float(np.median(onnx_ms)),
              "onnx_p99_ms": float(np.percentile(onnx_ms, 99)), "torch_median_ms": float(np.median(torch_ms)),
              "torch_p99_ms": float(np.percentile(torch_ms, 99)), "speedup": float(np.median(torch_ms) / np.median(onnx_ms)),
              "set_goal_median_ms": float(np.median(goal_ms)), "head_graph": head,
              "head_nodes": optimised_nodes(policy.manifest.graph_path(head), tmp), "parts_ms": parts,
              "bundle": str(bundle)}
    if profile:
        feeds = {name: array.copy() for name, array in policy._head.inputs.items()}
        result["profile"] = operator_profile(policy.manifest.graph_path(head), feeds, 300, tmp)
    return result


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--full", default=str(ROOT / "models/pick_place_d0_full.pt"))
    p.add_argument("--goal", default=None, help="a G-variant checkpoint (default: the --full checkpoint's encoder "
                                               "and sizes with fresh hypernetwork weights; same cost per step)")
    p.add_argument("--repeats", type=int, default=6)
    p.add_argument("--profile", action="store_true", help="onnxruntime's per-operator times of each head graph")
    args = p.parse_args()
    torch.set_num_threads(1)
    frames, joints = _frames(100)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        goal = Path(args.goal) if args.goal else untrained_like(Path(args.full), "goal", tmp / "goal.pt")
        for name, path, earlier in (("full", Path(args.full), False), ("full (hypernet graph)", Path(args.full), True),
                                    ("goal", goal, False)):
            results.append(bench_variant(name, path, frames, joints, args.repeats, tmp, args.profile, earlier))
        load = os.getloadavg()
        print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} ({os.cpu_count()} cores)")
        print(f"{'variant':22} {'onnx median':>12} {'p99':>8} {'torch median':>13} {'p99':>8} {'speedup':>8} "
              f"{'set_goal':>9} {'head nodes':>11}   step parts (median of each alone)")
        for r in results:
            parts = ", ".join(f"{k} {v:.3f}" for k, v in r["parts_ms"].items())
            print(f"{r['variant']:22} {r['onnx_median_ms']:10.3f} ms {r['onnx_p99_ms']:6.3f} ms "
                  f"{r['torch_median_ms']:11.3f} ms {r['torch_p99_ms']:6.3f} ms {r['speedup']:7.1f}x "
                  f"{r['set_goal_median_ms']:7.2f} ms {r['head_nodes']:6d} ({r['head_graph']})   {parts} ms")
        full, earlier = results[0], results[1]
        print(f"full: policy graph vs hypernet graph + numpy MLP, same run: {earlier['onnx_median_ms'] / full['onnx_median_ms']:.2f}x")
        for r in results:
            for op, nodes, ms in r.get("profile", [])[:12]:
                print(f"  profile {r['variant']:22} {op:14} {nodes:4d} nodes {ms:.3f} ms")
        np.save(tmp / "frames.npy", frames[:50])
        probes = []
        for r in results:
            out = subprocess.run([sys.executable, "-c", _RSS_PROBE, r["bundle"], str(tmp / "frames.npy")],
                                 capture_output=True, text=True, check=True).stdout.split()
            probes.append({"variant": r["variant"], "rss_mb": float(out[0]), "load_and_50_steps_s": float(out[1]),
                           "heavy_modules": out[2]})
            print(f"runtime process ({r['variant']}): max RSS {float(out[0]):.0f} MB, import + load + 50 steps "
                  f"{float(out[1]):.2f} s, torch/mujoco imported: {out[2]}")
        goal_dir = tmp / "goal_image"
        goal_dir.mkdir()
        subprocess.run([sys.executable, "-m", "hypergoal.sim_bridge.cli", "goal", "--task", "pick_place",
                        "--difficulty", "d0", "--seed", "10001", "--out", str(goal_dir / "goal.png")], check=True,
                       capture_output=True)
        starts = []
        for _ in range(3):
            proc = subprocess.run([sys.executable, "-m", "hypergoal.runtime.cli", "--goal", str(goal_dir / "goal.png"),
                                   "--bundle", results[0]["bundle"], "--max-steps", "5", "--fast", "--json"],
                                  capture_output=True, text=True)
            starts.append(json.loads(proc.stdout.strip().splitlines()[-1])["first_command_s"])
        print(f"hypergoal-run start to first command (in-process sim, includes MuJoCo scene build): median "
              f"{np.median(starts):.2f} s")
    print(json.dumps({"per_step": results, "process": probes, "first_command_s_sim": starts, "load_average": load}))


if __name__ == "__main__":
    main()
