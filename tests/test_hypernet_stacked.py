"""The stacked HyPoGen computes what the plain layer-by-layer HyPoGen computed: same theta, same gradients, and
checkpoints saved block by block (before the stacking) load and give the actions they gave then."""

import shutil
from pathlib import Path

import pytest
import torch

from hypergoal.theta import ThetaLayout
from hypergoal.training.checkpoint import load_checkpoint
from hypergoal.training.config import TrainConfig
from hypergoal.training.modules.hypernet import HyPoGen
from hypergoal.training.trainer import build_policy

from tests.hypogen_reference import reference_theta

ROOT = Path(__file__).resolve().parents[1]
# written by the per-block implementation (before the stacking): a small HyPoGen's state dict, conditioning and
# theta; latents fed to the shipped full checkpoint and the action chunks it gave
BEFORE = torch.load(Path(__file__).parent / "fixtures/hypogen_per_block_layout.pt", weights_only=False)


def perturbed(hyper: HyPoGen, seed: int) -> HyPoGen:
    """Parameters away from their initial values (step sizes included), so every term of theta matters."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in hyper.parameters():
            p.add_(0.2 * torch.randn(p.shape, generator=g))
    return hyper


@pytest.mark.parametrize("dims, rank, probe_rank", [((10, 9, 8, 7), 2, 3), ((7, 12, 5, 3), 3, 2),
                                                    ((30, 4, 40, 2), 2, 2), ((6, 6, 6, 6, 6), 4, 4)])
def test_stacked_theta_and_gradients_equal_the_layer_by_layer_reference(dims, rank, probe_rank):
    torch.manual_seed(0)
    hyper = perturbed(HyPoGen(ThetaLayout(dims), 12, blocks=3, width=8, rank=rank, probe_rank=probe_rank), 1)
    cond = torch.randn(5, 12)
    x = torch.randn(5, dims[0])
    fast, slow = hyper(cond), reference_theta(hyper, cond)
    torch.testing.assert_close(fast.dense(), slow.dense(), atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(fast.forward(x), slow.forward(x), atol=1e-5, rtol=1e-5)
    # gradients in float64, where the two orders of summation agree to rounding (float32 differs by ~1e-6 of scale)
    hyper, cond, x = hyper.double(), cond.double(), x.double()
    grads = []
    for theta in (hyper(cond), reference_theta(hyper, cond)):
        hyper.zero_grad()
        theta.forward(x).pow(2).sum().backward()
        grads.append({n: p.grad.clone() for n, p in hyper.named_parameters()})
    for name, grad in grads[1].items():
        assert grad.abs().sum() > 0 or "forward" in name, name  # the last pseudo-forward step feeds nothing
        torch.testing.assert_close(grads[0][name], grad, atol=1e-10, rtol=1e-9, msg=name)


def test_a_state_dict_saved_block_by_block_loads_and_gives_the_same_theta():
    small = BEFORE["small"]
    assert any(k.startswith("blocks.0.") for k in small["state_dict"])
    hyper = HyPoGen(ThetaLayout(small["layout"]), small["cond_dim"], blocks=small["blocks"], width=small["width"],
                    rank=small["rank"], probe_rank=small["probe_rank"])
    hyper.load_state_dict(dict(small["state_dict"]))
    with torch.no_grad():
        torch.testing.assert_close(hyper(small["cond"]).dense(), small["theta"], atol=1e-6, rtol=1e-5)


def test_the_shipped_full_checkpoint_gives_the_actions_it_gave_before():
    shipped = BEFORE["shipped"]
    ckpt = load_checkpoint(ROOT / shipped["checkpoint"])
    assert any(k.startswith("hyper.blocks.") for k in ckpt["state_dict"])  # saved in the old layout
    policy = build_policy(TrainConfig.from_dict(ckpt["config"]), ckpt["dims"])
    policy.load_state_dict(ckpt["state_dict"])
    with torch.no_grad():
        actions = policy.eval().act(*shipped["inputs"])
    torch.testing.assert_close(actions, shipped["actions"], atol=1e-5, rtol=1e-5)


def test_the_precomputed_readouts_give_the_same_theta_as_computing_them_inline():
    hyper = perturbed(HyPoGen(ThetaLayout((10, 9, 8, 7)), 12, blocks=2, width=8, rank=2), 3)
    cond = torch.randn(3, 12)
    with torch.no_grad():
        torch.testing.assert_close(hyper(cond, hyper.precompute()).dense(), hyper(cond).dense())


@pytest.mark.skipif(shutil.which("c++") is None and shutil.which("g++") is None,
                    reason="torch.compile on the CPU needs a C++ compiler")
def test_compiled_blocks_compute_the_same_theta():
    hyper = perturbed(HyPoGen(ThetaLayout((10, 9, 8, 7)), 12, blocks=2, width=8, rank=2), 4)
    cond = torch.randn(3, 12, requires_grad=True)
    eager = hyper(cond).dense()
    hyper.compile_blocks()
    compiled = hyper(cond).dense()
    torch.testing.assert_close(compiled, eager, atol=1e-5, rtol=1e-5)
    compiled.sum().backward()  # the compiled block trains too
    assert hyper.encode_weight.grad.abs().sum() > 0
