"""Optimisation-style hypernetwork (HyPoGen): theta is refined from a learned template by K blocks.

theta^k = theta^(k-1) + eta_k * delta^k. In a block, each layer's current weights are encoded to a small vector
e_l (through factorised probes U_l^T W_l V_l), a pseudo-forward pass runs from the conditioning embedding through
[h, e_l] layer by layer, a pseudo-backward pass from a learned "output gradient" g(alpha) produces one update code
per layer, and a low-rank decoder (shared by the blocks) maps each code to a weight-shaped update A B^T,
normalised over the whole tensor (LayerNorm without affine). Every layer of the target MLP is generated.

How it is computed, for speed on a CPU (training at batch 256 and the exported graph at batch 1 alike): the
parameters of all blocks and layers are stored stacked, so a block is a few batched ops over the L layers instead
of L times as many small ones; and since A and B are linear in the code, what a block needs of an update -- the
mean and spread of A B^T, the later blocks' probes of it -- comes from the code through matrices precomputed once
per forward, so no factor is built inside the loop (:class:`.lowrank.CodedLayer` keeps theta as the codes). The
spread is a set of quadratic forms c^T M c of the code, whose backward reuses the forward's product M c
(:class:`_QuadraticForms`); the bias is kept as the blocks' codes, and a block reads out only the probes of the
blocks after it. ``tests/hypogen_reference.py`` is the plain layer-by-layer computation this must equal.
The baseline HyperZero (direct per-layer heads) lives here too.
"""

from __future__ import annotations

import math
import re

import torch
from torch import nn
from torch.nn import functional as F

from hypergoal.theta import ThetaLayout
from hypergoal.training.modules.lowrank import EPS, CodedLayer, LowRankLayer, LowRankTheta
from hypergoal.training.modules.mlp import MLP


class Template(nn.Module):
    """The learned starting point theta^0: per layer W (out, in) and b (out,), default Linear initialisation."""

    def __init__(self, layout: ThetaLayout):
        super().__init__()
        self.layout = layout
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for s in layout.layers:
            w = torch.empty(s.out_dim, s.in_dim)
            nn.init.kaiming_uniform_(w, a=math.sqrt(5))
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(torch.zeros(s.out_dim)))

    def start(self, batch: int) -> list[LowRankLayer]:
        return [LowRankLayer(w, b.expand(batch, -1)) for w, b in zip(self.weights, self.biases, strict=True)]


def _split_factors(out: torch.Tensor, out_dim: int, in_dim: int, rank: int):
    """Decoder output (B, rank*(out+in) + out) -> A (B, out, r), B (B, in, r), bias update (B, out)."""
    a = out[:, : out_dim * rank].view(-1, out_dim, rank)
    b = out[:, out_dim * rank: (out_dim + in_dim) * rank].view(-1, in_dim, rank)
    return a, b, out[:, (out_dim + in_dim) * rank:]


def _pad(x: torch.Tensor, size: int, dim: int) -> torch.Tensor:
    """Zero-pad ``x`` along ``dim`` (-1 or -2) to ``size``."""
    missing = size - x.shape[dim]
    return F.pad(x, (0, missing) if dim == -1 else (0, 0, 0, missing)) if missing else x


