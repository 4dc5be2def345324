"""hypergoal-collect: scripted-expert demos in parallel worker processes, written as robomimic-layout HDF5.

Seeds ``seed, seed + 1, ...`` are tried in order; an expert episode that fails its task is discarded and counted,
never stored. Demo K is always the K-th successful seed, whatever the number of workers (local processes, or Ray
tasks with ``--ray ADDRESS``), so the same command gives the same file. ``--randomize LEVEL`` draws each episode's
lights, table and camera pose from its seed (``config/randomize.yaml``) and stores the draw with the demo. Ctrl-C
leaves a valid file holding the demos finished so far (or nothing when there are none).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import time
from pathlib import Path

from hypergoal.cli_util import (EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, make_parser, parse_args,
                                 positive_int, print_summary, run_cli)
from hypergoal.errors import HypergoalError
from hypergoal.parallel import CLUSTER_EXTRA, import_ray, ordered_map
from hypergoal.sim_bridge.tasks import DIFFICULTIES, TASKS

#: seeds tried are MAX_ATTEMPTS_PER_DEMO per requested demo plus EXTRA_ATTEMPTS, then the collection gives up on a
#: broken expert
MAX_ATTEMPTS_PER_DEMO = 2
EXTRA_ATTEMPTS = 10
DEFAULT_WORKERS = 2

_ARM = None  # each worker process's own SimArm, made by _init_worker


def _nonnegative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text}")
    return value


def _fraction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number from 0 to 1, got {text!r}") from None
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"must be a number from 0 to 1, got {text}")
    return value


def parser() -> argparse.ArgumentParser:
    p = make_parser("hypergoal-collect", __doc__.splitlines()[0],
                    codes=(EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED),
                    meanings={EXIT_OK: "done: --out holds every demo",
                              EXIT_INTERRUPTED: "stopped with Ctrl-C; --out holds the demos finished so far"})
    p.add_argument("--task", required=True, choices=list(TASKS), help="the simulated task to demonstrate")
    p.add_argument("--difficulty", required=True, choices=list(DIFFICULTIES),
                   help="scene randomisation: d0 fixed layout, d1 and d2 wider")
    p.add_argument("--episodes", required=True, type=positive_int, help="number of demos to store")
    p.add_argument("--seed", type=int, default=0, help="first scene seed (default 0)")
    p.add_argument("--out", required=True, type=Path, help="HDF5 file to write")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help=f"worker processes (default {DEFAULT_WORKERS}; with --ray: Ray tasks in flight, default one "
                        f"per CPU of the cluster)")
    p.add_argument("--ray", metavar="ADDRESS", default=None,
                   help=f"run the episodes as Ray tasks on the cluster at ADDRESS (host:6379, ray://host:10001, "
                        f"auto) or on a Ray instance started here ('local'); needs {CLUSTER_EXTRA}")
    p.add_argument("--action-noise", type=_nonnegative_float, default=0.0, metavar="SIGMA_RAD",
                   help="DART noise: the arm executes target + N(0, sigma) per joint; the clean target is stored")
    p.add_argument("--miss-fraction", type=_fraction, default=0.0, metavar="F",
                   help="fraction of demos whose first grasp closes beside the object (expert.miss_offset_m) and "
                        "is then retried; those missed actions are stored with imitate = 0 (default 0)")
    p.add_argument("--randomize", metavar="LEVEL", default=None,
                   help="scene randomisation per episode, drawn from its seed: lights, table texture and colour, "
                        "camera pose (a level of config/randomize.yaml: none, standard, strong); each demo's draw "
                        "is stored in its scene_draw attribute (default: off, the scene as compiled)")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out")
    return p


def _init_worker(randomize: str | None = None) -> None:
    global _ARM
    from hypergoal.sim_bridge.sim_arm import SimArm

    _ARM = SimArm(randomize=randomize)


def _run(job: tuple[str, str, int, float, float]):
    """One (task, difficulty, seed, action_noise_rad, miss_fraction) episode in a worker."""
    from hypergoal.sim_bridge.episode import run_expert_episode

    return run_expert_episode(_ARM, *job)


@contextlib.contextmanager
def _sigint_deferred():
    """Hold a Ctrl-C that arrives while a demo is being written and raise it afterwards, so every stored demo is
    whole (a KeyboardInterrupt inside h5py would leave half a demo group behind). Main thread only."""
    pending: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if pending:
        raise KeyboardInterrupt


def collect(task: str, difficulty: str, episodes: int, seed: int, out: Path, *,
            workers: int | None = DEFAULT_WORKERS, ray_address: str | None = None, action_noise_rad: float = 0.0,
            miss_fraction: float = 0.0, randomize: str | None = None, force: bool = False,
            progress: bool = True) -> dict:
    """Collect ``episodes`` successful demos into ``out``; returns the summary (see ``--json``). With
    ``ray_address`` the episodes run as Ray tasks, ``workers`` of them in flight (None: one per CPU of the
    cluster); without, ``workers`` processes (None: DEFAULT_WORKERS). ``randomize``: a level of
    ``config/randomize.yaml`` (None: off); an unknown level is a UsageError before anything is written."""
    from tqdm import tqdm

    from hypergoal.config import load_sim_config
    from hypergoal.sim_bridge.dataset import DemoWriter
    from hypergoal.sim_bridge.randomize import load_level

    if randomize is not None:
        load_level(randomize)  # an unknown level is told before anything is written
    if ray_address is not None:
        import_ray()  # a missing install is told before anything is written
    cfg = load_sim_config()
    env_args = {"env_name": task, "type": "hypergoal_mujoco", "env_kwargs": {
        "task": task, "difficulty": difficulty, "control_hz": cfg.control_hz, "camera": cfg.camera.name,
        "image_size": [cfg.camera.height_px, cfg.camera.width_px], "action_noise_rad": action_noise_rad,
        "miss_fraction": miss_fraction, "miss_offset_m": cfg.expert.miss_offset_m, "randomize": randomize}}
    writer = DemoWriter(out, env_args, force=force, split_seed=seed)
    max_attempts = MAX_ATTEMPTS_PER_DEMO * episodes + EXTRA_ATTEMPTS
    jobs = [(task, difficulty, s, action_noise_rad, miss_fraction) for s in range(seed, seed + max_attempts)]
    attempted = discarded = 0
    start = time.monotonic()
    interrupted = False
    sigint_handler = signal.getsignal(signal.SIGINT)
    if ray_address is None:
        workers = min(workers or DEFAULT_WORKERS, episodes)
    bar = None
    try:
        with ordered_map(_run, jobs, initializer=_init_worker, initargs=(randomize,), workers=workers,
                         ray_address=ray_address) as demos:
            bar = tqdm(total=episodes, desc=f"{task} {difficulty}", unit="demo", disable=not progress,
                       file=sys.stderr)
            for ep in demos:
                attempted += 1
                if ep.succeeded:
                    with _sigint_deferred():
                        writer.add(ep)
                    bar.update(1)
                else:
                    discarded += 1
                bar.set_postfix(discarded=discarded)
                if len(writer.names) == episodes:
                    break
    except KeyboardInterrupt:
        interrupted = True
        # One Ctrl-C is enough: further ones must not cut the shutdown short and leave a partial file behind.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except BaseException:
        writer.abort()
        raise
    finally:
        if bar is not None:
            bar.close()
    summary = _finish(writer, task, difficulty, episodes, seed, attempted, discarded, interrupted,
                      time.monotonic() - start, action_noise_rad)
    summary["randomize"] = randomize
    if not interrupted:  # after a Ctrl-C the process is on its way out; later presses stay ignored
        signal.signal(signal.SIGINT, sigint_handler)
    return summary


def _finish(writer, task: str, difficulty: str, episodes: int, seed: int, attempted: int, discarded: int,
            interrupted: bool, seconds: float, action_noise_rad: float) -> dict:
    """Close the file with the demos stored (or drop it when there are none) and build the summary."""
    stored = len(writer.names)
    if stored == 0 or (not interrupted and stored < episodes):
        writer.abort()
        if interrupted:
            raise KeyboardInterrupt
        raise HypergoalError(f"the {task} expert failed {discarded} of {attempted} episodes at {difficulty} and "
                             f"only {stored} of {episodes} demos were stored, so nothing was written; watch the expert "
                             f"with hypergoal-sim demo --task {task} --difficulty {difficulty} --seed {seed}.")
    samples = writer.total
    with contextlib.nullcontext() if interrupted else _sigint_deferred():  # after a Ctrl-C, SIGINT is ignored
        writer.close({"discarded": discarded, "attempted": attempted, "interrupted": interrupted,
                      "object_pos_names": json.dumps(list(TASKS[task].keypoint_names))})
    return {"out": str(writer.path), "task": task, "difficulty": difficulty, "episodes": stored, "attempted": attempted,
            "discarded": discarded, "samples": samples, "seconds": round(seconds, 2),
            "demos_per_min": round(60 * stored / max(seconds, 1e-9), 1), "interrupted": interrupted,
            "action_noise_rad": action_noise_rad, "missed_grasps": writer.missed_grasps}


def _main(argv: list[str] | None) -> int:
    args = parse_args(parser(), argv)
    try:
        summary = collect(args.task, args.difficulty, args.episodes, args.seed, args.out,
                          workers=args.workers, ray_address=args.ray,
                          action_noise_rad=args.action_noise, miss_fraction=args.miss_fraction,
                          randomize=args.randomize, force=args.force)
    except KeyboardInterrupt:
        print("interrupted before any demo finished; nothing was written.", file=sys.stderr)
        return EXIT_INTERRUPTED
    lines = [(f"{summary['episodes']} {args.task} {args.difficulty} demos ({summary['samples']} frames) in "
              f"{args.out}; {summary['discarded']} expert failures discarded; {summary['demos_per_min']} demos/min")]
    if summary["interrupted"]:
        lines.append("interrupted: the file holds the demos finished before Ctrl-C.")
    print_summary(lines, summary, args.json)
    return EXIT_INTERRUPTED if summary["interrupted"] else EXIT_OK


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
