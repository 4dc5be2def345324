"""Image encoder (trained from scratch; swappable) and proprioception encoder."""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F


class SpatialSoftmax(nn.Module):
    """Expected (x, y) image coordinates in [-1, 1] of each feature map: (B, C, H, W) -> (B, 2C)."""

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        b, c, h, w = features.shape
        weights = F.softmax(features.flatten(2), dim=-1).view(b, c, h, w)
        ys = torch.linspace(-1.0, 1.0, h, device=features.device)
        xs = torch.linspace(-1.0, 1.0, w, device=features.device)
        x = (weights.sum(2) * xs).sum(-1)
        y = (weights.sum(3) * ys).sum(-1)
        return torch.cat([x, y], dim=-1)


class ConvEncoder(nn.Module):
    """RGB image (B, 3, S, S) float in [0, 1] -> latent (B, latent_dim).

    A small conv stack at half resolution, spatial-softmax keypoints (positions are what manipulation needs)
    plus pooled features, then a linear map and LayerNorm. Sized to train on 2 CPU cores; any module with the
    same signature (e.g. a ResNet-18) can replace it. ``keypoint_temperature``: None for a plain softmax over the
    feature maps, or the initial value of a learned gain on them (a sharper softmax puts each keypoint on one
    object instead of averaging over the whole image).
    """

    def __init__(self, latent_dim: int = 64, channels: int = 32, keypoints: int = 32,
                 keypoint_temperature: float | None = None):
        super().__init__()
        if keypoint_temperature is not None:
            self.log_keypoint_temperature = nn.Parameter(torch.tensor(math.log(keypoint_temperature)))
        self.net = nn.Sequential(
            nn.Conv2d(3, channels, 5, stride=2, padding=2), nn.SiLU(),
            nn.Conv2d(channels, channels, 3, padding=1), nn.SiLU(),
            nn.Conv2d(channels, keypoints, 3, padding=1),
        )
        self.keypoints = SpatialSoftmax()
        self.head = nn.Linear(3 * keypoints, latent_dim)
        self.norm = nn.LayerNorm(latent_dim)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        features = self.net(image)
        pooled = features.mean(dim=(2, 3))
        return self.norm(self.head(torch.cat([self.keypoints(self.keypoint_logits(features)), pooled], dim=-1)))

    def keypoint_logits(self, features: torch.Tensor) -> torch.Tensor:
        """(B, K, H, W) feature maps -> the logits of their spatial softmax (scaled by the learned gain, if any)."""
        gain = getattr(self, "log_keypoint_temperature", None)
        return features if gain is None else features * gain.exp()


def to_float_image(image_uint8: torch.Tensor) -> torch.Tensor:
    """(B, S, S, 3) uint8 -> (B, 3, S, S) float in [0, 1]."""
    return image_uint8.permute(0, 3, 1, 2).float().div_(255.0)


def photometric_jitter(image: torch.Tensor, brightness: float, pixel_noise_std: float,
                       generator: torch.Generator | None = None, *, contrast: float = 0.0,
                       white_balance: float = 0.0, blur_sigma_px: float = 0.0) -> torch.Tensor:
    """What a real camera does to a frame, for augmentation, in the order of ``hypergoal.perturbations.degrade``:
    (B, 3, S, S) in [0, 1] times a gain drawn per image from [1 - brightness, 1 + brightness]; the spread about
    each image's mean (over its pixels and channels) scaled by a factor drawn from [1 - contrast, 1 + contrast];
    a warm/cool shift w drawn from [-white_balance, white_balance] (red gain 1 + w, blue gain 1 - w); a Gaussian
    blur of a sigma drawn from [0, blur_sigma_px] [px at this resolution] (:func:`gaussian_blur`); Gaussian noise
    of ``pixel_noise_std`` [0-255 units] per pixel; clipped to [0, 1]. Every draw is per image. A degradation at
    0 draws nothing, so the random stream of the ones that are on is what it was without it; all at 0 returns
    ``image`` itself."""
    if brightness <= 0 and pixel_noise_std <= 0 and contrast <= 0 and white_balance <= 0 and blur_sigma_px <= 0:
        return image
    b = image.shape[0]
    gain = 1.0 + brightness * (2.0 * torch.rand(b, 1, 1, 1, generator=generator) - 1.0)
    out = image * gain
    if contrast > 0:
        factor = 1.0 + contrast * (2.0 * torch.rand(b, 1, 1, 1, generator=generator) - 1.0)
        mean = out.mean(dim=(1, 2, 3), keepdim=True)
        out = (out - mean) * factor + mean
    if white_balance > 0:
        shift = white_balance * (2.0 * torch.rand(b, generator=generator) - 1.0)
        out = out * torch.stack([1.0 + shift, torch.ones(b), 1.0 - shift], dim=1).view(b, 3, 1, 1)
    if blur_sigma_px > 0:
        out = gaussian_blur(out, blur_sigma_px * torch.rand(b, generator=generator), blur_sigma_px)
    if pixel_noise_std > 0:
        out = out + torch.randn(image.shape, generator=generator) * (pixel_noise_std / 255.0)
    return out.clamp(0.0, 1.0)