def _gram_forms(dec: torch.Tensor, pairs: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
    """A factor's Gram pairs as symmetric quadratic forms of the code: decoder (L, n, out, r) -> M (L, n, P, n)
    with c^T M_q c = (A^T A)_(i_q j_q) for A = dec c, from one product of the decoder with itself."""
    n_layers, n, out, r = dec.shape
    rows = dec.permute(0, 3, 1, 2).reshape(n_layers, r * n, out)                          # (L, (r, n), out)
    gram = (rows @ rows.transpose(-1, -2)).view(n_layers, r, n, r, n).permute(1, 3, 0, 2, 4)  # D_i^T D_j: (r, r, L, n, n)
    i, j = pairs
    # the symmetric part of D_i^T D_j: (D_i^T D_j + D_j^T D_i) / 2
    return ((gram[i, j] + gram[j, i]) / 2).permute(1, 2, 0, 3)


def _linear_init(*shape: int, fan_in: int) -> nn.Parameter:
    """nn.Linear's default initialisation, U(-1/sqrt(fan_in), 1/sqrt(fan_in)), for a stacked weight or bias."""
    bound = 1.0 / math.sqrt(fan_in)
    return nn.Parameter(torch.empty(*shape).uniform_(-bound, bound))


class HyPoGen(nn.Module):
    """Conditioning alpha (B, cond_dim) -> target-MLP weights through ``blocks`` refinement steps.

    Parameters (K blocks, L layers, w = width, p = probe rank, c = cond_dim; weights in ``x @ W`` orientation):
    ``probe_out[l]`` (K, out_l, p), ``probe_in[l]`` (K, in_l, p); ``encode_weight`` (K, L, p*p + p, w) and
    ``encode_bias`` (K, L, w) map a probe to the layer's code e_l; ``alpha_weight`` (c, K, 2, w) and
    ``alpha_bias`` (K, 2, w) give each block's pseudo-forward start and output gradient; ``forward_weight``
    (K, L, 2w, w) on [h, e_l] and ``backward_weight`` (K, L, 3w, w) on [g, h_l, e_l], with biases (K, L, w);
    ``decode[l]`` the shared decoder; ``steps`` (K,) the step sizes eta_k. The last layer's pseudo-forward step
    feeds nothing (the backward pass starts from the output gradient) and is never computed.
    """

    def __init__(self, layout: ThetaLayout, cond_dim: int, *, blocks: int = 8, width: int = 64, rank: int = 4,
                 probe_rank: int = 4, step_init: float = 1e-2):
        super().__init__()
        self.layout = layout
        self.rank, self.probe_rank, self.width, self.n_blocks = rank, probe_rank, width, blocks
        specs, k, w, p = layout.layers, blocks, width, probe_rank
        n = len(specs)
        self.template = Template(layout)
        self.probe_out = nn.ParameterList([nn.Parameter(torch.randn(k, s.out_dim, p) / math.sqrt(s.out_dim))
                                           for s in specs])
        self.probe_in = nn.ParameterList([nn.Parameter(torch.randn(k, s.in_dim, p) / math.sqrt(s.in_dim))
                                          for s in specs])
        self.encode_weight = _linear_init(k, n, p * p + p, w, fan_in=p * p + p)
        self.encode_bias = _linear_init(k, n, w, fan_in=p * p + p)
        self.alpha_weight = _linear_init(cond_dim, k, 2, w, fan_in=cond_dim)
        self.alpha_bias = _linear_init(k, 2, w, fan_in=cond_dim)
        self.forward_weight = _linear_init(k, n, 2 * w, w, fan_in=2 * w)
        self.forward_bias = _linear_init(k, n, w, fan_in=2 * w)
        self.backward_weight = _linear_init(k, n, 3 * w, w, fan_in=3 * w)
        self.backward_bias = _linear_init(k, n, w, fan_in=3 * w)
        # The decoders hold most of the parameters; sharing them across blocks keeps the hypernetwork small enough
        # for the per-step budget while every block keeps its own probes, pseudo-passes and step size.
        self.decode = nn.ModuleList([nn.Linear(w, rank * (s.out_dim + s.in_dim) + s.out_dim) for s in specs])
        self.steps = nn.Parameter(torch.full((k,), step_init))
        self.out_max, self.in_max = max(s.out_dim for s in specs), max(s.in_dim for s in specs)
        self.register_buffer("weight_count", torch.tensor([[float(s.out_dim * s.in_dim)] for s in specs]),
                             persistent=False)                                           # (L, 1)
        self.register_buffer("bias_count", torch.tensor([[[float(s.out_dim)]] for s in specs]), persistent=False)
        mask = torch.zeros(n, 1, self.out_max)
        for i, s in enumerate(specs):
            mask[i, :, : s.out_dim] = 1.0
        self.register_buffer("out_mask", mask, persistent=False)                         # (L, 1, O)
        # the r(r+1)/2 entries (i <= j) of a symmetric r x r Gram matrix; off-diagonal ones count twice
        self.gram_pairs = torch.triu_indices(rank, rank).unbind(0)
        self.register_buffer("gram_pair_weight", 2.0 - (self.gram_pairs[0] == self.gram_pairs[1]).float(),
                             persistent=False)
        self._refine = _refine

    def compile_blocks(self) -> None:
        """Run the refinement block through ``torch.compile`` from now on (same function; compiled on first use,
        once for all blocks, since they share shapes)."""
        self._refine = torch.compile(_refine, dynamic=False)

    def precompute(self) -> dict[str, torch.Tensor]:
        """What every block reads, from the parameters: the probes and decoders padded to O = max out and
        I = max in and stacked over the L layers, and the read-outs of an update code (see the module docstring).

        ``readout`` (L, w+1, Q (w+1) + 2r): a code c = [g, 1] -> M_q c for its Q = 2P + 1 quadratic forms c^T M_q c,
        the P = r(r+1)/2 Gram pairs of A (off-diagonal ones x2, / out*in), those of B and the bias update's mean
        square, then 1^T A / (out*in) and 1^T B (the update's mean is their dot product). ``readout_probes``
        (L, w+1, K (2pr + p)): c -> U_j^T A, V_j^T B and U_j^T (centred bias update) for every block j.
        ``centred_bias`` (L, w+1, O): c -> the centred
        bias update (zero past each layer's out)."""
        specs, r, o_max, i_max, k_blocks = self.layout.layers, self.rank, self.out_max, self.in_max, self.n_blocks
        u = torch.stack([_pad(t.permute(1, 0, 2).flatten(1), o_max, -2) for t in self.probe_out])  # (L, O, Kp)
        v = torch.stack([_pad(t.permute(1, 0, 2).flatten(1), i_max, -2) for t in self.probe_in])   # (L, I, Kp)
        w0 = torch.stack([_pad(_pad(t, i_max, -1), o_max, -2) for t in self.template.weights])    # (L, O, I)
        u_k, v_k = u.unflatten(-1, (k_blocks, -1)), v.unflatten(-1, (k_blocks, -1))           # (L, O|I, K, p)
        decoders = []
        for dec, s in zip(self.decode, specs, strict=True):
            parts = torch.cat([dec.weight, dec.bias.unsqueeze(-1)], -1).split([s.out_dim * r, s.in_dim * r, s.out_dim])
            decoders.append(torch.cat([_pad(t, size, -2) for t, size in
                                       zip(parts, (o_max * r, i_max * r, o_max), strict=True)]).T)
        decoder = torch.stack(decoders)                                                   # (L, w + 1, D)
        dec_a = decoder[..., : o_max * r].unflatten(-1, (o_max, r))                      # (L, w + 1, O, r)
        dec_b = decoder[..., o_max * r: (o_max + i_max) * r].unflatten(-1, (i_max, r))   # (L, w + 1, I, r)
        dec_bias = decoder[..., (o_max + i_max) * r:]                                    # (L, w + 1, O)
        centred = (dec_bias - dec_bias.sum(-1, keepdim=True) / self.bias_count) * self.out_mask
        n_weight = self.weight_count.view(-1, 1, 1)
        forms = torch.cat([_gram_forms(dec_a, self.gram_pairs) * (self.gram_pair_weight.view(1, 1, -1, 1) / n_weight
                                                                  .unsqueeze(-1)),
                           _gram_forms(dec_b, self.gram_pairs),
                           (centred @ centred.transpose(-1, -2)).unsqueeze(2) / self.bias_count.unsqueeze(-1)], 2)
        probe_reads = torch.cat([torch.einsum("lvor,lokp->lvkpr", dec_a, u_k).flatten(-2),
                                 torch.einsum("lvir,likp->lvkpr", dec_b, v_k).flatten(-2),
                                 torch.einsum("lvo,lokp->lvkp", centred, u_k)], -1)     # (L, w + 1, K, 2pr + p)
        w, fw, bw = self.width, self.forward_weight, self.backward_weight
        bias0 = torch.stack([_pad(t, o_max, -1) for t in self.template.biases]).unsqueeze(1)  # (L, 1, O)
        return {
            "u": u_k.permute(2, 0, 1, 3), "readout": forms.flatten(2), "factor_sums": torch.cat([dec_a.sum(2) / n_weight, dec_b.sum(2)], -1),  # u (K, L, O, p)
            "readout_probes": probe_reads.flatten(-2), "centred_bias": centred, "bias0": bias0,
            "probe0": torch.einsum("lokp,loi,likq->lkpq", u_k, w0, v_k).flatten(-2).unsqueeze(1),  # (L, 1, K, pp)
            "bias_probe0": torch.einsum("lbo,lokp->lbkp", bias0, u_k),                    # (L, 1, K, p)
            "probe_sums": torch.einsum("lkp,lkq->lkpq", u_k.sum(1), v_k.sum(1)).flatten(-2).unsqueeze(1),
            # the code's share of the forward and backward steps, with their biases: (K, L, w, 2w), (K, L, 1, 2w)
            "code_w": torch.cat([fw[:, :, w:], bw[:, :, 2 * w:]], -1),
            "code_b": torch.cat([self.forward_bias, self.backward_bias], -1).unsqueeze(2),
            # what h_l feeds: the next pseudo-forward step and its own backward step, in one product (K, L, w, 2w);
            # the output gradient's share of the backward step (K, L, w, w)
            "hidden_w": torch.cat([fw[:, :, :w], bw[:, :, w:2 * w]], -1), "grad_w": bw[:, :, :w],
        }

    def forward(self, cond: torch.Tensor, precomputed: dict[str, torch.Tensor] | None = None) -> LowRankTheta:
        """theta for ``cond`` (B, cond_dim). ``precomputed``: :meth:`precompute`'s result for these parameters,
        to reuse it (an exported graph holds it as constants); by default it is computed here."""
        s = self.precompute() if precomputed is None else precomputed
        batch, n_layers, k_blocks = cond.shape[0], len(self.layout.layers), self.n_blocks
        w, r, p = self.width, self.rank, self.probe_rank
        alpha = (cond @ self.alpha_weight.flatten(1) + self.alpha_bias.flatten()).view(batch, k_blocks, 2, w)
        h_start, out_grad = F.silu(alpha[:, :, 0]).transpose(0, 1), alpha[:, :, 1].transpose(0, 1)  # (K, B, w)
        # every block's first pseudo-forward step from its start and its output gradient's share of the last
        # backward step, in one product each: (K, B, 2w), (K, B, w)
        first_terms, grad_terms = h_start @ s["hidden_w"][:, 0], out_grad @ s["grad_w"][:, -1]
        # the probes U_j^T W V_j and U_j^T b of the blocks still to run: (L, B|1, K - k, pp + p)
        state = torch.cat([s["probe0"], s["bias_probe0"]], -1)
        ones = torch.ones(n_layers, batch, 1, dtype=cond.dtype)
        codes, coefs, shifts, bias_scales = [], [], [], []
        per_block = 2 * p * r + p
        for k in range(k_blocks):
            code, coef, shift, bias_scale = self._refine(
                state[:, :, 0], first_terms[k], grad_terms[k], self.encode_weight[k], self.encode_bias[k],
                s["code_w"][k], s["code_b"][k], s["hidden_w"][k], s["grad_w"][k], self.steps[k], s["readout"],
                s["factor_sums"], ones, pairs=len(self.gram_pairs[0]), rank=r)
            codes.append(code)
            coefs.append(coef)
            shifts.append(shift)
            bias_scales.append(bias_scale)
            if k + 1 < k_blocks:
                state = state[:, :, 1:] + _probe_update(
                    code, coef, shift, bias_scale, s["readout_probes"][..., (k + 1) * per_block:],
                    s["probe_sums"][:, :, k + 1:], p, r)
        code = torch.stack(codes, 2)                                                      # (L, B, K, w + 1)
        bias_code = (code * torch.stack(bias_scales, -1).unsqueeze(-1)).sum(2)            # (L, B, w + 1)
        bias = s["bias0"] + bias_code @ s["centred_bias"]                                 # (L, B, O)
        return self._theta(code, torch.stack(coefs, -1), torch.stack(shifts).sum(0), bias)

    def _theta(self, code: torch.Tensor, coef: torch.Tensor, shift: torch.Tensor, bias: torch.Tensor) -> LowRankTheta:
        """theta as the K blocks' codes (L, B, K, w + 1), scales (L, B, K), shifts (L, B) and biases (L, B, O),
        layer by layer, with each layer's own (unpadded) decoder."""
        layers, r = [], self.rank
        for l, (dec, spec) in enumerate(zip(self.decode, self.layout.layers, strict=True)):
            weight = torch.cat([dec.weight, dec.bias.unsqueeze(-1)], -1)                  # (D_l, w + 1)
            dec_a, dec_b = weight[: spec.out_dim * r], weight[spec.out_dim * r: (spec.out_dim + spec.in_dim) * r]
            layers.append(CodedLayer(self.template.weights[l], bias[l, :, : spec.out_dim], code[l], coef[l], shift[l],
                                     dec_a.view(spec.out_dim, r, -1), dec_b.view(spec.in_dim, r, -1)))
        return LowRankTheta(self.layout, layers)

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        _stack_per_block_parameters(state_dict, prefix)
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)


