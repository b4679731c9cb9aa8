"""Network blocks of the paper-002 fusion model: time tunnels, heatmap backbones, the whole net.

The 18 per-sensor "tunnels" of the time branch are independent 1-D CNNs. They are implemented
as *grouped* convolutions (``groups = n_tunnels``), which is the same maths as 18 separate
modules (no weight is shared between groups, BatchNorm channels are per tunnel) but one kernel
call per layer instead of 18: it is what keeps single-window CPU inference in the millisecond
range.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from classifiers.models.resnet import resnet18, resnet34

BRANCHES = ("time", "heatmap", "command")
BACKBONES = ("resnet18", "resnet34", "small")


def _conv_bn_relu(cin: int, cout: int, k: int, stride: int = 1, groups: int = 1) -> nn.Sequential:
    """Conv -> BN -> ReLU: the paper puts BN + ReLU after every convolution."""
    return nn.Sequential(
        nn.Conv1d(cin, cout, k, stride=stride, padding=k // 2, groups=groups, bias=False),
        nn.BatchNorm1d(cout), nn.ReLU(inplace=True),
    )


class TimeTunnels(nn.Module):
    """``n`` parallel inception-like 1-D CNN tunnels, one per sensor signal (paper Fig. 4).

    Per tunnel, input ``[1, T]``:
    stem conv k3 s2 (2w ch) -> inception block with four branches of ``w`` channels each
    (1x1 | 1x1 -> k3 | 1x1 -> k5 | maxpool k3 -> 1x1) -> conv k3 s2 (4w ch) -> flatten.
    With T = 25 and w = 8 this is 4w x 7 = 224 features per tunnel, the paper's size, without
    any adapter; otherwise a per-tunnel linear layer maps the flattened map to
    ``out_features`` ("a linear layer is added for dimensional adjustment").
    """

    def __init__(self, n_tunnels: int, n_samples: int, width: int = 8, out_features: int = 224):
        super().__init__()
        if width < 1 or out_features < 1 or n_tunnels < 1:
            raise ValueError(f"need n_tunnels, width, out_features >= 1, got "
                             f"{n_tunnels}, {width}, {out_features}")
        g, w = n_tunnels, width
        self.n, self.w = g, w
        self.stem = _conv_bn_relu(g, g * 2 * w, 3, stride=2, groups=g)
        self.b1 = _conv_bn_relu(g * 2 * w, g * w, 1, groups=g)
        self.b3 = nn.Sequential(_conv_bn_relu(g * 2 * w, g * w, 1, groups=g),
                                _conv_bn_relu(g * w, g * w, 3, groups=g))
        self.b5 = nn.Sequential(_conv_bn_relu(g * 2 * w, g * w, 1, groups=g),
                                _conv_bn_relu(g * w, g * w, 5, groups=g))
        self.bp = nn.Sequential(nn.MaxPool1d(3, stride=1, padding=1),
                                _conv_bn_relu(g * 2 * w, g * w, 1, groups=g))
        self.reduce = _conv_bn_relu(g * 4 * w, g * 4 * w, 3, stride=2, groups=g)
        t_out = ((n_samples + 1) // 2 + 1) // 2  # two stride-2, k3, pad-1 convolutions
        self.flat = 4 * w * t_out
        self.adjust: nn.Module | None = None
        if self.flat != out_features:
            self.adjust = nn.Conv1d(g * self.flat, g * out_features, 1, groups=g)
        self.out_features = g * out_features

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x`` [B, T, n] -> [B, n * out_features], tunnel-major (tunnel 0's features first)."""
        b = x.shape[0]
        h = self.stem(x.transpose(1, 2))
        parts = [br(h).view(b, self.n, self.w, -1) for br in (self.b1, self.b3, self.b5, self.bp)]
        h = torch.cat(parts, dim=2).view(b, self.n * 4 * self.w, -1)
        h = self.reduce(h).reshape(b, self.n * self.flat)
        if self.adjust is not None:
            h = self.adjust(h.unsqueeze(-1)).squeeze(-1)
        return h


