"""MobileNet-like backbone with SSD heads (torch), written out without torchvision."""

from __future__ import annotations

import torch
from torch import nn

from perception.ssd.anchors import AnchorConfig


def _conv_bn(cin: int, cout: int, k: int, stride: int, groups: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, k, stride, k // 2, groups=groups, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU6(inplace=True),
    )


class DepthwiseSeparable(nn.Sequential):
    """MobileNet v1 block: 3×3 depthwise then 1×1 pointwise convolution, BN + ReLU6 each."""

    def __init__(self, cin: int, cout: int, stride: int) -> None:
        super().__init__(_conv_bn(cin, cin, 3, stride, groups=cin), _conv_bn(cin, cout, 1, 1))


class SSDNet(nn.Module):
    """Single-shot detector: 5-stage MobileNet-like backbone, heads at strides 8, 16, 32.

    The forward pass returns ``(logits, offsets)``: (N, A, 2) class logits (background,
    fruit) and (N, A, 4) SSD box offsets, in the anchor order of
    :func:`perception.ssd.anchors.make_anchors`.
    """

    mean: torch.Tensor
    std: torch.Tensor

    def __init__(self, cfg: AnchorConfig | None = None, width_mult: float = 1.0) -> None:
        super().__init__()
        self.cfg = cfg or AnchorConfig()
        self.width_mult = float(width_mult)

        def ch(c: int) -> int:
            return max(8, int(round(c * width_mult / 8)) * 8)

        c1, c2, c3, c4, c5 = ch(16), ch(32), ch(48), ch(96), ch(160)
        self.stage1 = nn.Sequential(_conv_bn(3, c1, 3, 2), DepthwiseSeparable(c1, c2, 2))  # /4
        self.stage2 = nn.Sequential(DepthwiseSeparable(c2, c3, 2), DepthwiseSeparable(c3, c3, 1))
        self.stage3 = nn.Sequential(DepthwiseSeparable(c3, c4, 2), DepthwiseSeparable(c4, c4, 1))
        self.stage4 = nn.Sequential(DepthwiseSeparable(c4, c5, 2), DepthwiseSeparable(c5, c5, 1))
        p = self.cfg.per_location
        self.heads = nn.ModuleList(
            [
                nn.Sequential(_conv_bn(c, c, 3, 1, groups=c), nn.Conv2d(c, p * 6, 1))
                for c in (c3, c4, c5)
            ]
        )
        self.register_buffer("mean", torch.tensor([0.45, 0.45, 0.45]).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor([0.25, 0.25, 0.25]).view(1, 3, 1, 1))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Run the network on (N, 3, H, W) RGB in [0, 1]."""
        x = (x - self.mean) / self.std
        f = self.stage1(x)
        f8 = self.stage2(f)
        f16 = self.stage3(f8)
        f32 = self.stage4(f16)
        logits, offsets = [], []
        for feat, head in zip((f8, f16, f32), self.heads, strict=True):
            o = head(feat).permute(0, 2, 3, 1)
            o = o.reshape(o.shape[0], -1, 6)
            logits.append(o[..., :2])
            offsets.append(o[..., 2:])
        return torch.cat(logits, 1), torch.cat(offsets, 1)


def ssd_loss(
    logits: torch.Tensor,
    offsets: torch.Tensor,
    labels: torch.Tensor,
    targets: torch.Tensor,
    neg_pos_ratio: int = 3,
) -> tuple[torch.Tensor, torch.Tensor]:
    """SSD multibox loss with hard negative mining.

    Args:
        logits: (N, A, 2) class logits.
        offsets: (N, A, 4) predicted offsets.
        labels: (N, A) int64: 1 positive, 0 negative, -1 ignored.
        targets: (N, A, 4) encoded ground-truth offsets.
        neg_pos_ratio: Negatives kept per positive (at least 16 per image).

    Returns:
        (classification loss, localisation loss), each normalised by the positive count.
    """
    pos = labels == 1
    n_pos = pos.sum(1, keepdim=True)
    ce = nn.functional.cross_entropy(
        logits.reshape(-1, 2), labels.clamp(min=0).reshape(-1), reduction="none"
    ).view_as(labels)
    neg_ce = ce.detach().clone()
    neg_ce[labels != 0] = -1.0
    order = neg_ce.argsort(1, descending=True).argsort(1)
    n_neg = torch.clamp(neg_pos_ratio * n_pos, min=16)
    neg = (order < n_neg) & (labels == 0)
    denom = n_pos.sum().clamp(min=1).float()
    cls = ce[pos | neg].sum() / denom
    loc = nn.functional.smooth_l1_loss(offsets[pos], targets[pos], reduction="sum") / denom
    return cls, loc
