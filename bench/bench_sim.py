"""Simulator benchmark: render frames/s, physics per control tick, demos/min with 1 and 2 workers, HDF5 MB/demo.

Baselines in the same run, reported as ratios (this machine is shared and noisy): rendering with the package's
detailed visual meshes vs our low-poly ones; collection with 1 worker vs 2.

    python bench/bench_sim.py [--frames 300] [--demos 8]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from hypergoal.config import load_sim_config  # noqa: E402
from hypergoal.sim_bridge.collect import collect
from hypergoal.sim_bridge.scene import build_model
from hypergoal.sim_bridge.tasks import get_task


def _stats(seconds: list[float]) -> tuple[float, float]:
    ms = np.array(seconds) * 1e3
    return float(np.median(ms)), float(np.percentile(ms, 99))


def bench_render(frames: int, low_poly: bool) -> tuple[float, float]:
    cfg = load_sim_config()
    model = build_model(cfg, get_task("pick_place").add_objects, low_poly=low_poly)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, cfg.camera.height_px, cfg.camera.width_px)
    times = []
    for i in range(frames + 10):
        data.qpos[0] = 0.3 * np.sin(i / 20)  # move the arm so every frame differs
        mujoco.mj_forward(model, data)
        t0 = time.perf_counter()
        renderer.update_scene(data, cfg.camera.name)
        renderer.render()
        times.append(time.perf_counter() - t0)
    renderer.close()
    return _stats(times[10:])


def bench_physics(ticks: int) -> tuple[float, float]:
    cfg = load_sim_config()
    model = build_model(cfg, get_task("pick_place").add_objects)
    data = mujoco.MjData(model)
    times = []
    for _ in range(ticks):
        t0 = time.perf_counter()
        for _ in range(cfg.substeps):
            mujoco.mj_step(model, data)
        times.append(time.perf_counter() - t0)
    return _stats(times)


def bench_collect(demos: int, workers: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "d.hdf5"
        summary = collect("pick_place", "d0", demos, 0, out, workers=workers, progress=False)
        summary["mb_per_demo"] = out.stat().st_size / 1e6 / demos
    return summary


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--demos", type=int, default=8)
    args = p.parse_args()
    low = bench_render(args.frames, low_poly=True)
    high = bench_render(args.frames, low_poly=False)
    print(f"render 128x128, low-poly meshes:  median {low[0]:.2f} ms ({1e3 / low[0]:.0f} frames/s), "
          f"p99 {low[1]:.2f} ms")
    print(f"render 128x128, detailed meshes:  median {high[0]:.2f} ms ({1e3 / high[0]:.0f} frames/s), "
          f"p99 {high[1]:.2f} ms")
    print(f"  low-poly speed-up: {high[0] / low[0]:.2f}x")
    phys = bench_physics(400)
    print(f"physics, one 50 ms control tick (25 substeps): median {phys[0]:.2f} ms, p99 {phys[1]:.2f} ms")
    one = bench_collect(args.demos, workers=1)
    two = bench_collect(args.demos, workers=2)
    print(f"collect pick_place d0, {args.demos} demos: 1 worker {one['demos_per_min']:.1f} demos/min, "
          f"2 workers {two['demos_per_min']:.1f} demos/min (ratio {two['demos_per_min'] / one['demos_per_min']:.2f}x; "
          f"includes worker start-up)")
    print(f"HDF5: {two['mb_per_demo']:.2f} MB per demo ({two['samples'] / args.demos:.0f} frames, gzip-4 images)")


if __name__ == "__main__":
    main()