class _QuadraticForms(torch.autograd.Function):
    """Codes c (L, B, n) and symmetric forms M (L, n, Q n) -> c^T M_q c (L, B, Q), with a backward that reuses
    the forward's product M c: d/dc = 2 sum_q g_q M_q c, so only the forms' own gradient needs a product."""

    @staticmethod
    def forward(ctx, code: torch.Tensor, forms: torch.Tensor) -> torch.Tensor:
        applied = (code @ forms).view(*code.shape[:-1], -1, code.shape[-1])               # (L, B, Q, n): M_q c
        ctx.save_for_backward(code, applied)
        return (applied * code.unsqueeze(-2)).sum(-1)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        code, applied = ctx.saved_tensors
        grad_code = grad_forms = None
        if ctx.needs_input_grad[0]:
            grad_code = 2 * (grad.unsqueeze(-2) @ applied).squeeze(-2)
        if ctx.needs_input_grad[1]:
            grad_forms = code.transpose(-1, -2) @ (grad.unsqueeze(-1) * code.unsqueeze(-2)).flatten(-2)
        return grad_code, grad_forms


def _quadratic_forms(code: torch.Tensor, forms: torch.Tensor) -> torch.Tensor:
    """c^T M_q c (L, B, Q) for codes (L, B, n) and symmetric forms (L, n, Q n); the hand-written backward while
    training, the same plain ops otherwise (an exported graph traces them)."""
    if torch.is_grad_enabled() and (code.requires_grad or forms.requires_grad) and not torch.jit.is_tracing():
        return _QuadraticForms.apply(code, forms)
    return ((code @ forms).view(*code.shape[:-1], -1, code.shape[-1]) * code.unsqueeze(-2)).sum(-1)


