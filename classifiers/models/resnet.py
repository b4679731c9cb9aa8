"""ResNet-18/34 feature extractors (He et al. 2016), written here because torchvision is unusable.

The body (stages of basic residual blocks, 64-128-256-512 channels) follows torchvision's
``resnet18``/``resnet34`` layer for layer, so parameter counts match (resnet18 without the
classifier: 11,176,512 for 3 input channels; 11,170,240 for 1). Two stems:

* ``"imagenet"``: 7x7 stride-2 conv + 3x3 stride-2 max-pool, for large images (e.g. the paper's
  heatmap resized to 224 x 224): the feature map shrinks 32x overall.
* ``"cifar"``: one 3x3 stride-1 conv and no pool, for tiny images such as the native 18 x 25
  heatmap: the ImageNet stem would shrink it to 5 x 7 before the first block and to 1 x 1 at the
  end, throwing away most of the time axis.

``forward`` returns the globally average-pooled feature vector (``out_features`` = 512).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

__all__ = ["BasicBlock", "ResNet", "resnet18", "resnet34", "count_parameters"]

STEMS = ("imagenet", "cifar")


class BasicBlock(nn.Module):
    """Two 3x3 conv + BN layers with an identity (or 1x1 projection) shortcut."""

    expansion = 1

    def __init__(self, in_ch: int, out_ch: int, stride: int = 1):
        super().__init__()
        self.conv1 = nn.Conv2d(in_ch, out_ch, 3, stride=stride, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(out_ch)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(out_ch, out_ch, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(out_ch)
        self.downsample: nn.Module | None = None
        if stride != 1 or in_ch != out_ch:
            self.downsample = nn.Sequential(
                nn.Conv2d(in_ch, out_ch, 1, stride=stride, bias=False), nn.BatchNorm2d(out_ch)
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + identity)


class ResNet(nn.Module):
    """ResNet body with basic blocks; ``layers`` = blocks per stage ((2,2,2,2) is ResNet-18)."""

    def __init__(
        self,
        layers: Sequence[int],
        in_channels: int = 1,
        stem: str = "imagenet",
        widths: Sequence[int] = (64, 128, 256, 512),
    ):
        super().__init__()
        if stem not in STEMS:
            raise ValueError(f"stem must be one of {STEMS}, got {stem!r}")
        if len(layers) != len(widths) or any(n < 1 for n in layers):
            raise ValueError(f"layers {tuple(layers)} must give >= 1 block for each of {widths}")
        w0 = widths[0]
        if stem == "imagenet":
            self.stem = nn.Sequential(
                nn.Conv2d(in_channels, w0, 7, stride=2, padding=3, bias=False),
                nn.BatchNorm2d(w0), nn.ReLU(inplace=True), nn.MaxPool2d(3, stride=2, padding=1),
            )
        else:
            self.stem = nn.Sequential(
                nn.Conv2d(in_channels, w0, 3, stride=1, padding=1, bias=False),
                nn.BatchNorm2d(w0), nn.ReLU(inplace=True),
            )
        stages = []
        in_ch = w0
        for i, (n_blocks, width) in enumerate(zip(layers, widths, strict=True)):
            stride = 1 if i == 0 else 2
            blocks = [BasicBlock(in_ch, width, stride)]
            blocks += [BasicBlock(width, width) for _ in range(n_blocks - 1)]
            stages.append(nn.Sequential(*blocks))
            in_ch = width
        self.stages = nn.Sequential(*stages)
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.out_features = in_ch
        for m in self.modules():  # torchvision's initialisation
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
            elif isinstance(m, nn.BatchNorm2d):
                nn.init.ones_(m.weight)
                nn.init.zeros_(m.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x`` [batch, in_channels, H, W] -> features [batch, out_features]."""
        return torch.flatten(self.pool(self.stages(self.stem(x))), 1)


def resnet18(in_channels: int = 1, stem: str = "imagenet") -> ResNet:
    return ResNet((2, 2, 2, 2), in_channels=in_channels, stem=stem)


def resnet34(in_channels: int = 1, stem: str = "imagenet") -> ResNet:
    return ResNet((3, 4, 6, 3), in_channels=in_channels, stem=stem)


def count_parameters(module: nn.Module, trainable_only: bool = True) -> int:
    """Number of (trainable) parameters of ``module``."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad or not trainable_only)