def gaussian_blur(image: torch.Tensor, sigma_px: torch.Tensor, max_sigma_px: float) -> torch.Tensor:
    """(B, C, H, W) blurred by a separable Gaussian of ``sigma_px`` (B,) [px], one sigma per image (0: unchanged),
    with replicated edges. Each image's kernel has 2 * ceil(3 * ``max_sigma_px``) + 1 taps (``max_sigma_px`` >=
    every sigma), normalised to sum 1 (a constant image stays); it is applied as one banded (out, in) matrix per
    image and axis, the replicated edge folded into its first and last columns, by batched matrix products."""
    b, _, h, w = image.shape
    radius = max(1, math.ceil(3.0 * max_sigma_px))
    taps = torch.arange(-radius, radius + 1)
    sigma = sigma_px.to(image).clamp_min(1e-3).view(b, 1)  # 1e-3 px: every tap but the centre's weighs 0
    kernel = torch.exp(-0.5 * (taps.to(image).view(1, -1) / sigma) ** 2)
    kernel = kernel / kernel.sum(dim=1, keepdim=True)  # (B, taps)

    def banded(n: int) -> torch.Tensor:  # (B, n out, n in): out[i] = sum_t kernel[t] in[clamp(i + t)]
        source = (torch.arange(n).view(n, 1) + taps.view(1, -1)).clamp(0, n - 1)  # (n, taps)
        matrix = torch.zeros(b, n, n, dtype=image.dtype, device=image.device)
        return matrix.scatter_add_(2, source.expand(b, n, -1).to(image.device),
                                   kernel.view(b, 1, -1).expand(b, n, -1))

    rows_blurred = image @ banded(w).transpose(1, 2).unsqueeze(1)  # along W
    return banded(h).unsqueeze(1) @ rows_blurred  # along H


def random_shift(image: torch.Tensor, pad_px: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Random-shift augmentation: pad by replicating edges, crop back at a random offset per sample."""
    if pad_px <= 0:
        return image
    b, _, h, w = image.shape
    padded = F.pad(image, (pad_px,) * 4, mode="replicate")
    dx = torch.randint(0, 2 * pad_px + 1, (b,), generator=generator)
    dy = torch.randint(0, 2 * pad_px + 1, (b,), generator=generator)
    rows = (dy.view(b, 1) + torch.arange(h).view(1, h))  # (B, H)
    cols = (dx.view(b, 1) + torch.arange(w).view(1, w))  # (B, W)
    idx_b = torch.arange(b).view(b, 1, 1)
    out = padded.permute(0, 2, 3, 1)[idx_b, rows.view(b, h, 1), cols.view(b, 1, w)]
    return out.permute(0, 3, 1, 2)


class ProprioEncoder(nn.Module):
    """Normalised proprioception (B, 8) -> (B, out_dim): one linear layer with SiLU."""

    def __init__(self, in_dim: int, out_dim: int = 16):
        super().__init__()
        self.linear = nn.Linear(in_dim, out_dim)

    def forward(self, proprio: torch.Tensor) -> torch.Tensor:
        return F.silu(self.linear(proprio))
