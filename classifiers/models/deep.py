"""Torch window classifiers: the deep baselines (the shared machinery is in ``torch_base``).

Registered here:

* ``cnn1d``: three conv + BN + ReLU layers and global average pooling over raw windows; the
  BorealTC baseline (100 Hz IMU, acc + gyro by default).
* ``transformer``: per-time-step sensor vectors -> linear embedding + learned positions ->
  transformer encoder -> mean pool (paper 002's "Transformer" comparison).
* ``lstm``: an LSTM over the time steps, last hidden state -> linear.

Each has a multi-label twin (``cnn1d-ml``, ``transformer-ml``, ``lstm-ml``) with sigmoid outputs
and masked binary cross-entropy: ``multilabel`` is a class attribute of the base, so the target
type is fixed by the registered name rather than guessed from ``y``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import torch
from torch import nn

from classifiers.base import register
from classifiers.models.torch_base import (  # noqa: F401  (re-exported: the old home)
    LABEL_UPDATES,
    TorchWindowClassifier,
    masked_bce,
    torch_seeded,
    torch_threads,
    train_module,
)

IMU_CHANNELS: tuple[str, ...] = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")


# -- networks -----------------------------------------------------------------------------------
class _CNN1DNet(nn.Module):
    def __init__(self, n_ch: int, n_out: int, widths: Sequence[int], kernel: int, dropout: float):
        super().__init__()
        layers: list[nn.Module] = []
        c = n_ch
        for w in widths:
            layers += [nn.Conv1d(c, w, kernel, padding=kernel // 2), nn.BatchNorm1d(w), nn.ReLU()]
            c = w
        self.body = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Dropout(dropout), nn.Linear(c, n_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # x [B, T, C]
        return self.head(self.body(x.transpose(1, 2)).mean(dim=2))


class _TransformerNet(nn.Module):
    def __init__(self, n_ch: int, n_t: int, n_out: int, d_model: int, n_heads: int,
                 n_layers: int, dropout: float):
        super().__init__()
        self.embed = nn.Linear(n_ch, d_model)
        self.pos = nn.Parameter(torch.randn(1, n_t, d_model) * 0.02)
        layer = nn.TransformerEncoderLayer(d_model, n_heads, 2 * d_model, dropout,
                                           batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, n_layers, enable_nested_tensor=False)
        self.head = nn.Linear(d_model, n_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(self.embed(x) + self.pos).mean(dim=1))


class _LSTMNet(nn.Module):
    def __init__(self, n_ch: int, n_out: int, hidden: int, n_layers: int, dropout: float):
        super().__init__()
        self.lstm = nn.LSTM(n_ch, hidden, n_layers, batch_first=True,
                            dropout=dropout if n_layers > 1 else 0.0)
        self.head = nn.Linear(hidden, n_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        _, (h, _) = self.lstm(x)
        return self.head(h[-1])


# -- registered methods -------------------------------------------------------------------------
@register("cnn1d")
class CNN1DClassifier(TorchWindowClassifier):
    """Small 1-D CNN on standardised raw windows (conv-BN-ReLU x len(widths), GAP, linear);
    ``max_train_windows``: train on that many evenly spaced windows (None: all)."""

    default_channels = IMU_CHANNELS
    test_params: ClassVar[dict] = {"epochs": 2, "widths": (8, 8), "random_state": 0,
                                   "n_threads": 1}

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 input_channels: Sequence[str] | None = None,
                 motor_channels: Sequence[str] | None = None,
                 widths: Sequence[int] = (32, 64, 128), kernel_size: int = 5,
                 dropout: float = 0.2, epochs: int = 30, batch_size: int = 64, lr: float = 1e-3,
                 weight_decay: float = 1e-4, random_state: int | None = None,
                 n_threads: int | None = None, max_train_windows: int | None = None):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.input_channels = input_channels
        self.motor_channels = motor_channels
        self.max_train_windows = max_train_windows
        self.widths = widths
        self.kernel_size = kernel_size
        self.dropout = dropout
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.random_state = random_state
        self.n_threads = n_threads

    def _build_module(self, n_channels: int, n_samples: int, n_outputs: int) -> nn.Module:
        if not self.widths or self.kernel_size < 1:
            raise ValueError(f"need widths and kernel_size >= 1, got {self.widths}, "
                             f"{self.kernel_size}")
        return _CNN1DNet(n_channels, n_outputs, self.widths, self.kernel_size, self.dropout)


@register("transformer")
class TransformerClassifier(TorchWindowClassifier):
    """Transformer encoder over time steps (each step = the vector of all sensors);
    ``max_train_windows``: train on that many evenly spaced windows (None: all)."""

    test_params: ClassVar[dict] = {"epochs": 2, "d_model": 16, "n_heads": 2, "n_layers": 1,
                                   "random_state": 0, "n_threads": 1}

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 input_channels: Sequence[str] | None = None,
                 motor_channels: Sequence[str] | None = None, d_model: int = 64,
                 n_heads: int = 4, n_layers: int = 2, dropout: float = 0.1, epochs: int = 30,
                 batch_size: int = 64, lr: float = 1e-3, weight_decay: float = 1e-4,
                 random_state: int | None = None, n_threads: int | None = None,
                 max_train_windows: int | None = None):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.input_channels = input_channels
        self.motor_channels = motor_channels
        self.max_train_windows = max_train_windows
        self.d_model = d_model
        self.n_heads = n_heads
        self.n_layers = n_layers
        self.dropout = dropout
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.random_state = random_state
        self.n_threads = n_threads

    def _build_module(self, n_channels: int, n_samples: int, n_outputs: int) -> nn.Module:
        if self.d_model % self.n_heads:
            raise ValueError(f"d_model={self.d_model} must be divisible by n_heads={self.n_heads}")
        return _TransformerNet(n_channels, n_samples, n_outputs, self.d_model, self.n_heads,
                               self.n_layers, self.dropout)


@register("lstm")
class LSTMClassifier(TorchWindowClassifier):
    """LSTM over the time steps; the last layer's final hidden state feeds a linear output;
    ``max_train_windows``: train on that many evenly spaced windows (None: all)."""

    test_params: ClassVar[dict] = {"epochs": 2, "hidden": 8, "n_layers": 1, "random_state": 0,
                                   "n_threads": 1}

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 input_channels: Sequence[str] | None = None,
                 motor_channels: Sequence[str] | None = None, hidden: int = 64,
                 n_layers: int = 2, dropout: float = 0.1, epochs: int = 30,
                 batch_size: int = 64, lr: float = 1e-3, weight_decay: float = 1e-4,
                 random_state: int | None = None, n_threads: int | None = None,
                 max_train_windows: int | None = None):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.input_channels = input_channels
        self.motor_channels = motor_channels
        self.max_train_windows = max_train_windows
        self.hidden = hidden
        self.n_layers = n_layers
        self.dropout = dropout
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.random_state = random_state
        self.n_threads = n_threads

    def _build_module(self, n_channels: int, n_samples: int, n_outputs: int) -> nn.Module:
        return _LSTMNet(n_channels, n_outputs, self.hidden, self.n_layers, self.dropout)


@register("cnn1d-ml")
class CNN1DMultiLabel(CNN1DClassifier):
    """``cnn1d`` with one sigmoid output per label and masked BCE."""

    multilabel = True


@register("transformer-ml")
class TransformerMultiLabel(TransformerClassifier):
    """``transformer`` with one sigmoid output per label and masked BCE."""

    multilabel = True


@register("lstm-ml")
class LSTMMultiLabel(LSTMClassifier):
    """``lstm`` with one sigmoid output per label and masked BCE."""

    multilabel = True
