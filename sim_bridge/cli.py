"""hypergoal-sim: the simulator's own commands.

``hypergoal-sim goal``  writes the goal image of a scene (the expert's final frame) and ``goal.json`` beside it.
``hypergoal-sim demo``  runs the scripted expert on a scene and writes an MP4 of the front camera.
Both take ``--randomize LEVEL`` (``config/randomize.yaml``): the scene's lights, table and camera pose drawn from the
seed (or from ``--randomize-seed``); goal.json records the draw.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from pathlib import Path

import cv2
import numpy as np

from hypergoal.cli_util import (EXIT_ERROR, EXIT_EXPERT_FAILED, EXIT_OK, EXIT_USAGE, add_common_options, make_parser,
                                 parse_args, print_summary, run_cli)
from hypergoal.errors import HypergoalError
from hypergoal.goal_scene import GoalScene
from hypergoal.schema import parse, to_plain
from hypergoal.video import write_video
from hypergoal.sim_bridge.tasks import DIFFICULTIES, TASKS

DEMO_UPSCALE = 4  # the demo video shows each camera pixel as a DEMO_UPSCALE x DEMO_UPSCALE block


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {value}")
    return value


def parser() -> argparse.ArgumentParser:
    p = make_parser("hypergoal-sim", "The simulated tabletop's own commands.",
                    codes=(EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_EXPERT_FAILED),
                    meanings={EXIT_EXPERT_FAILED: "demo: the scripted expert did not finish its task (the video is "
                                                  "written)"}, json_option=False)
    sub = p.add_subparsers(dest="command", required=True,
                           help="goal or demo (hypergoal-sim COMMAND --help lists its options)")
    for name, help_text in (("goal", "write goal.png + goal.json for a scene"),
                            ("demo", "run the scripted expert on a scene and write an MP4")):
        s = sub.add_parser(name, help=help_text, description=help_text, epilog=p.epilog,
                           formatter_class=p.formatter_class)
        s.add_argument("--task", required=True, choices=list(TASKS), help="the simulated task")
        s.add_argument("--difficulty", default="d0", choices=list(DIFFICULTIES),
                       help="scene randomisation: d0 fixed layout, d1 and d2 wider (default d0)")
        s.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
        s.add_argument("--out", type=Path, required=True, help=f"{'PNG' if name == 'goal' else 'MP4'} file to write")
        s.add_argument("--randomize", metavar="LEVEL", default=None,
                       help="render the scene under a randomisation: lights, table texture and colour, camera pose "
                            "(a level of config/randomize.yaml: none, standard, strong; default: off)")
        s.add_argument("--randomize-seed", type=_seed, default=None, metavar="N",
                       help="draw the randomisation from N instead of --seed: the same layout under another draw")
        s.add_argument("--force", action="store_true", help="overwrite existing output files")
        add_common_options(s)
    return p


def _check_out(path: Path, force: bool, suffix: str) -> None:
    """Refuse a wrong suffix, an existing file without ``force`` and a folder that cannot be written; a missing
    folder is made."""
    if path.suffix.lower() != suffix:
        raise HypergoalError(f"--out must end in {suffix}, got {path}; name a {suffix} file.")
    if path.exists() and not force:
        raise HypergoalError(f"{path} already exists; pass --force to overwrite it.")
    with contextlib.suppress(OSError):  # a folder that cannot be made is reported below
        path.parent.mkdir(parents=True, exist_ok=True)
    if not os.access(path.parent, os.W_OK):
        raise HypergoalError(f"cannot write into {path.parent}; choose a writable --out.")


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _sim_arm(randomize: str | None, randomize_seed: int | None):
    """A SimArm with scene randomisation ``randomize``, drawn from ``randomize_seed`` when given (else each
    episode's seed)."""
    from hypergoal.sim_bridge.sim_arm import SimArm

    if randomize is None and randomize_seed is not None:
        raise HypergoalError("--randomize-seed needs --randomize LEVEL; add it (e.g. --randomize standard).")
    return SimArm(randomize=randomize, randomize_seed=randomize_seed)


def write_goal(task: str, difficulty: str, seed: int, out: Path, *, force: bool = False,
               randomize: str | None = None, randomize_seed: int | None = None) -> dict:
    """Run the expert on the scene, write its final frame to ``out`` (PNG) and the scene and camera (and the scene
    randomisation, with ``randomize``) to the ``.json`` file beside it; returns the summary (see ``--json``)."""
    from hypergoal.sim_bridge.episode import run_expert_episode

    _check_out(out, force, ".png")
    with _sim_arm(randomize, randomize_seed) as arm:
        ep = run_expert_episode(arm, task, difficulty, seed)
        camera = arm.cfg.camera
        scene = arm.scene.to_json()
    if not ep.succeeded:
        raise HypergoalError(f"the {task} expert did not finish the scene of seed {seed}; choose another --seed.")
    ok, png = cv2.imencode(".png", cv2.cvtColor(ep.images[-1], cv2.COLOR_RGB2BGR))
    if not ok:
        raise HypergoalError("OpenCV could not encode the goal image as PNG; reinstall opencv-python-headless.")
    meta = {**scene, "camera": {"name": camera.name, "width_px": camera.width_px, "height_px": camera.height_px,
                                "fovy_deg": camera.fovy_deg, "pos_m": list(camera.pos_m),
                                "lookat_m": list(camera.lookat_m)},
            "image": out.name, "expert_steps": ep.num_samples}
    if ep.scene_draw is not None:
        meta["scene_draw"] = ep.scene_draw
    goal = parse(GoalScene, meta, what="the goal.json being written", hint="report this", error=HypergoalError)
    _atomic_write(out, png.tobytes())
    _atomic_write(out.with_suffix(".json"), (json.dumps(to_plain(goal), indent=2) + "\n").encode())
    return {"out": str(out), "json": str(out.with_suffix(".json")), **scene, "expert_steps": ep.num_samples,
            "scene_draw": ep.scene_draw}


def write_demo(task: str, difficulty: str, seed: int, out: Path, *, force: bool = False,
               randomize: str | None = None, randomize_seed: int | None = None) -> dict:
    """Run the expert on the scene (under the scene randomisation ``randomize``) and write the camera frames
    (upscaled ``DEMO_UPSCALE`` times) as an MP4 (VP9, plays in a web browser) at the control rate; returns the
    summary (see ``--json``)."""
    from hypergoal.sim_bridge.episode import run_expert_episode

    _check_out(out, force, ".mp4")
    with _sim_arm(randomize, randomize_seed) as arm:
        ep = run_expert_episode(arm, task, difficulty, seed)
        fps = arm.cfg.control_hz
    tmp = out.with_name(f".{out.name}.partial.mp4")
    h, w = ep.images.shape[1:3]
    block = np.ones((DEMO_UPSCALE, DEMO_UPSCALE, 1), dtype=np.uint8)
    write_video(tmp, (np.kron(frame, block) for frame in ep.images), fps, (DEMO_UPSCALE * w, DEMO_UPSCALE * h))
    os.replace(tmp, out)
    return {"out": str(out), "task": task, "difficulty": difficulty, "seed": seed, "success": ep.succeeded,
            "steps": ep.num_samples, "scene_draw": ep.scene_draw}


def _main(argv: list[str] | None) -> int:
    args = parse_args(parser(), argv)
    if args.command == "goal":
        s = write_goal(args.task, args.difficulty, args.seed, args.out, force=args.force, randomize=args.randomize,
                       randomize_seed=args.randomize_seed)
        lines = [(f"goal of {args.task} {args.difficulty} seed {args.seed} (target {s['target']}) -> {s['out']}, "
                  f"{s['json']}")]
        print_summary(lines, s, args.json)
        return EXIT_OK
    s = write_demo(args.task, args.difficulty, args.seed, args.out, force=args.force, randomize=args.randomize,
                   randomize_seed=args.randomize_seed)
    verdict = "succeeded" if s["success"] else "FAILED"
    line = (f"expert {verdict} on {args.task} {args.difficulty} seed {args.seed} in {s['steps']} steps; "
            f"video -> {s['out']}")
    print_summary([line], s, args.json)
    return EXIT_OK if s["success"] else EXIT_EXPERT_FAILED


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
