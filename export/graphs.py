"""The torch modules that become the bundle's ONNX graphs, each a thin view of a trained :class:`GoalPolicy`.

encoder        image (B, H, W, 3) uint8 -> latent (B, Z)           crop + block-mean resize + /255 inside the graph
proprio        proprio_norm (B, J+G) float32 -> proprio_embed (B, E)
hypernet       latent_current (B, Z), latent_goal (B, Z) -> theta (B, P)      full variant, every step
hypernet_goal  latent_goal (B, Z) -> theta (B, P)                             goal (G) and hyperzero, once per goal
policy         latent_prev, latent_current, latent_goal (B, Z), proprio_embed_prev, proprio_embed (B, E)
               -> action_norm (B, chunk * A)                                  gcbc (no generated weights)

theta is laid out as :class:`hypergoal.theta.ThetaLayout`; the target MLP itself runs on the robot in numpy.
"""

from __future__ import annotations

import torch
from torch import nn

from hypergoal.manifest import GRAPH_IO  # graph role -> (input names, output names), the runtime binds them by name
from hypergoal.training.models.policy import GoalPolicy
from hypergoal.training.modules.hypernet import HyPoGen


class EncoderGraph(nn.Module):
    """Camera frame as the arm sends it -> latent, with the training image pipeline inside the graph.

    ``crop_px`` (top, left, height, width) [source px] or None; the (cropped) square side must be ``factor`` times
    the training size. The resize is the exact block mean rounded half up, as in ``training.data``.
    """

    def __init__(self, policy: GoalPolicy, crop_px: tuple[int, int, int, int] | None, factor: int):
        super().__init__()
        self.encoder = policy.encoder
        self.crop_px = crop_px
        self.factor = factor

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        x = image.permute(0, 3, 1, 2).to(torch.float32)
        if self.crop_px is not None:
            top, left, height, width = self.crop_px
            x = x[:, :, top:top + height, left:left + width]
        if self.factor > 1:
            n = self.factor * self.factor
            block_sum = torch.round(nn.functional.avg_pool2d(x, self.factor) * n)
            x = torch.floor((block_sum + n // 2) / n)
        return self.encoder(x / 255.0)


class ProprioGraph(nn.Module):
    """Normalised proprioception -> its embedding P(s)."""

    def __init__(self, policy: GoalPolicy):
        super().__init__()
        self.proprio = policy.proprio

    def forward(self, proprio_norm: torch.Tensor) -> torch.Tensor:
        return self.proprio(proprio_norm)


#: initializers --int8 and --fp16 leave in float32: HyPoGen's read-outs of an update code (the buffer ``readout`` of
#: the graphs' ``precomputed``), whose quadratic forms give an update's mean square; its variance is that minus the
#: squared mean, which a coarser copy cancels (int8 moved a small model's joint targets by 209 rad)
FULL_PRECISION = frozenset({"precomputed.readout"})


class _Precomputed(nn.Module):
    """HyPoGen's read-outs of its own parameters (``HyPoGen.precompute``), computed once and held as buffers, so
    the graph stores each as one initializer, shared by every block that reads it."""

    def __init__(self, policy: GoalPolicy):
        super().__init__()
        self.names: tuple[str, ...] = ()
        if isinstance(policy.hyper, HyPoGen):
            with torch.no_grad():
                tensors = policy.hyper.precompute()
            self.names = tuple(tensors)
            for name, tensor in tensors.items():
                self.register_buffer(name, tensor.contiguous())

    def get(self) -> dict[str, torch.Tensor] | None:
        return {name: getattr(self, name) for name in self.names} or None


class HypernetGraph(nn.Module):
    """Full variant: (z_t, z_goal) -> theta, dense in ThetaLayout order."""

    def __init__(self, policy: GoalPolicy):
        super().__init__()
        self.policy = policy
        self.precomputed = _Precomputed(policy)

    def forward(self, latent_current: torch.Tensor, latent_goal: torch.Tensor) -> torch.Tensor:
        return self.policy.theta(latent_current, latent_goal, self.precomputed.get()).dense()


class HypernetGoalGraph(nn.Module):
    """G-variant and HyperZero: z_goal -> theta (the current latent is not an input)."""

    def __init__(self, policy: GoalPolicy):
        super().__init__()
        self.policy = policy
        self.precomputed = _Precomputed(policy)

    def forward(self, latent_goal: torch.Tensor) -> torch.Tensor:
        return self.policy.theta(latent_goal, latent_goal, self.precomputed.get()).dense()


class GcbcPolicyGraph(nn.Module):
    """GCBC baseline: the fixed MLP on [z_(t-1), z_t, z_goal, P(s_(t-1)), P(s_t)] -> normalised action chunk."""

    def __init__(self, policy: GoalPolicy):
        super().__init__()
        self.gcbc = policy.gcbc

    def forward(self, latent_prev, latent_current, latent_goal, proprio_embed_prev, proprio_embed):
        return self.gcbc(torch.cat([latent_prev, latent_current, latent_goal, proprio_embed_prev, proprio_embed], -1))




def build_graph(role: str, policy: GoalPolicy, *, crop_px=None, factor: int = 1) -> nn.Module:
    """The module for ``role`` (see :data:`GRAPH_IO`), in eval mode."""
    modules = {"encoder": lambda: EncoderGraph(policy, crop_px, factor), "proprio": lambda: ProprioGraph(policy),
               "hypernet": lambda: HypernetGraph(policy), "hypernet_goal": lambda: HypernetGoalGraph(policy),
               "policy": lambda: GcbcPolicyGraph(policy)}
    return modules[role]().eval()