def _refine(probe, first_terms, grad_terms, encode_w, encode_b, code_w, code_b, hidden_w, grad_w, step, readout,
            factor_sums, ones, *, pairs: int, rank: int):
    """One refinement block for all L layers at once (shapes in :meth:`HyPoGen.forward`).

    probe (L, B|1, pp + p): U^T W V and U^T b of the current weights and bias -> the update code c (L, B, w + 1),
    the scale coef of the update A B^T, its shift coef * mean, and the bias update's scale (L, B each).
    """
    n_layers, batch = ones.shape[:2]
    w, r = first_terms.shape[-1] // 2, rank
    e = F.silu(probe @ encode_w + encode_b.unsqueeze(1))                                   # (L, B|1, w)
    code_terms = e @ code_w + code_b                      # (L, B|1, 2w): e_l's share of [forward, backward] step
    # pseudo-forward: h_(l+1) = SiLU(F [h_l, e_l]); each h_l's share of its backward step is kept for the way back
    # (the last layer's forward step feeds nothing and is not computed)
    terms, back = first_terms + code_terms[0], []
    for l in range(1, n_layers):
        back.append(terms[:, w:])
        terms = F.silu(terms[:, :w]) @ hidden_w[l] + code_terms[l]                        # (B, 2w)
    back.append(terms[:, w:])
    grads = [F.silu(grad_terms + back[-1])]
    for l in reversed(range(n_layers - 1)):
        grads.insert(0, F.silu(grads[0] @ grad_w[l] + back[l]))
    code = torch.cat([torch.stack(grads), ones], -1)                                       # (L, B, w + 1)
    # the code's quadratic forms (Gram pairs of A and B, the bias update's mean square) and the factor sums
    forms = _quadratic_forms(code, readout)                                                # (L, B, Q)
    sum_a, sum_b = (code @ factor_sums).split(r, -1)
    # step * LayerNorm(A B^T) over each layer's out*in entries: the mean square |A B^T|^2 / n is
    # sum_ij (A^T A)_ij (B^T B)_ij / n
    mean = (sum_a * sum_b).sum(-1)
    var = ((forms[..., :pairs] * forms[..., pairs:-1]).sum(-1) - mean * mean).clamp_min(0.0)
    coef = step / torch.sqrt(var + EPS)
    return code, coef, coef * mean, step / torch.sqrt(forms[..., -1] + EPS)


