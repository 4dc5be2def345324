"""The policy's ceiling with a perfect encoder: GCBC on the simulator's state instead of the image latent.

    python bench/oracle_policy.py --data data/pick_place_d0.hdf5 ... --task pick_place --difficulty d2 \\
        --epochs 24 --episodes 50 --seed 10000 [--out docs/diagnostics/x.json]

Tells which part limits closed-loop success: the encoder (where a cube is) or the policy (what to do about it).
Trains the GCBC head of ``config/train/task_chunk8.yaml`` (its MLP widths, chunk, optimiser and batch) on the same
demos and samples as hypergoal-train (hindsight goals, chunk padding, recovery frames not imitated), with the
image latents replaced by the privileged state the encoder is pretrained to regress: hand (3) + object keypoints
(3K) [m] + grasp flag (1), standardised, for frames t-1, t and the goal frame. Then rolls it out in the in-process
simulator (no rendering) with temporal ensembling, the goal being the state of the scripted expert's last frame,
for up to ``max_episode_steps`` ticks; a rollout succeeds when the simulator's task signal holds for
SUCCESS_HOLD_TICKS (the arm need not go home, as hypergoal-eval's detector requires: an upper bound on grasping
and placing). Prints one JSON line: training time, final train / valid action MSE (normalised) and the success
rate over the seeds.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from hypergoal.sim_bridge.episode import run_expert_episode
from hypergoal.sim_bridge.sim_arm import SimArm
from hypergoal.training import losses
from hypergoal.training.config import TrainConfig, load_train_config
from hypergoal.training.data import DemoStore, NormStats, iterate_split
from hypergoal.training.modules.mlp import MLP
from hypergoal.evaluation.rollout import SUCCESS_HOLD_TICKS, ChunkEnsemble
from hypergoal.training.trainer import PRIVILEGED_SCALE_FLOOR


class StatePolicy(torch.nn.Module):
    """(state prev, cur, goal (B, P) standardised; proprio prev, cur (B, J+G) normalised) -> chunk (B, k, A).
    ``state_mean``, ``state_std`` (P,): the train split's moments of the privileged state [m, flag]."""

    def __init__(self, state_mean: np.ndarray, state_std: np.ndarray, proprio_dim: int, hidden: tuple[int, ...],
                 chunk: int, action_dim: int):
        super().__init__()
        self.chunk, self.action_dim = chunk, action_dim
        self.register_buffer("state_mean", torch.from_numpy(state_mean.astype(np.float32)))
        self.register_buffer("state_std", torch.from_numpy(state_std.astype(np.float32)))
        self.mlp = MLP([3 * len(state_mean) + 2 * proprio_dim, *hidden, chunk * action_dim])

    def standardise(self, state: np.ndarray) -> torch.Tensor:
        """(..., P) privileged state -> standardised float32 tensor of the same shape."""
        return (torch.from_numpy(np.asarray(state, dtype=np.float32)) - self.state_mean) / self.state_std

    def forward(self, s_prev, s_cur, s_goal, p_prev, p_cur) -> torch.Tensor:
        out = self.mlp(torch.cat([s_prev, s_cur, s_goal, p_prev, p_cur], -1))
        return out.view(-1, self.chunk, self.action_dim)


