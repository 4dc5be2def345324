"""Closed-loop rollouts of a checkpoint in the simulator, in torch (before the ONNX runtime exists, and as its
reference). Validation loss does not predict success; this does.

    python -m hypergoal.evaluation.rollout run/model.pt --task pick_place --difficulty d0 --episodes 20 --seed 10000

For each seed: the goal image is the scripted expert's final frame of that scene; the policy then runs from the
reset with its action chunk blended by temporal ensembling; success is the simulator's own signal.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import torch

from hypergoal.cli_util import EXIT_ERROR, EXIT_OK, EXIT_USAGE, make_parser, parse_args, print_summary, run_cli
from hypergoal.manifest import DEFAULT_ENSEMBLE_DECAY
from hypergoal.sim_bridge.episode import run_expert_episode
from hypergoal.sim_bridge.sim_arm import SimArm
from hypergoal.training.checkpoint import load_checkpoint
from hypergoal.training.config import TrainConfig
from hypergoal.training.data import NormStats, preprocess_frames
from hypergoal.training.trainer import build_policy

SUCCESS_HOLD_TICKS = 10  # the task must stay done this long (0.5 s) for the rollout to end early
ENSEMBLE_DECAY = DEFAULT_ENSEMBLE_DECAY


class ChunkEnsemble:
    """Temporal ensembling: each tick's action is the mean of every live chunk's entry for that tick, weighted
    exp(-ENSEMBLE_DECAY * age). Call once per tick with the chunk (k, A) predicted at that tick."""

    def __init__(self, chunk: int):
        self.chunk = chunk
        self.pending: list[tuple[int, np.ndarray]] = []  # (tick it was predicted, chunk (k, A))
        self.tick = 0

    def __call__(self, chunk_actions: np.ndarray) -> np.ndarray:
        """(k, A) chunk predicted now -> (A,) blended action for this tick (normalised units, as given)."""
        self.pending = [(t, c) for t, c in self.pending if self.tick - t < self.chunk] + [(self.tick, chunk_actions)]
        weights = np.array([np.exp(-ENSEMBLE_DECAY * (self.tick - t)) for t, _ in self.pending])
        blended = sum(w * c[self.tick - t] for w, (t, c) in zip(weights, self.pending)) / weights.sum()
        self.tick += 1
        return blended


class TorchAgent:
    """Policy + temporal ensembling of action chunks, acting on raw observations."""

    def __init__(self, ckpt: dict):
        self.cfg = TrainConfig.from_dict(ckpt["config"])
        self.policy = build_policy(self.cfg, ckpt["dims"])
        self.policy.load_state_dict(ckpt["state_dict"])
        self.policy.eval()
        self.stats = NormStats.from_dict(ckpt["norm_stats"])
        self.chunk = self.cfg.data.chunk

    def _z(self, image: np.ndarray) -> torch.Tensor:
        return self.policy.encode(torch.from_numpy(preprocess_frames(image[None], self.cfg.data)))

    @torch.no_grad()
    def reset(self, goal_image: np.ndarray) -> None:
        self.z_goal = self._z(goal_image)
        self.prev: tuple[torch.Tensor, torch.Tensor] | None = None
        self.ensemble = ChunkEnsemble(self.chunk)

    @torch.no_grad()
    def act(self, obs) -> tuple[np.ndarray, float, float]:
        """(joint targets (7,) [rad], gripper [0, 1], latent distance to the goal) for observation ``obs``."""
        z = self._z(obs.image)
        s = torch.from_numpy(self.stats.normalize_proprio(
            np.append(obs.joint_pos_rad, obs.gripper).astype(np.float32))[None])
        z_prev, s_prev = self.prev or (z, s)
        chunk = self.policy.act(z_prev, z, self.z_goal, s_prev, s)[0].numpy()
        self.prev = (z, s)
        action = self.stats.denormalize_actions(self.ensemble(chunk))
        return action[:7], float(np.clip(action[7], 0.0, 1.0)), float(torch.norm(z - self.z_goal))


def rollout(agent: TorchAgent, arm: SimArm, task: str, difficulty: str, seed: int, max_steps: int) -> dict:
    goal = run_expert_episode(arm, task, difficulty, seed)
    agent.reset(goal.images[-1])
    obs = arm.reset(task, difficulty, seed)
    distances, held, steps = [], 0, 0
    for steps in range(1, max_steps + 1):
        joints, gripper, distance = agent.act(obs)
        distances.append(distance)
        arm.apply(joints, gripper)
        obs = arm.observe()
        held = held + 1 if arm.success() else 0
        if held >= SUCCESS_HOLD_TICKS:
            break
    return {"seed": seed, "success": arm.success(), "steps": steps, "target": arm.scene.target,
            "final_distance": distances[-1]}


def _main(argv: list[str] | None) -> int:
    p = make_parser("python -m hypergoal.evaluation.rollout", __doc__.splitlines()[0],
                    codes=(EXIT_OK, EXIT_ERROR, EXIT_USAGE))
    p.add_argument("checkpoint", help="model.pt written by hypergoal-train")
    p.add_argument("--task", default="pick_place", help="simulated task (default pick_place)")
    p.add_argument("--difficulty", default="d0", help="d0, d1 or d2 (default d0)")
    p.add_argument("--episodes", type=int, default=20, help="rollouts, one per seed (default 20)")
    p.add_argument("--seed", type=int, default=10000, help="first seed (keep clear of the training seeds)")
    p.add_argument("--max-steps", type=int, default=None, help="episode limit in ticks (default: the sim's)")
    args = parse_args(p, argv)
    torch.set_num_threads(1)
    agent = TorchAgent(load_checkpoint(args.checkpoint))
    results = []
    start = time.monotonic()
    with SimArm() as arm:
        max_steps = args.max_steps or arm.cfg.max_episode_steps
        for seed in range(args.seed, args.seed + args.episodes):
            results.append(rollout(agent, arm, args.task, args.difficulty, seed, max_steps))
            r = results[-1]
            print(f"seed {seed}: {'success' if r['success'] else 'failure'} in {r['steps']} steps", flush=True)
    rate = float(np.mean([r["success"] for r in results]))
    print_summary([f"{args.task} {args.difficulty}: {sum(r['success'] for r in results)}/{len(results)} successes "
                   f"({time.monotonic() - start:.0f} s)"], {"success_rate": rate, "episodes": results}, args.json)
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