def _probe_update(code, coef, shift, bias_scale, readout, probe_sums, p: int, r: int) -> torch.Tensor:
    """What block k's update adds to the probes of the J later blocks: code (L, B, w + 1), its scales (L, B),
    ``readout`` (L, w + 1, J (2pr + p)), ``probe_sums`` (L, 1, J, pp) -> (L, B, J, pp + p)."""
    n_layers, batch = code.shape[:2]
    ua, vb, bias_probe = (code @ readout).view(n_layers, batch, -1, 2 * p * r + p).split([p * r, p * r, p], -1)
    # (U_j^T A)(B^T V_j), as broadcasts (a batched matmul of 4 x 4 matrices is slower)
    pq = (ua.unflatten(-1, (p, 1, r)) * vb.unflatten(-1, (1, p, r))).sum(-1).flatten(-2)  # (L, B, J, pp)
    return torch.cat([coef.view(n_layers, batch, 1, 1) * pq - shift.view(n_layers, batch, 1, 1) * probe_sums,
                      bias_scale.view(n_layers, batch, 1, 1) * bias_probe], -1)


_OLD_BLOCK_KEY = re.compile(r"blocks\.(\d+)\.(.+)")


def _stack_per_block_parameters(state: dict, prefix: str) -> None:
    """Rewrite, in place, a state dict saved when each block was its own module (``blocks.<k>.encode.<l>.weight``
    ...) into the stacked parameters; a stacked state dict is left as it is."""
    old: dict[int, dict[str, torch.Tensor]] = {}
    for key in [k for k in state if k.startswith(prefix + "blocks.")]:
        match = _OLD_BLOCK_KEY.fullmatch(key[len(prefix):])
        old.setdefault(int(match.group(1)), {})[match.group(2)] = state.pop(key)
    if not old:
        return
    blocks = [old[k] for k in sorted(old)]
    n_layers = len([k for k in blocks[0] if k.startswith("probe_out.")])

    def stacked(name: str, transpose: bool) -> torch.Tensor:  # (K, L, ...)
        return torch.stack([torch.stack([b[name.format(l)].T if transpose else b[name.format(l)]
                                         for l in range(n_layers)]) for b in blocks])

    for l in range(n_layers):
        state[f"{prefix}probe_out.{l}"] = torch.stack([b[f"probe_out.{l}"] for b in blocks])
        state[f"{prefix}probe_in.{l}"] = torch.stack([b[f"probe_in.{l}"] for b in blocks])
        for part in ("weight", "bias"):
            state[f"{prefix}decode.{l}.{part}"] = blocks[0][f"decode.{l}.{part}"]
    for new, old_name in (("encode", "encode"), ("forward", "forward_steps"), ("backward", "backward_steps")):
        state[f"{prefix}{new}_weight"] = stacked(old_name + ".{}.weight", transpose=True)
        state[f"{prefix}{new}_bias"] = stacked(old_name + ".{}.bias", transpose=False)
    state[f"{prefix}alpha_weight"] = torch.stack([torch.stack([b["start.weight"].T, b["output_grad.weight"].T], 1)
                                                  for b in blocks], 1)                   # (c, K, 2, w)
    state[f"{prefix}alpha_bias"] = torch.stack([torch.stack([b["start.bias"], b["output_grad.bias"]])
                                                for b in blocks])                         # (K, 2, w)