def train(store: DemoStore, stats: NormStats, cfg: TrainConfig, epochs: int) -> tuple[StatePolicy, dict]:
    train_frames = store.split_frames("train")
    train_state = store.privileged[train_frames]
    policy = StatePolicy(train_state.mean(0), np.maximum(train_state.std(0), PRIVILEGED_SCALE_FLOOR),
                         store.proprio_dim, cfg.model.gcbc_hidden, cfg.data.chunk, store.action_dim)
    state = policy.standardise(store.privileged)
    optimizer = torch.optim.Adam(policy.parameters(), lr=cfg.optim.lr)
    steps_per_epoch = -(-len(train_frames) // cfg.optim.batch_size)
    scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=epochs * steps_per_epoch)
    rng = np.random.default_rng(0)

    def loss_of(batch) -> torch.Tensor:
        s = [state[batch[f"idx_{k}"]] for k in ("prev", "cur", "goal")]
        chunk = policy(*s, torch.from_numpy(batch["proprio_prev"]), torch.from_numpy(batch["proprio_cur"]))
        return losses.policy_loss(chunk, torch.from_numpy(batch["actions"]))

    for epoch in range(epochs):
        policy.train()
        total, n = 0.0, 0
        for batch in iterate_split(store, stats, "train", cfg.optim.batch_size, rng):
            loss = loss_of(batch)
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), cfg.optim.grad_clip)
            optimizer.step()
            scheduler.step()
            total, n = total + float(loss.detach()), n + 1
        policy.eval()
        with torch.no_grad():
            valid = [float(loss_of(b)) for b in iterate_split(store, stats, "valid", cfg.optim.batch_size, rng)]
        print(f"[oracle {epoch + 1}/{epochs}] train {total / n:.4f}  valid {np.mean(valid):.4f}", flush=True)
    return policy, {"train_mse": total / n, "valid_mse": float(np.mean(valid))}


def privileged_state(arm: SimArm) -> np.ndarray:
    """(P,) hand (3) + object keypoints (3K) [m] + grasp flag, the order of the demos' privileged keys."""
    priv = arm.privileged()
    return np.concatenate([priv["eef_pos"], priv["object_pos"].ravel(), np.ravel(priv["grasp"])]).astype(np.float32)


@torch.no_grad()
def rollout(policy: StatePolicy, stats: NormStats, arm: SimArm, task: str, difficulty: str, seed: int) -> dict:
    expert = run_expert_episode(arm, task, difficulty, seed, record_images=False)
    goal_state = np.concatenate([expert.eef_pos[-1], expert.object_pos[-1], expert.grasp[-1]])

    obs = arm.reset(task, difficulty, seed, render=False)
    s_goal = policy.standardise(goal_state)[None]
    prev = None
    ensemble = ChunkEnsemble(policy.chunk)
    held = 0
    for tick in range(arm.cfg.max_episode_steps):
        s = policy.standardise(privileged_state(arm))[None]
        proprio = np.append(obs.joint_pos_rad, obs.gripper).astype(np.float32)
        p = torch.from_numpy(stats.normalize_proprio(proprio))[None]
        s_prev, p_prev = prev or (s, p)
        prev = (s, p)
        action = stats.denormalize_actions(ensemble(policy(s_prev, s, s_goal, p_prev, p)[0].numpy()))
        arm.apply(action[:7], float(np.clip(action[7], 0.0, 1.0)))
        obs = arm.observe(render=False)
        held = held + 1 if arm.success() else 0
        if held >= SUCCESS_HOLD_TICKS:
            break
    return {"seed": seed, "success": bool(arm.success()), "steps": tick + 1}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", nargs="+", required=True)
    p.add_argument("--config", default="config/train/task_chunk8.yaml")
    p.add_argument("--epochs", type=int, default=24)
    p.add_argument("--task", default="pick_place")
    p.add_argument("--difficulty", nargs="+", default=["d2"])
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--seed", type=int, default=10000)
    p.add_argument("--out")
    args = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    cfg = load_train_config(args.config)
    start = time.monotonic()
    store = DemoStore.load(args.data, cfg.data, with_images=False)
    stats = NormStats.from_store(store)
    policy, fit = train(store, stats, cfg, args.epochs)
    result = {"data": args.data, "demos": store.num_demos, "epochs": args.epochs,
              "train_seconds": round(time.monotonic() - start), **fit, "task": args.task}
    with SimArm() as arm:
        for difficulty in args.difficulty:
            episodes = [rollout(policy, stats, arm, args.task, difficulty, seed)
                        for seed in range(args.seed, args.seed + args.episodes)]
            result[difficulty] = {"success_rate": float(np.mean([e["success"] for e in episodes])),
                                  "episodes": episodes}
            print(f"{args.task} {difficulty}: {sum(e['success'] for e in episodes)}/{len(episodes)}", flush=True)
    line = json.dumps(result)
    print(line)
    if args.out:
        with open(args.out, "w") as f:
            f.write(line + "\n")


if __name__ == "__main__":
    main()