class SmallHeatmapNet(nn.Module):
    """Light 2-D CNN for the native heatmap: 3 conv-BN-ReLU (16, 32, 64 ch, the last two
    stride 2) + global average pooling; ~23k parameters instead of ResNet-18's 11.2M."""

    def __init__(self, in_channels: int = 1, widths: Sequence[int] = (16, 32, 64)):
        super().__init__()
        layers: list[nn.Module] = []
        c = in_channels
        for i, wd in enumerate(widths):
            layers += [nn.Conv2d(c, wd, 3, stride=1 if i == 0 else 2, padding=1, bias=False),
                       nn.BatchNorm2d(wd), nn.ReLU(inplace=True)]
            c = wd
        self.body = nn.Sequential(*layers, nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.out_features = c

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class HeatmapBranch(nn.Module):
    """Clip the normalised window to [0, 1] (an image's colour scale), lay it out as a 1-channel
    ``[sensors x time]`` image, optionally resize, and extract features with the backbone."""

    def __init__(self, backbone: str = "resnet18", size: tuple[int, int] | None = None):
        super().__init__()
        if backbone not in BACKBONES:
            raise ValueError(f"heatmap_backbone must be one of {BACKBONES}, got {backbone!r}")
        self.size = None if size is None else (int(size[0]), int(size[1]))
        stem = "cifar" if size is None else "imagenet"
        if backbone == "resnet18":
            self.net: nn.Module = resnet18(1, stem=stem)
        elif backbone == "resnet34":
            self.net = resnet34(1, stem=stem)
        else:
            self.net = SmallHeatmapNet(1)
        self.out_features = self.net.out_features

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        img = x.clamp(0.0, 1.0).transpose(1, 2).unsqueeze(1)  # [B, 1, sensors, time]
        if self.size is not None:
            img = nn.functional.interpolate(img, size=self.size, mode="bilinear",
                                            align_corners=False)
        return self.net(img)


class FusionNet(nn.Module):
    """Time + heatmap + command branches -> shared FC -> one sigmoid head per label (logits out).

    ``forward(x, cmd)``: ``x`` [B, T, sensors] min-max normalised, ``cmd`` [B, n_cmd] the
    normalised mean command of each window (ignored unless the command branch is on).
    """

    def __init__(self, n_sensors: int, n_samples: int, n_labels: int, n_cmd: int,
                 branches: Sequence[str] = BRANCHES, *, backbone: str = "resnet18",
                 heatmap_size: tuple[int, int] | None = None, tunnel_width: int = 8,
                 tunnel_features: int = 224, command_hidden: int = 32, head_hidden: int = 256,
                 label_hidden: int = 64, dropout: float = 0.1):
        super().__init__()
        self.branches = tuple(branches)
        self.time = (TimeTunnels(n_sensors, n_samples, tunnel_width, tunnel_features)
                     if "time" in branches else None)
        self.heatmap = HeatmapBranch(backbone, heatmap_size) if "heatmap" in branches else None
        self.command = (nn.Sequential(nn.Linear(n_cmd, command_hidden), nn.ReLU(inplace=True),
                                      nn.Linear(command_hidden, command_hidden),
                                      nn.ReLU(inplace=True))
                        if "command" in branches else None)
        n_in = sum(m.out_features for m in (self.time, self.heatmap) if m is not None)
        n_in += command_hidden if self.command is not None else 0
        self.trunk = nn.Sequential(nn.Linear(n_in, head_hidden), nn.BatchNorm1d(head_hidden),
                                   nn.ReLU(inplace=True), nn.Dropout(dropout))
        self.heads = nn.ModuleList(
            nn.Sequential(nn.Linear(head_hidden, label_hidden), nn.ReLU(inplace=True),
                          nn.Linear(label_hidden, 1))
            for _ in range(n_labels)
        )

    def forward(self, x: torch.Tensor, cmd: torch.Tensor) -> torch.Tensor:
        feats = []
        if self.time is not None:
            feats.append(self.time(x))
        if self.heatmap is not None:
            feats.append(self.heatmap(x))
        if self.command is not None:
            feats.append(self.command(cmd))
        z = self.trunk(torch.cat(feats, dim=1))
        return torch.cat([head(z) for head in self.heads], dim=1)