class HyperZeroHeads(nn.Module):
    """Baseline: direct per-layer heads from the conditioning, W_l = W0_l + A_l(alpha) B_l(alpha)^T / sqrt(r)."""

    def __init__(self, layout: ThetaLayout, cond_dim: int, *, width: int = 256, rank: int = 8):
        super().__init__()
        self.layout = layout
        self.rank = rank
        self.template = Template(layout)
        self.trunk = MLP([cond_dim, width, width])
        self.heads = nn.ModuleList([nn.Linear(width, rank * (s.out_dim + s.in_dim) + s.out_dim)
                                    for s in layout.layers])
        for head in self.heads:  # small start, near the template
            nn.init.normal_(head.weight, std=1e-3)
            nn.init.zeros_(head.bias)

    def forward(self, cond: torch.Tensor) -> LowRankTheta:
        h = F.silu(self.trunk(cond))
        layers = self.template.start(cond.shape[0])
        scale = torch.full((cond.shape[0],), 1.0 / math.sqrt(self.rank))
        zero = torch.zeros(cond.shape[0])
        for s, head, layer in zip(self.layout.layers, self.heads, layers, strict=True):
            a, b, d_bias = _split_factors(head(h), s.out_dim, s.in_dim, self.rank)
            layer.add(a, b, scale, zero)
            layer.bias = layer.bias + d_bias
        return LowRankTheta(self.layout, layers)
