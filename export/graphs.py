"""The torch modules that become the bundle's ONNX graphs, each a thin view of a trained :class:`GoalPolicy`.

encoder        image (B, H, W, 3) uint8 -> latent (B, Z)           crop + block-mean resize + /255 inside the graph
proprio        proprio_norm (B, J+G) float32 -> proprio_embed (B, E)
hypernet       latent_current (B, Z), latent_goal (B, Z) -> theta (B, P)      full variant, every step
hypernet_goal  latent_goal (B, Z) -> theta (B, P)                             goal (G) and hyperzero, once per goal
policy         latent_prev, latent_current, latent_goal (B, Z), proprio_embed_prev, proprio_embed (B, E)
               -> action_norm (B, chunk * A)       gcbc (the fixed MLP), and the full variant: the hypernetwork
                                                   and the target MLP it generates, theta kept as update codes

theta is laid out as :class:`hypergoal.theta.ThetaLayout`; for the per-goal variants (and full bundles exported
before the full variant's policy graph) the target MLP runs on the robot in numpy.
"""

from __future__ import annotations

import torch
from torch import nn

from hypergoal.manifest import GRAPH_IO  # graph role -> (input names, output names), the runtime binds them by name
from hypergoal.training.models.policy import GoalPolicy
from hypergoal.training.modules.hypernet import HyPoGen, _pad
from hypergoal.training.modules.lowrank import EPS

F_silu = nn.functional.silu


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


#: initializers --int8 and --fp16 leave in float32: HyPoGen's read-outs of an update code (the buffers ``readout``,
#: ``factor_sums``, ``readout_probes`` and ``centred_bias`` of the hypernet graphs' ``precomputed``; ``readout`` and
#: ``readout_quad`` of the full variant's policy graph), whose quadratic forms give an update's mean square; its
#: variance is that minus the squared mean, which a coarser copy cancels (int8 moved a small model's joint targets
#: by 209 rad)
FULL_PRECISION = frozenset({"precomputed.readout", "precomputed.factor_sums", "precomputed.readout_probes",
                            "precomputed.centred_bias", "readout", "readout_quad"})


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



