"""``tcn``: a compact temporal convolutional network over raw windows (IMU, optionally motor).

Why a TCN: it runs on a CPU in well under a millisecond per window, installs with torch alone
(Mamba's selective scan needs CUDA kernels), and dilated convolutions see the whole 1.7 s window
with few weights. Layout: a strided stem convolution (halves the rate), residual blocks of two
dilated convolutions each (dilations 1, 2, 4, 8 by default: the receptive field covers the
window), then mean and max pooling over time into a linear output. The convolutions are
non-causal: a window is classified once it is complete, so the future inside it is known.

Motor channels (``motor_channels``) enter as extra input channels on the IMU clock (zero-order
held, see :mod:`classifiers.borealtc`), standardised like the IMU ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import torch
from torch import nn

from classifiers.base import register
from classifiers.models.deep import IMU_CHANNELS
from classifiers.models.torch_base import TorchWindowClassifier


class _Block(nn.Module):
    """Two dilated conv-BN-ReLU layers with a residual connection (1x1 conv if widths differ)."""

    def __init__(self, c_in: int, c_out: int, kernel: int, dilation: int, dropout: float):
        super().__init__()
        pad = dilation * (kernel - 1) // 2
        self.body = nn.Sequential(
            nn.Conv1d(c_in, c_out, kernel, padding=pad, dilation=dilation, bias=False),
            nn.BatchNorm1d(c_out), nn.ReLU(), nn.Dropout(dropout),
            nn.Conv1d(c_out, c_out, kernel, padding=pad, dilation=dilation, bias=False),
            nn.BatchNorm1d(c_out),
        )
        self.skip = nn.Identity() if c_in == c_out else nn.Conv1d(c_in, c_out, 1, bias=False)
        self.act = nn.ReLU()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.body(x) + self.skip(x))


class TCNNet(nn.Module):
    """Stem (stride ``stem_stride``) -> one ``_Block`` per (width, dilation) -> mean+max pool."""

    def __init__(self, n_ch: int, n_out: int, widths: Sequence[int], dilations: Sequence[int],
                 kernel: int, stem_stride: int, dropout: float):
        super().__init__()
        w0 = widths[0]
        self.stem = nn.Sequential(
            nn.Conv1d(n_ch, w0, kernel, stride=stem_stride, padding=kernel // 2, bias=False),
            nn.BatchNorm1d(w0), nn.ReLU())
        blocks, c = [], w0
        for w, d in zip(widths, dilations, strict=True):
            blocks.append(_Block(c, w, kernel, d, dropout))
            c = w
        self.blocks = nn.Sequential(*blocks)
        self.head = nn.Sequential(nn.Dropout(dropout), nn.Linear(2 * c, n_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # x [B, T, C]
        h = self.blocks(self.stem(x.transpose(1, 2)))
        return self.head(torch.cat([h.mean(dim=2), h.amax(dim=2)], dim=1))


@register("tcn")
class TCNClassifier(TorchWindowClassifier):
    """Compact dilated residual TCN on standardised raw windows (acc + gyro by default);
    ``max_train_windows``: train on that many evenly spaced windows (None: all)."""

    default_channels = IMU_CHANNELS
    test_params: ClassVar[dict] = {"epochs": 2, "widths": (8, 8), "dilations": (1, 2),
                                   "random_state": 0, "n_threads": 1}

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 input_channels: Sequence[str] | None = None,
                 motor_channels: Sequence[str] | None = None,
                 widths: Sequence[int] = (32, 32, 48, 48), dilations: Sequence[int] = (1, 2, 4, 8),
                 kernel_size: int = 5, stem_stride: int = 2, dropout: float = 0.1,
                 epochs: int = 20, batch_size: int = 64, lr: float = 2e-3,
                 weight_decay: float = 1e-4, random_state: int | None = None,
                 n_threads: int | None = None, max_train_windows: int | None = None):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.input_channels = input_channels
        self.motor_channels = motor_channels
        self.max_train_windows = max_train_windows
        self.widths = widths
        self.dilations = dilations
        self.kernel_size = kernel_size
        self.stem_stride = stem_stride
        self.dropout = dropout
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.random_state = random_state
        self.n_threads = n_threads

    def _build_module(self, n_channels: int, n_samples: int, n_outputs: int) -> nn.Module:
        widths, dilations = list(self.widths), list(self.dilations)
        if not widths or len(widths) != len(dilations) or min(widths) < 1 or min(dilations) < 1:
            raise ValueError(f"widths and dilations must be equally long lists of integers >= 1, "
                             f"got {self.widths!r} and {self.dilations!r}")
        if self.kernel_size < 1 or self.kernel_size % 2 == 0 or self.stem_stride < 1:
            raise ValueError(f"kernel_size must be odd and >= 1, stem_stride >= 1; got "
                             f"{self.kernel_size!r}, {self.stem_stride!r}")
        return TCNNet(n_channels, n_outputs, widths, dilations, int(self.kernel_size),
                      int(self.stem_stride), float(self.dropout))
