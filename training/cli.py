"""hypergoal-train: train a goal-conditioned policy from demos with the staged schedule (DESIGN §2)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hypergoal.cli_util import (EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, make_parser, parse_args,
                                 print_summary, run_cli)
from hypergoal.errors import HypergoalError
from hypergoal.training.models.config import VARIANTS


def parser() -> argparse.ArgumentParser:
    p = make_parser("hypergoal-train", __doc__.splitlines()[0],
                    codes=(EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED),
                    meanings={EXIT_OK: "trained: the checkpoint is written"},
                    log_level="INFO")
    p.add_argument("--data", required=True, nargs="+", type=Path,
                   help="one or more demo HDF5 files or LeRobot dataset folders")
    p.add_argument("--out", required=True, type=Path, help="checkpoint to write (e.g. run/model.pt)")
    p.add_argument("--variant", choices=VARIANTS, help="overrides the config's model.variant")
    p.add_argument("--config", type=Path,
                   help="training YAML (default: the task's recipe config/train/<task>.yaml when every file holds "
                        "demos of one task that has one, else config/train/default.yaml)")
    p.add_argument("--epochs", type=int, help="epochs of the policy stage (b), overriding the config")
    p.add_argument("--max-steps", type=int, help="cap on optimiser steps per stage (quick runs)")
    p.add_argument("--seed", type=int, default=0, help="training seed: weights, sampling, augmentation (default 0)")
    p.add_argument("--robot", default="panda",
                   help="the arm the data must fit (config/robots/NAME.yaml): every file is checked against its "
                        "joint count and gripper before training starts")
    p.add_argument("--resume", action="store_true", help="continue the run saved at --out")
    p.add_argument("--encoder-from", type=Path, help="skip encoder pretraining: take the encoder of this checkpoint")
    p.add_argument("--pretrain-from", type=Path,
                   help="start encoder pretraining from this checkpoint's encoder and run the config's "
                        "pretrain_epochs more (a longer-pretrained encoder without starting over)")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out without --resume")
    return p


def _main(argv: list[str] | None) -> int:
    args = parse_args(parser(), argv)
    for value, name in ((args.epochs, "--epochs"), (args.max_steps, "--max-steps")):
        if value is not None and value < 1:
            raise HypergoalError(f"{name} must be at least 1, got {value}.")
    if args.encoder_from is not None and args.pretrain_from is not None:
        raise HypergoalError("--encoder-from and --pretrain-from both name an encoder to start from; pass one.")
    if args.out.exists() and not (args.resume or args.force):
        raise HypergoalError(f"{args.out} already exists; pass --resume to continue it or --force to start over.")
    from hypergoal.formats.cache import demo_file

    args.data = [demo_file(path) for path in args.data]  # a LeRobot folder: its cached HDF5 conversion
    from hypergoal.training.config import load_train_config
    from hypergoal.training.trainer import Trainer

    if args.config is None:
        args.config = _task_recipe(args.data)
    cfg = load_train_config(args.config).with_overrides(variant=args.variant, policy_epochs=args.epochs)
    trainer = Trainer(cfg, args.data, args.out, seed=args.seed, resume=args.resume, max_steps=args.max_steps,
                      encoder_from=args.encoder_from or args.pretrain_from,
                      keep_pretraining=args.pretrain_from is not None, robot=args.robot)
    summary = trainer.run()
    valid = summary["valid"]
    line = (f"{summary['variant']} model -> {args.out} after {summary['steps']} steps in {summary['seconds']:.0f} s"
            + (f"; valid action MSE {valid['policy']:.4f} (normalised), first-action joint RMSE "
               f"{valid['joint_rmse_rad']:.4f} rad" if "policy" in valid else ""))
    if trainer.rank == 0:
        print_summary([line], summary, args.json)
    return 0


def _task_recipe(paths: list[Path]) -> Path | None:
    """config/train/<task>.yaml when every demo file is of one task that has a recipe, else None (default.yaml)."""
    import logging

    from hypergoal.training.config import task_recipe
    from hypergoal.training.data import file_task

    tasks = {file_task(path) for path in paths}
    recipe = task_recipe(tasks.pop()) if len(tasks) == 1 and None not in tasks else None
    logging.getLogger("hypergoal.train").info("training config: %s", recipe or "config/train/default.yaml")
    return recipe


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
