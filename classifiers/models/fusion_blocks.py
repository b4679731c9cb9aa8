"""Network blocks of the paper-002 fusion model: time tunnels, heatmap backbones, the whole net.

The 18 per-sensor "tunnels" of the time branch are independent 1-D CNNs. They are implemented
as *grouped* convolutions (``groups = n_tunnels``), which is the same maths as 18 separate
modules (no weight is shared between groups, BatchNorm channels are per tunnel) but one kernel
call per layer instead of 18: it is what keeps single-window CPU inference in the millisecond
range.

``FusionNet.fast_forward`` is an eval-only path for the same maths (see ``EvalPlan``): BatchNorm
folded into the preceding layers, the tunnels, the MLPs and the heads as compiled kernels
(``fusion_kernels``) with no per-layer call overhead. Training uses the modules.
"""

from __future__ import annotations

from collections.abc import Sequence
from operator import attrgetter

import numpy as np
import torch
from torch import nn

from classifiers.models import fusion_kernels as fk
from classifiers.models.resnet import resnet18, resnet34

BRANCHES = ("time", "heatmap", "command")
BACKBONES = ("resnet18", "resnet34", "small")
_VERSION = attrgetter("_version")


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
        """The reference forward (training and eval); ``fast_forward`` is the eval shortcut."""
        feats = []
        if self.time is not None:
            feats.append(self.time(x))
        if self.heatmap is not None:
            feats.append(self.heatmap(x))
        if self.command is not None:
            feats.append(self.command(cmd))
        z = self.trunk(torch.cat(feats, dim=1))
        return torch.cat([head(z) for head in self.heads], dim=1)

    # -- eval-only fast path ---------------------------------------------------------------------
    _plan: EvalPlan | None = None

    def train(self, mode: bool = True) -> FusionNet:
        self._plan = None
        return super().train(mode)

    def _apply(self, *args, **kwargs):  # .to(), .float(), .cpu(), ... replace the tensors
        self._plan = None
        return super()._apply(*args, **kwargs)

    def __getstate__(self) -> dict:  # pickle / deepcopy: the plan is rebuilt on demand
        state = self.__dict__.copy()
        state.pop("_plan", None)
        return state

    def invalidate_plan(self) -> None:
        """Drop the cached ``EvalPlan`` (needed only after replacing a Parameter object)."""
        self._plan = None

    def eval_plan(self) -> EvalPlan:
        """The cached ``EvalPlan``, rebuilt first if a tensor it was built from changed."""
        plan = self._plan
        if plan is None or not plan.current():
            with torch.inference_mode():
                plan = self._plan = EvalPlan(self)
        return plan

    def fast_forward_numpy(self, x: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """``fast_forward`` on float32 arrays, without building tensors for the inputs and
        outputs; the same plan and maths."""
        return self.eval_plan().run(x, cmd)

    def fast_forward(self, x: torch.Tensor, cmd: torch.Tensor) -> torch.Tensor:
        """``forward`` in eval mode (running BatchNorm statistics, no dropout), whatever the
        module's mode, through a cached ``EvalPlan``; equal to it up to float32 rounding.
        Runs under ``torch.inference_mode`` (no autograd).

        The plan is rebuilt when a parameter or buffer changed in place (optimiser step,
        ``load_state_dict``), after ``train()``/``eval()`` and after ``.to()``."""
        if not torch.is_inference_mode_enabled():
            with torch.inference_mode():
                return self.fast_forward(x, cmd)
        plan = self._plan
        if plan is None or not plan.current():
            plan = self._plan = EvalPlan(self)
        return plan(x, cmd)


def _fold_bn(weight: torch.Tensor, bias: torch.Tensor | None,
             bn: nn.modules.batchnorm._BatchNorm) -> tuple[torch.Tensor, torch.Tensor]:
    """(weight, bias) of a layer followed by eval-mode ``bn``, as one layer (dim 0 = outputs)."""
    if bn.running_mean is None or bn.running_var is None:
        raise ValueError("cannot fold a BatchNorm without running statistics")
    scale = torch.rsqrt(bn.running_var + bn.eps)
    shift = -bn.running_mean * scale
    if bn.affine:
        scale, shift = scale * bn.weight, shift * bn.weight + bn.bias
    w = weight * scale.view(-1, *([1] * (weight.dim() - 1)))
    b = shift if bias is None else bias * scale + shift
    return w, b


def _conv_fold(block: nn.Sequential) -> tuple[torch.Tensor, torch.Tensor]:
    """Folded (weight [groups * out, in, k], bias) of a ``_conv_bn_relu`` block."""
    conv, bn = block[0], block[1]
    return _fold_bn(conv.weight, conv.bias, bn)


def _np(t: torch.Tensor) -> np.ndarray:
    return np.ascontiguousarray(t.detach().cpu().numpy(), dtype=np.float32)


class EvalPlan:
    """``FusionNet``'s eval forward as compiled kernels (fusion_kernels.py), same maths.

    Built from the net's current weights: every BatchNorm folded into the layer before it
    (running statistics: eval mode), weights re-laid as the kernels read them (taps and inputs
    before outputs), the trunk's time columns permuted to the kernels' (tunnel, time, channel)
    feature order, the label heads stacked. Dropout is the identity. The time tunnels, the
    command MLP, the trunk, the heads and the ``SmallHeatmapNet``'s folded convolutions run as
    numba kernels window by window (a resize, if asked for, stays torch's); a ResNet heatmap
    backbone runs its own eval forward. Only the summation order differs
    from the modules (float32 rounding).
    """

    def __init__(self, net: FusionNet):
        # what the plan is built from; num_batches_tracked does not enter the eval maths
        self._tensors = [*net.parameters(), *(b for n, b in net.named_buffers()
                                              if not n.endswith("num_batches_tracked"))]
        self._version = sum(map(_VERSION, self._tensors))
        with torch.no_grad():
            self._build(net)

    def current(self) -> bool:
        """True while no tensor the plan was built from changed in place (version counters
        only grow, so an unchanged sum means unchanged tensors)."""
        return sum(map(_VERSION, self._tensors)) == self._version

    def _build(self, net: FusionNet) -> None:
        trunk_lin, trunk_bn = net.trunk[0], net.trunk[1]
        w_trunk, b_trunk = _fold_bn(trunk_lin.weight, trunk_lin.bias, trunk_bn)
        parts: list[torch.Tensor] = []  # trunk weight columns, per branch, in plan order
        col = 0
        self.time: tuple | None = None
        self.adjust: tuple | None = None
        if net.time is not None:
            tt = net.time
            g, w = tt.n, tt.w
            ws, bs = _conv_fold(tt.stem)  # [g 2w, 1, 3]
            ws = ws.view(g, 2 * w, 3).permute(0, 2, 1)  # [g, tap, out]
            # 1x1 convs: [g w, 2w, 1] -> [g, in, out]
            (w3a, b3a), (w5a, b5a), (w1, b1), (wpp, bpp) = (
                _conv_fold(m) for m in (tt.b3[0], tt.b5[0], tt.b1, tt.bp[1]))
            (w3, b3), (w5, b5) = _conv_fold(tt.b3[1]), _conv_fold(tt.b5[1])
            w3 = w3.view(g, w, w, 3).permute(0, 3, 2, 1)  # [g, tap, in, out]
            w5 = w5.view(g, w, w, 5).permute(0, 3, 2, 1)
            wr, br = _conv_fold(tt.reduce)  # inputs in module order [b1, b3, b5, bp]
            wr = wr.view(g, 4 * w, 4 * w, 3).permute(0, 3, 2, 1)  # [g, tap, in, out]
            # the kernel's products (fusion_kernels.time_tunnels): a = [h, maxpool h] @ wa;
            # q = [k3 taps of a[:, :w], k5 taps of a[:, w:2w]] @ wq; reduce on per-tap [q, b1, bp]
            wa = torch.zeros(g, 4 * w, 4 * w)
            wa[:, :2 * w, :3 * w] = torch.cat(
                [m.view(g, w, 2 * w).transpose(1, 2) for m in (w3a, w5a, w1)], 2)
            wa[:, 2 * w:, 3 * w:] = wpp.view(g, w, 2 * w).transpose(1, 2)
            ba = torch.cat([m.view(g, w) for m in (b3a, b5a, b1, bpp)], 1)
            wq = torch.zeros(g, 8 * w, 2 * w)
            wq[:, :3 * w, :w] = w3.reshape(g, 3 * w, w)
            wq[:, 3 * w:, w:] = w5.reshape(g, 5 * w, w)
            wrr = torch.cat([wr[:, :, w:3 * w], wr[:, :, :w], wr[:, :, 3 * w:]], 2)
            self.time = tuple(_np(t) for t in (
                ws, bs.view(g, 2 * w), wa, ba, wq, torch.cat([b3.view(g, w), b5.view(g, w)], 1),
                wrr.reshape(g, 12 * w, 4 * w), br.view(g, 4 * w)))
            t_out, n_feat = tt.flat // (4 * w), tt.out_features
            self.n_tunnel_feat = g * tt.flat
            wt = w_trunk[:, col:col + n_feat]
            if tt.adjust is not None:
                # module features per tunnel: channel-major [4w, t]; plan: time-major [t, 4w]
                wa = tt.adjust.weight.view(g, -1, 4 * w, t_out)  # [g, out, c, t]
                self.adjust = (_np(wa.permute(0, 3, 2, 1).reshape(g, tt.flat, -1)),
                               _np(tt.adjust.bias.view(g, -1)), g, tt.flat)
                parts.append(wt)
            else:
                parts.append(wt.reshape(-1, g, 4 * w, t_out).transpose(2, 3).reshape(
                    -1, n_feat))
            col += n_feat
        self.heat_net: nn.Module | None = None
        # (conv weights, biases, strides) per layer of a SmallHeatmapNet
        self.heat_small: tuple[tuple, tuple, np.ndarray] | None = None
        self.heat_size = None
        self.heat_col = col
        if net.heatmap is not None:
            hb = net.heatmap
            self.heat_size = hb.size
            if isinstance(hb.net, SmallHeatmapNet):
                body = list(hb.net.body)
                ws, bs, strides = [], [], []
                for i in range(0, len(body) - 2, 3):
                    conv = body[i]
                    wc, bc = _fold_bn(conv.weight, conv.bias, body[i + 1])
                    ws.append(_np(wc.permute(2, 3, 1, 0).reshape(-1, wc.shape[0])))  # [9 in, out]
                    bs.append(_np(bc))
                    strides.append(int(conv.stride[0]))
                self.heat_small = (tuple(ws), tuple(bs), np.array(strides, np.int64))
            else:
                self.heat_net = hb.net
            parts.append(w_trunk[:, col:col + hb.out_features])
            col += hb.out_features
        self.command: tuple | None = None
        self.cmd_col = col
        if net.command is not None:
            c = net.command
            self.command = (_np(c[0].weight.t()), _np(c[0].bias), _np(c[2].weight.t()),
                            _np(c[2].bias))
            parts.append(w_trunk[:, col:])
            col += c[2].out_features
        self.n_in = col
        self.wt_trunk = _np(torch.cat(parts, 1).t())  # [n_in, hidden]
        self.b_trunk = _np(b_trunk)
        heads = list(net.heads)
        self.wt_h1 = _np(torch.cat([h[0].weight for h in heads], 0).t())  # [hidden, n lh]
        self.b_h1 = _np(torch.cat([h[0].bias for h in heads], 0))
        self.w_h2 = _np(torch.cat([h[2].weight for h in heads], 0))  # [n, lh]
        self.b_h2 = _np(torch.cat([h[2].bias for h in heads], 0))

    @property
    def uses_torch(self) -> bool:
        """Whether ``run`` calls torch (a ResNet heatmap backbone or a resize)."""
        return self.heat_net is not None or (self.heat_small is not None and
                                             self.heat_size is not None)

    def __call__(self, x: torch.Tensor, cmd: torch.Tensor) -> torch.Tensor:
        """Logits ``[B, labels]`` of ``x [B, T, sensors]`` and ``cmd [B, n_cmd]``."""
        return torch.from_numpy(self.run(x.detach().numpy(), cmd.detach().numpy()))

    def run(self, x: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """``__call__`` on arrays: logits ``[B, labels]`` (float32)."""
        xn = np.ascontiguousarray(x, dtype=np.float32)
        n_b = xn.shape[0]
        z = np.empty((n_b, self.n_in), np.float32)
        if self.time is not None:
            if self.adjust is None:
                fk.time_tunnels(xn, *self.time, z, 0)
            else:
                wa, ba, g, flat = self.adjust
                tmp = np.empty((n_b, self.n_tunnel_feat), np.float32)
                fk.time_tunnels(xn, *self.time, tmp, 0)
                fk.grouped_linear(tmp.reshape(n_b, g, flat), wa, ba, z, 0)
        if self.heat_small is not None and self.heat_size is None:  # native image: no torch
            fk.small_heatmap(xn, *self.heat_small, z, self.heat_col)
        elif self.heat_net is not None or self.heat_small is not None:
            # as HeatmapBranch
            img = torch.from_numpy(xn).clamp(0.0, 1.0).transpose(1, 2).unsqueeze(1)
            if self.heat_size is not None:
                img = nn.functional.interpolate(img, size=self.heat_size, mode="bilinear",
                                                align_corners=False)
            if self.heat_small is None:
                with torch.inference_mode():  # a torch backbone: no autograd graph
                    z[:, self.heat_col:self.cmd_col] = self.heat_net(img).numpy()
            else:  # channel-last [B, H, W, 1] for the kernels
                fk.small_heatmap_image(np.ascontiguousarray(img.numpy().transpose(0, 2, 3, 1)),
                                       *self.heat_small, z, self.heat_col)
        if self.command is not None:
            return fk.command_trunk_heads(z, np.ascontiguousarray(cmd, dtype=np.float32),
                                          *self.command, self.cmd_col, self.wt_trunk,
                                          self.b_trunk, self.wt_h1, self.b_h1, self.w_h2,
                                          self.b_h2)
        return fk.trunk_heads(z, self.wt_trunk, self.b_trunk, self.wt_h1, self.b_h1, self.w_h2,
                              self.b_h2)
