"""GoalPolicy: image encoder + proprio encoder + one of four goal-conditioning schemes + latent dynamics Phi.

The policy acts on latents, so the same module serves training from images (stage a, c) and from cached
latents (stage b):  actions = policy.act(z_prev, z_cur, z_goal, s_prev, s_cur)  -> (B, chunk, action_dim),
in normalised units. Target MLP input: [z_(t-1), z_t, P(s_(t-1)), P(s_t)] (DESIGN §2).
"""

from __future__ import annotations

import torch
from torch import nn

from hypergoal.theta import ThetaLayout
from hypergoal.training.models.config import ModelConfig
from hypergoal.training.modules.encoders import ConvEncoder, ProprioEncoder, to_float_image
from hypergoal.training.modules.hypernet import HyperZeroHeads, HyPoGen
from hypergoal.training.modules.lowrank import LowRankTheta
from hypergoal.training.modules.mlp import MLP


class GoalPolicy(nn.Module):
    def __init__(self, cfg: ModelConfig, *, proprio_dim: int, action_dim: int, chunk: int, privileged_dim: int):
        super().__init__()
        self.cfg = cfg
        self.action_dim, self.chunk = action_dim, chunk
        self.encoder = ConvEncoder(cfg.latent_dim, cfg.encoder_channels, cfg.encoder_keypoints,
                                   cfg.encoder_keypoint_temperature)
        self.proprio = ProprioEncoder(proprio_dim, cfg.proprio_embed_dim)
        z, p = cfg.latent_dim, cfg.proprio_embed_dim
        self.layout = ThetaLayout((2 * z + 2 * p, *cfg.policy_hidden, chunk * action_dim))
        if cfg.variant in ("full", "goal"):
            cond_in = 2 * z if cfg.variant == "full" else z
            self.condition = MLP([cond_in, cfg.cond_dim, cfg.cond_dim])
            self.hyper = HyPoGen(self.layout, cfg.cond_dim, blocks=cfg.blocks, width=cfg.width, rank=cfg.rank,
                                 probe_rank=cfg.probe_rank, step_init=cfg.step_init)
        elif cfg.variant == "hyperzero":
            self.hyper = HyperZeroHeads(self.layout, z, width=cfg.hyperzero_width, rank=cfg.hyperzero_rank)
        else:
            self.gcbc = MLP([3 * z + 2 * p, *cfg.gcbc_hidden, chunk * action_dim])
        self.dynamics = MLP([z + action_dim, cfg.dynamics_hidden, cfg.dynamics_hidden, z])
        self.privileged_head = nn.Linear(z, privileged_dim) if privileged_dim > 0 else None

    @property
    def uses_theta(self) -> bool:
        return self.cfg.variant != "gcbc"

    def encode(self, image_uint8: torch.Tensor) -> torch.Tensor:
        """(B, S, S, 3) uint8 -> z (B, latent_dim)."""
        return self.encoder(to_float_image(image_uint8))

    def theta(self, z_cur: torch.Tensor, z_goal: torch.Tensor,
              precomputed: dict[str, torch.Tensor] | None = None) -> LowRankTheta:
        """The target MLP's weights for each sample (factorised; ``.dense()`` gives theta (B, P)).
        ``precomputed``: ``self.hyper.precompute()``, for the HyPoGen variants, to reuse it."""
        if self.cfg.variant == "full":
            return self.hyper(self.condition(torch.cat([z_cur, z_goal], dim=-1)), precomputed)
        if self.cfg.variant == "goal":
            return self.hyper(self.condition(z_goal), precomputed)
        if self.cfg.variant == "hyperzero":
            return self.hyper(z_goal)
        raise ValueError("the gcbc baseline has no generated weights")

    def policy_input(self, z_prev, z_cur, s_prev, s_cur) -> torch.Tensor:
        return torch.cat([z_prev, z_cur, self.proprio(s_prev), self.proprio(s_cur)], dim=-1)

    def act(self, z_prev, z_cur, z_goal, s_prev, s_cur) -> torch.Tensor:
        """Normalised action chunk (B, chunk, action_dim)."""
        if self.uses_theta:
            out = self.theta(z_cur, z_goal).forward(self.policy_input(z_prev, z_cur, s_prev, s_cur))
        else:
            out = self.gcbc(torch.cat([z_prev, z_cur, z_goal, self.proprio(s_prev), self.proprio(s_cur)], -1))
        return out.view(-1, self.chunk, self.action_dim)

    def predict_next(self, z: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Phi(z_t, a_t): the next latent (B, latent_dim), as a residual on z_t."""
        return z + self.dynamics(torch.cat([z, action], dim=-1))


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