def _code_readouts(hyper: HyPoGen) -> dict[str, torch.Tensor]:
    """What :class:`HypernetActionGraph` reads of ``hyper``, from its parameters (float64 products).

    Per layer l (zero-padded to O = max out, I = max in) and update code c = [g, 1] (w + 1):
      ``readout`` (L, w+1, N): c -> [2 (P + 3) quadratic-form rows | U_j^T A' | B'^T V_j | d_bias U_j, 0]. The
        forms c^T M c are, in order, the P = r(r+1)/2 Gram pairs of A (off-diagonal x2, / out*in), the update's
        mean mu, the bias update's mean square, EPS, then the P Gram pairs of B, -mu, 1, 1: the P + 3 products of
        the two halves give
        var = |A B^T|^2 / n - mu^2 (+ EPS) and the bias update's mean square (+ EPS). A' = [A, (1^T A / n) su_j]
        and B' = [B, -(1^T B) sv_j] fold the mean's share into the probe update (coef A'B'^T); the 0 column keeps
        the state's constant 1.
      ``state0`` (1, L, 1, S): the probes U_j^T W0 V_j and U_j^T b0 of every block j, then 1;
      ``select`` (K, L, S, w): block k's rows of the probe encoder, its bias on the constant 1;
      ``centred_bias`` (L, w+1, O): c -> the centred bias update.
    """
    s = {name: t.detach().double() for name, t in hyper.precompute().items()}
    specs, k_blocks, w, r, p = hyper.layout.layers, hyper.n_blocks, hyper.width, hyper.rank, hyper.probe_rank
    n_layers, o_max, i_max = len(specs), hyper.out_max, hyper.in_max
    decoders = []
    for dec, spec in zip(hyper.decode, specs, strict=True):
        weight = torch.cat([dec.weight, dec.bias.unsqueeze(-1)], -1).detach().double()      # (D_l, w + 1)
        a, b, bias = weight.split([spec.out_dim * r, spec.in_dim * r, spec.out_dim])
        decoders.append((_pad(a.view(spec.out_dim, r, w + 1).permute(2, 0, 1), o_max, -2),
                         _pad(b.view(spec.in_dim, r, w + 1).permute(2, 0, 1), i_max, -2), _pad(bias.T, o_max, -1)))
    dec_a = torch.stack([d[0] for d in decoders])                                          # (L, w+1, O, r)
    dec_b = torch.stack([d[1] for d in decoders])                                          # (L, w+1, I, r)
    dec_bias = torch.stack([d[2] for d in decoders])                                       # (L, w+1, O)
    n_weight = torch.tensor([float(spec.out_dim * spec.in_dim) for spec in specs], dtype=torch.float64)
    n_bias = torch.tensor([float(spec.out_dim) for spec in specs], dtype=torch.float64)
    mask = torch.stack([(torch.arange(o_max) < spec.out_dim).double() for spec in specs])  # (L, O)
    centred = (dec_bias - dec_bias.sum(-1, keepdim=True) / n_bias.view(-1, 1, 1)) * mask.unsqueeze(1)
    sum_a, sum_b = dec_a.sum(2), dec_b.sum(2)                                              # (L, w+1, r)
    rows, cols = torch.triu_indices(r, r)
    pair_weight = 2.0 - (rows == cols).double()
    gram_a = torch.einsum("lvop,luop->lpvu", dec_a[..., rows], dec_a[..., cols]) * (
        pair_weight.view(1, -1, 1, 1) / n_weight.view(-1, 1, 1, 1))
    gram_b = torch.einsum("lvip,luip->lpvu", dec_b[..., rows], dec_b[..., cols])
    mean = torch.einsum("lvr,lur->lvu", sum_a, sum_b).unsqueeze(1) / n_weight.view(-1, 1, 1, 1)
    bias_square = torch.einsum("lvo,luo->lvu", centred, centred).unsqueeze(1) / n_bias.view(-1, 1, 1, 1)
    one = torch.zeros(n_layers, 1, w + 1, w + 1, dtype=torch.float64)
    one[..., w, w] = 1.0
    forms = torch.cat([gram_a, mean, bias_square, EPS * one, gram_b, -mean, one, one], 1)  # (L, 2P+6, w+1, w+1)
    quad = forms.permute(0, 2, 1, 3).flatten(2)                                            # (L, w+1, (2P+6)(w+1))
    u = s["u"].permute(1, 0, 2, 3)                                                         # (L, K, O, p)
    v = torch.stack([_pad(t.detach().double(), i_max, -2) for t in hyper.probe_in])       # (L, K, I, p)
    su, sv = u.sum(2), v.sum(2)                                                            # (L, K, p)
    bias_probe = torch.einsum("lvo,lkop->lvkp", centred, u).flatten(2)                     # (L, w+1, K p)
    ua = torch.cat([torch.einsum("lvor,lkop->lvkpr", dec_a, u),
                    torch.einsum("lvr,lkp->lvkpr", sum_a / n_weight.view(-1, 1, 1), su)], -1).flatten(2)
    vb = torch.cat([torch.einsum("lvir,lkip->lvkrp", dec_b, v),
                    -torch.einsum("lvr,lkp->lvkrp", sum_b, sv)], -2).flatten(2)
    zero = torch.zeros(n_layers, w + 1, 1, dtype=torch.float64)
    readout = torch.cat([quad, ua, vb, bias_probe, zero], -1)
    pp = p * p
    ones = torch.ones(n_layers, 1, dtype=torch.float64)
    state0 = torch.cat([s["probe0"].flatten(1), torch.einsum("lbo,lkop->lbkp", s["bias0"], u).flatten(1), ones], -1)
    size = k_blocks * (pp + p) + 1
    select = torch.zeros(k_blocks, n_layers, size, w, dtype=torch.float64)
    encode_w = hyper.encode_weight.detach().double()                                      # (K, L, pp + p, w)
    for k in range(k_blocks):
        select[k, :, k * pp:(k + 1) * pp] = encode_w[k, :, :pp]
        select[k, :, k_blocks * pp + k * p: k_blocks * pp + (k + 1) * p] = encode_w[k, :, pp:]
        select[k, :, -1] = hyper.encode_bias.detach().double()[k]
    return {"readout": readout, "state0": state0.view(1, n_layers, 1, size), "select": select,
            "centred_bias": centred}


