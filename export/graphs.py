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



def _code_readouts(hyper: HyPoGen) -> dict[str, torch.Tensor]:
    """What :class:`HypernetActionGraph` reads of ``hyper``, from its parameters (float64 products, stored float32).

    Per layer l (zero-padded to O = max out, I = max in) and update code c = [g, 1] (w + 1):
      ``readout`` (L, w+1, N): c -> [24 quadratic-form rows | d_bias @ U_j | U_j^T A' | B'^T V_j] where the
        forms c^T M c are, in order, the 10 Gram pairs of A (off-diagonal x2, / out*in), the update's mean mu,
        the bias update's mean square, the 10 Gram pairs of B, -mu and 1, so that the products of the two halves
        summed give var = |A B^T|^2 / n - mu^2 and the mean square times 1; A' = [A, (1^T A / n) su_j] and
        B' = [B, -(1^T B) sv_j] fold the mean's share into the probe update (coef * A'B'^T probes).
      ``state0`` (L, 1, 1, K*(p*p + p)): the probes U_j^T W0 V_j and U_j^T b0 of every block j;
      ``select`` (K, L, S, w): block k's rows of the probe encoder; ``centred_bias`` (L, w+1, O).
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
    forms = torch.cat([gram_a, mean, bias_square, gram_b, -mean, one], 1)                  # (L, 24, w+1, w+1)
    quad = forms.permute(0, 2, 1, 3).flatten(2)                                            # (L, w+1, 24 (w+1))
    u = s["u"].permute(1, 0, 2, 3)                                                         # (L, K, O, p)
    v = torch.stack([_pad(t.detach().double(), i_max, -2) for t in hyper.probe_in])       # (L, K, I, p)
    su, sv = u.sum(2), v.sum(2)                                                            # (L, K, p)
    bias_probe = torch.einsum("lvo,lkop->lvkp", centred, u).flatten(2)                     # (L, w+1, K p)
    ua = torch.cat([torch.einsum("lvor,lkop->lvkpr", dec_a, u),
                    torch.einsum("lvr,lkp->lvkpr", sum_a / n_weight.view(-1, 1, 1), su)], -1).flatten(2)
    vb = torch.cat([torch.einsum("lvir,lkip->lvkrp", dec_b, v),
                    -torch.einsum("lvr,lkp->lvkrp", sum_b, sv)], -2).flatten(2)
    readout = torch.cat([quad, bias_probe, ua, vb], -1)
    pp = p * p
    state0 = torch.cat([s["probe0"].flatten(1), torch.einsum("lbo,lkop->lbkp", s["bias0"], u).flatten(1)], -1)
    select = torch.zeros(k_blocks, n_layers, k_blocks * (pp + p), w, dtype=torch.float64)
    encode_w = hyper.encode_weight.detach().double()                                      # (K, L, pp + p, w)
    for k in range(k_blocks):
        select[k, :, k * pp:(k + 1) * pp] = encode_w[k, :, :pp]
        select[k, :, k_blocks * pp + k * p: k_blocks * pp + (k + 1) * p] = encode_w[k, :, pp:]
    return {"readout": readout.unsqueeze(1), "state0": state0.view(n_layers, 1, 1, -1), "select": select.unsqueeze(2),
            "centred_bias": centred.unsqueeze(1), "bias0": s["bias0"].unsqueeze(1)}


class HypernetActionGraph(nn.Module):
    """Full variant, hypernetwork and target MLP in one graph: (latents, embeddings) -> the normalised action
    chunk, with theta kept as the blocks' update codes (never built dense). Same function as
    ``policy.act``; the loop is laid out for few ONNX nodes at batch 1 (see docs/hypernetwork.md)."""

    def __init__(self, policy: GoalPolicy):
        super().__init__()
        hyper = policy.hyper
        if not isinstance(hyper, HyPoGen):
            raise TypeError("the action graph is the HyPoGen hypernetwork's")
        self.condition = policy.condition
        self.layout = hyper.layout
        k_blocks, w, r, p = hyper.n_blocks, hyper.width, hyper.rank, hyper.probe_rank
        self.sizes = (k_blocks, w, r, p)
        with torch.no_grad():
            t = _code_readouts(hyper)
            s = hyper.precompute()
            n_layers = len(hyper.layout.layers)
            steps = hyper.steps.detach()
            # prologue: cond -> [pre-activation of every block's pseudo-forward start | its output gradient's
            # share of the last layer's backward step], one product
            aw, ab = hyper.alpha_weight.detach(), hyper.alpha_bias.detach()               # (c, K, 2, w), (K, 2, w)
            grad_last = s["grad_w"][:, -1]                                               # (K, w, w)
            og_w = torch.einsum("ckw,kwv->ckv", aw[:, :, 1], grad_last)
            og_b = torch.einsum("kw,kwv->kv", ab[:, 1], grad_last)
            self.register_buffer("alpha_w", torch.cat([aw[:, :, 0].flatten(1), og_w.flatten(1)], 1))
            self.register_buffer("alpha_b", torch.cat([ab[:, 0].flatten(), og_b.flatten()]))
            self.register_buffer("readout", t["readout"].float())
            self.register_buffer("state0", t["state0"].float())
            self.register_buffer("select", t["select"][1:].float())                      # blocks 1..K-1
            self.register_buffer("encode_b", hyper.encode_bias.detach()[1:].view(k_blocks - 1, n_layers, 1, 1, w))
            e0 = F_silu(t["state0"] @ t["select"][0] + hyper.encode_bias.detach().double()[0].view(n_layers, 1, 1, w))
            self.register_buffer("code_terms0", (e0 @ s["code_w"][0].double().unsqueeze(1)
                                                 + s["code_b"][0].double().unsqueeze(1)).float())
            self.register_buffer("code_w", s["code_w"][1:].unsqueeze(2).contiguous())                # (K-1, L, w, 2w)
            self.register_buffer("code_b", s["code_b"][1:].unsqueeze(2).contiguous())   # (K-1, L, 1, 1, 2w)
            self.register_buffer("hidden_w", s["hidden_w"].contiguous())                # (K, L, w, 2w)
            self.register_buffer("grad_w", s["grad_w"].contiguous())                    # (K, L, w, w)
            # [var, mean square]: the sum of the first 11 products, the 12th
            combine = torch.zeros(12, 2)
            combine[:11, 0], combine[11, 1] = 1.0, 1.0
            self.register_buffer("combine", combine)
            self.register_buffer("steps", steps.view(k_blocks, 1, 1, 1, 1).expand(-1, -1, -1, -1, 2).contiguous())
            self.register_buffer("centred_bias", t["centred_bias"].float())
            self.register_buffer("bias0", t["bias0"].float())                             # (L, 1, 1, O)
            self.register_buffer("one", torch.ones(1, 1, 1, 1))
            # target MLP, per layer: x -> [x W0^T | x . dec_b as (w+1, r) | sum x], and dec_a as ((w+1) r, out)
            for l, (dec, spec) in enumerate(zip(hyper.decode, hyper.layout.layers, strict=True)):
                weight = torch.cat([dec.weight, dec.bias.unsqueeze(-1)], -1).detach()    # (D_l, w + 1)
                dec_a = weight[: spec.out_dim * r].view(spec.out_dim, r, w + 1)
                dec_b = weight[spec.out_dim * r: (spec.out_dim + spec.in_dim) * r].view(spec.in_dim, r, w + 1)
                x_w = torch.cat([hyper.template.weights[l].detach().T, dec_b.permute(0, 2, 1).flatten(1),
                                 torch.ones(spec.in_dim, 1)], 1)
                self.register_buffer(f"mlp_x{l}", x_w.contiguous())
                self.register_buffer(f"mlp_a{l}", dec_a.permute(2, 1, 0).reshape((w + 1) * r, spec.out_dim).contiguous())

    def forward(self, latent_prev, latent_current, latent_goal, proprio_embed_prev, proprio_embed):
        k_blocks, w, r, p = self.sizes
        n_layers = len(self.layout.layers)
        cond = self.condition(torch.cat([latent_current, latent_goal], -1))
        batch = cond.shape[0]
        alpha = (cond @ self.alpha_w + self.alpha_b).view(batch, 1, 2 * k_blocks * w)
        starts, out_grads = alpha.split(k_blocks * w, -1)
        starts = torch.nn.functional.silu(starts).split(w, -1)                            # K x (B, 1, w)
        out_grads = out_grads.split(w, -1)
        state = self.state0
        ones = self.one.expand(n_layers, batch, 1, 1)
        codes, scales, forms = [], [], []
        n_quad = 24 * (w + 1)
        n_bias = k_blocks * p
        n_ua = k_blocks * p * 2 * r
        for k in range(k_blocks):
            if k == 0:
                terms = self.code_terms0
            else:
                e = torch.nn.functional.silu(state @ self.select[k - 1] + self.encode_b[k - 1])
                terms = e @ self.code_w[k - 1] + self.code_b[k - 1]
            ct = terms.split(1, 0)                                                       # L x (1, B, 1, 2w)
            hidden, back = starts[k], []
            for l in range(n_layers - 1):
                t_l = hidden @ self.hidden_w[k, l] + ct[l]
                f_l, b_l = t_l.split(w, -1)
                hidden = torch.nn.functional.silu(f_l)
                back.append(b_l)
            back.append(hidden @ self.hidden_w[k, -1, :, w:] + ct[-1][..., w:])
            grads = [None] * n_layers
            grad = torch.nn.functional.silu(out_grads[k] + back[-1])
            grads[-1] = grad
            for l in reversed(range(n_layers - 1)):
                grad = grads[l] = torch.nn.functional.silu(grad @ self.grad_w[k, l] + back[l])
            code = torch.cat([torch.cat(grads, 0), ones], -1)                            # (L, B, 1, w+1)
            y = code @ (self.readout if k + 1 < k_blocks else self.readout[..., :n_quad])
            yq = y[..., :n_quad] if k + 1 < k_blocks else y
            q = yq.reshape(n_layers, batch, 24, w + 1) @ code.transpose(-1, -2)         # (L, B, 24, 1)
            prod = q.reshape(n_layers, batch, 1, 2, 12).prod(-2)                          # (L, B, 1, 12)
            scale = self.steps[k] / torch.sqrt((prod @ self.combine).clamp_min(0.0) + EPS)  # (L, B, 1, 2)
            coef, bias_scale = scale.split(1, -1)
            if k + 1 < k_blocks:
                _, d_bias, ua, vb = y.split([n_quad, n_bias, n_ua, n_ua], -1)
                pq = (ua.reshape(n_layers, batch, k_blocks, p, 2 * r) @ vb.reshape(n_layers, batch, k_blocks, 2 * r, p))
                state = state + torch.cat([coef * pq.reshape(n_layers, batch, 1, k_blocks * p * p),
                                           bias_scale * d_bias], -1)
            codes.append(code)
            scales.append(scale)
            forms.append(q)
        codes = torch.cat(codes, 2)                                                      # (L, B, K, w+1)
        scales = torch.cat(scales, 2)                                                    # (L, B, K, 2)
        mean = torch.cat(forms, -1)[:, :, 10:11]                                         # (L, B, 1, K)
        coefs, bias_scales = scales.split(1, -1)                                         # (L, B, K, 1)
        shift = mean @ coefs                                                             # (L, B, 1, 1)
        bias = self.bias0 + (bias_scales.transpose(-1, -2) @ codes) @ self.centred_bias  # (L, B, 1, O)
        h = torch.cat([latent_prev, latent_current, proprio_embed_prev, proprio_embed], -1).unsqueeze(1)
        codes_t = codes.transpose(-1, -2)
        for l, spec in enumerate(self.layout.layers):
            out = spec.out_dim
            base, xb, x_sum = (h @ getattr(self, f"mlp_x{l}")).split([out, (w + 1) * r, 1], -1)
            inner = (codes[l] @ xb.reshape(batch, w + 1, r)) * coefs[l]                  # (B, K, r)
            mixed = (codes_t[l] @ inner).reshape(batch, 1, (w + 1) * r)
            h = base + bias[l][..., :out] + mixed @ getattr(self, f"mlp_a{l}") - shift[l] * x_sum
            if l + 1 < n_layers:
                h = torch.nn.functional.silu(h)
        return h.reshape(batch, -1)




def build_graph(role: str, policy: GoalPolicy, *, crop_px=None, factor: int = 1) -> nn.Module:
    """The module for ``role`` (see :data:`GRAPH_IO`), in eval mode."""
    modules = {"encoder": lambda: EncoderGraph(policy, crop_px, factor), "proprio": lambda: ProprioGraph(policy),
               "hypernet": lambda: HypernetGraph(policy), "hypernet_goal": lambda: HypernetGoalGraph(policy),
               "policy": lambda: HypernetActionGraph(policy) if policy.uses_theta else GcbcPolicyGraph(policy)}
    return modules[role]().eval()