class HypernetActionGraph(nn.Module):
    """Full variant, hypernetwork and target MLP in one graph: (latents, embeddings) -> the normalised action
    chunk (B, chunk * A), the same function as ``policy.act``, with theta kept as the blocks' update codes.

    Laid out for few ONNX nodes at batch 1: everything of a block is batched over the L layers as (B, L, 1, .)
    but the two pseudo-passes; the probes of every block live in one state vector that a block reads with one
    product (``select``) and updates with one; the update's mean, spread and probes are quadratic and bilinear
    forms of its code, read out with one product (:func:`_code_readouts`); the target MLP applies theta as codes.
    """

    def __init__(self, policy: GoalPolicy):
        super().__init__()
        hyper = policy.hyper
        if not isinstance(hyper, HyPoGen):
            raise TypeError("the policy graph of a theta variant is HyPoGen's (the full variant)")
        self.condition = policy.condition
        self.layout = hyper.layout
        k_blocks, w, r, p = hyper.n_blocks, hyper.width, hyper.rank, hyper.probe_rank
        n_layers, pp = len(hyper.layout.layers), p * p
        self.half = r * (r + 1) // 2 + 3  # the quadratic forms per half (see _code_readouts)
        self.sizes = (k_blocks, w, r, p)
        with torch.no_grad():
            t = _code_readouts(hyper)
            s = {name: x.detach().double() for name, x in hyper.precompute().items()}
            steps = hyper.steps.detach().double()
            # prologue: cond -> [every block's pseudo-forward start (pre-activation) | its output gradient's share
            # of the last layer's backward step], one product; the starts' share of the first step, one product
            aw, ab = hyper.alpha_weight.detach().double(), hyper.alpha_bias.detach().double()
            grad_last = s["grad_w"][:, -1]                                               # (K, w, w)
            og_w = torch.einsum("ckw,kwv->ckv", aw[:, :, 1], grad_last)
            og_b = torch.einsum("kw,kwv->kv", ab[:, 1], grad_last)
            self.register_buffer("alpha_w", torch.cat([aw[:, :, 0].flatten(1), og_w.flatten(1)], 1).float())
            self.register_buffer("alpha_b", torch.cat([ab[:, 0].flatten(), og_b.flatten()]).float())
            self.register_buffer("first_w", s["hidden_w"][:, 0].float())                # (K, w, 2w)
            self.register_buffer("readout", t["readout"].float())
            # the last block needs only the quadratic forms (its own initializer, named in FULL_PRECISION)
            self.register_buffer("readout_quad", t["readout"][..., : 2 * self.half * (w + 1)].float().contiguous())
            self.register_buffer("state0", t["state0"].float())
            self.register_buffer("select", t["select"][1:].float())                      # blocks 1..K-1
            e0 = nn.functional.silu(t["state0"] @ t["select"][0])
            self.register_buffer("code_terms0", (e0 @ s["code_w"][0] + s["code_b"][0]).float())  # (1, L, 1, 2w)
            self.register_buffer("code_w", s["code_w"][1:].float())                      # (K-1, L, w, 2w)
            self.register_buffer("code_b", s["code_b"][1:].float())                      # (K-1, L, 1, 2w)
            self.register_buffer("hidden_w", s["hidden_w"][:, 1:].float())               # (K, L-1, w, 2w)
            self.register_buffer("grad_w", s["grad_w"][:, :-1].float())                  # (K, L-1, w, w)
            # the products -> [var + EPS, bias mean square + EPS] / step^2, whose -1/2 power is [coef, bias scale]
            half = self.half
            combine = torch.zeros(k_blocks, half, 2, dtype=torch.float64)
            combine[:, : half - 2, 0] = 1.0                # the Gram products and -mu^2
            combine[:, half - 2, 1] = 1.0                  # the bias update's mean square
            combine[:, half - 1, :] = 1.0                  # EPS
            self.register_buffer("combine", (combine / steps.square().view(-1, 1, 1)).float())
            self.floors = [EPS / float(step) ** 2 for step in steps]
            self.signs = None if bool((steps > 0).all()) else steps.sign().float()
            # [coef, bias scale] -> the state update's scale, column by column
            expand = torch.zeros(2, k_blocks * (pp + p) + 1)
            expand[0, : k_blocks * pp], expand[1, k_blocks * pp:] = 1.0, 1.0
            self.register_buffer("expand", expand)
            # [coef, bias scale] and the mean mu -> the target MLP's per-code column scales [coef x r, -coef mu, b]
            scale_cols = torch.zeros(2, r + 2)
            scale_cols[0, : r + 1], scale_cols[1, r + 1] = 1.0, 1.0
            self.register_buffer("scale_cols", scale_cols)
            mean_cols = torch.zeros(1, r + 2)
            mean_cols[0, r] = -1.0
            self.register_buffer("mean_cols", mean_cols)
            mean_base = torch.ones(r + 2)
            mean_base[r] = 0.0
            self.register_buffer("mean_base", mean_base)
            # target MLP, per layer: x -> [x W0^T + b0 | x . dec_b, sum x, 1 as (w+1, r+2)] and back to out
            for l, (dec, spec) in enumerate(zip(hyper.decode, hyper.layout.layers, strict=True)):
                weight = torch.cat([dec.weight, dec.bias.unsqueeze(-1)], -1).detach().double()  # (D_l, w + 1)
                dec_a = weight[: spec.out_dim * r].view(spec.out_dim, r, w + 1)
                dec_b = weight[spec.out_dim * r: (spec.out_dim + spec.in_dim) * r].view(spec.in_dim, r, w + 1)
                x_cols = torch.zeros(spec.in_dim, w + 1, r + 2, dtype=torch.float64)
                x_cols[:, :, :r] = dec_b.permute(0, 2, 1)
                x_cols[:, w, r] = 1.0
                x_bias = torch.zeros(w + 1, r + 2, dtype=torch.float64)
                x_bias[w, r + 1] = 1.0
                self.register_buffer(f"mlp_x{l}", torch.cat([hyper.template.weights[l].detach().double().T,
                                                            x_cols.flatten(1)], 1).float())
                self.register_buffer(f"mlp_xb{l}", torch.cat([hyper.template.biases[l].detach().double(),
                                                             x_bias.flatten()]).float())
                a_rows = torch.zeros(w + 1, r + 2, spec.out_dim, dtype=torch.float64)
                a_rows[:, :r] = dec_a.permute(2, 1, 0)
                a_rows[w, r] = 1.0
                a_rows[:, r + 1] = t["centred_bias"][l, :, : spec.out_dim]
                self.register_buffer(f"mlp_a{l}", a_rows.flatten(0, 1).float())

    def forward(self, latent_prev, latent_current, latent_goal, proprio_embed_prev, proprio_embed):
        silu = nn.functional.silu
        k_blocks, w, r, p = self.sizes
        n_layers = len(self.layout.layers)
        cond = self.condition(torch.cat([latent_current, latent_goal], -1))
        batch = cond.shape[0]
        alpha = torch.addmm(self.alpha_b, cond, self.alpha_w).view(batch, 2 * k_blocks, 1, w)
        starts, out_grads = alpha.split(k_blocks, 1)                                     # (B, K, 1, w) each
        firsts = (silu(starts) @ self.first_w).split(1, 1)                                # K x (B, 1, 1, 2w)
        out_grads = out_grads.split(1, 1)                                                # K x (B, 1, 1, w)
        ones = torch.ones_like(out_grads[0][..., :1]).expand(batch, n_layers, 1, 1)
        half = self.half
        n_quad, n_ua = 2 * half * (w + 1), k_blocks * p * 2 * r
        state, codes, scales, forms = None, [], [], []
        for k in range(k_blocks):
            if k == 0:
                terms = self.code_terms0
            else:
                terms = silu(state @ self.select[k - 1]) @ self.code_w[k - 1] + self.code_b[k - 1]
            ct = terms.split(1, 1)                                                       # L x (B|1, 1, 1, 2w)
            forward, back = firsts[k] + ct[0], []
            for l in range(n_layers - 1):
                f_l, b_l = forward.split(w, -1)
                back.append(b_l)
                hidden = silu(f_l)
                if l + 1 < n_layers - 1:
                    forward = hidden @ self.hidden_w[k, l] + ct[l + 1]
            back.append(hidden @ self.hidden_w[k, -1, :, w:] + ct[-1][..., w:])
            grads = [silu(out_grads[k] + back[-1])]
            for l in reversed(range(n_layers - 1)):
                grads.insert(0, silu(grads[0] @ self.grad_w[k, l] + back[l]))
            code = torch.cat([torch.cat(grads, 1), ones], -1)                            # (B, L, 1, w+1)
            last = k + 1 == k_blocks
            y = code @ (self.readout_quad if last else self.readout)
            yq, ua, vb, bias_probe = (y, None, None, None) if last else y.split([n_quad, n_ua, n_ua, k_blocks * p + 1], -1)
            q = yq.reshape(batch, n_layers, 2 * half, w + 1) @ code.transpose(-1, -2)   # (B, L, 2 half, 1)
            prod = q.reshape(batch, n_layers, 1, 2, half).prod(-2)                        # (B, L, 1, half)
            scale = (prod @ self.combine[k]).clamp_min(self.floors[k]).pow(-0.5)         # (B, L, 1, 2)
            if self.signs is not None:
                scale = scale * self.signs[k]
            if not last:
                pq = ua.reshape(batch, n_layers, k_blocks, p, 2 * r) @ vb.reshape(batch, n_layers, k_blocks, 2 * r, p)
                update = torch.cat([pq.reshape(batch, n_layers, 1, k_blocks * p * p), bias_probe], -1)
                state = (self.state0 if k == 0 else state) + update * (scale @ self.expand)
            codes.append(code)
            scales.append(scale)
            forms.append(q)
        codes = torch.cat(codes, 2)                                                      # (B, L, K, w+1)
        scales = torch.cat(scales, 2)                                                    # (B, L, K, 2)
        mean = torch.cat(forms, -1)[:, :, half - 3: half - 2].transpose(-1, -2)          # (B, L, K, 1)
        cols = (scales @ self.scale_cols) * (mean @ self.mean_cols + self.mean_base)     # (B, L, K, r+2)
        codes_l, cols_l = codes.split(1, 1), cols.split(1, 1)
        h = torch.cat([latent_prev, latent_current, proprio_embed_prev, proprio_embed], -1)
        for l, spec in enumerate(self.layout.layers):
            base, xb = torch.addmm(getattr(self, f"mlp_xb{l}"), h, getattr(self, f"mlp_x{l}")).split(
                [spec.out_dim, (w + 1) * (r + 2)], -1)
            inner = (codes_l[l] @ xb.reshape(batch, 1, w + 1, r + 2)) * cols_l[l]        # (B, 1, K, r+2)
            mixed = (codes_l[l].transpose(-1, -2) @ inner).reshape(batch, (w + 1) * (r + 2))
            h = torch.addmm(base, mixed, getattr(self, f"mlp_a{l}"))
            if l + 1 < n_layers:
                h = silu(h)
        return h


def build_graph(role: str, policy: GoalPolicy, *, crop_px=None, factor: int = 1) -> nn.Module:
    """The module for ``role`` (see :data:`GRAPH_IO`), in eval mode."""
    modules = {"encoder": lambda: EncoderGraph(policy, crop_px, factor), "proprio": lambda: ProprioGraph(policy),
               "hypernet": lambda: HypernetGraph(policy), "hypernet_goal": lambda: HypernetGoalGraph(policy),
               "policy": lambda: HypernetActionGraph(policy) if policy.uses_theta else GcbcPolicyGraph(policy)}
    return modules[role]().eval()
