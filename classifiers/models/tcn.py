"""``tcn``: a compact temporal convolutional network over a window's spectrogram (or its raw
samples), IMU and optionally motor channels.

Why a TCN: it runs on a CPU in well under a millisecond per window, installs with torch alone
(Mamba's selective scan needs CUDA kernels), and dilated convolutions see the whole 1.7 s window
with few weights. Layout: the window becomes a sequence of frames - by default the log
magnitude spectra of Hann-windowed 0.32 s frames every 0.08 s of each IMU channel (mean removed:
blind to tilt and bias, as the BorealTC paper's spectrogram CNN), beside each frame's mean of
every motor channel (its load); with ``frontend="raw"`` the samples themselves - then a stem
convolution (stride ``stem_stride``), residual blocks of two dilated convolutions each, and
mean and max pooling over time into a linear output. The convolutions are non-causal: a window
is classified once it is complete. Trained with Adam and a cosine learning-rate decay.

Design (a choice made on results, not tuned on test folds): on an inner split of BorealTC's
run-held-out fold 0 training runs (seed 10000), the raw-sample TCN reached 65-70 % and the
spectrogram TCN 82-87 % (three seeds), so the spectrogram is the default. See
docs/results/2026-12-15-classifiers-borealtc.md.

Motor channels (``motor_channels``) are read on the IMU clock (zero-order held by
:mod:`classifiers.borealtc`), standardised like the IMU ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from classifiers.base import register
from classifiers.models.deep import IMU_CHANNELS
from classifiers.models.torch_base import TorchWindowClassifier

FRONTENDS = ("raw", "spectrogram")


def log_spectrogram(X: np.ndarray, frame: int, hop: int) -> np.ndarray:
    """Windows ``[n, T, C]`` -> log magnitude spectra of Hann-windowed, mean-removed frames
    ``[n, frames, C * (frame // 2 + 1)]`` (channel-major): the vibration content over time,
    blind to the sensor's tilt and bias, as the spectrogram CNN of the BorealTC paper."""
    n, T, C = X.shape
    if not 2 <= frame <= T or hop < 1:
        raise ValueError(f"need 2 <= frame <= {T} samples and hop >= 1, got {frame}, {hop}")
    starts = np.arange(0, T - frame + 1, hop)
    seg = X[:, starts[:, None] + np.arange(frame)[None], :]  # [n, F, frame, C]
    seg = seg - seg.mean(axis=2, keepdims=True)
    mag = np.abs(np.fft.rfft(seg * np.hanning(frame)[None, None, :, None], axis=2))
    return np.log1p(mag).transpose(0, 1, 3, 2).reshape(n, len(starts), -1)


def frame_means(X: np.ndarray, frame: int, hop: int) -> np.ndarray:
    """``[n, T, M] -> [n, frames, M]``: each frame's mean (the motor load over time)."""
    starts = np.arange(0, X.shape[1] - frame + 1, hop)
    return np.stack([X[:, s : s + frame].mean(axis=1) for s in starts], axis=1)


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
    """Compact dilated residual TCN on a window's spectrogram frames (acc + gyro by default).

    ``frontend``: ``"spectrogram"`` (frames of ``frame_s`` every ``frame_hop_s``) or ``"raw"``
    (samples; ``center`` removes each window's IMU means); ``max_train_windows``: train on that
    many evenly spaced windows (None: all); ``schedule``: ``"cosine"`` or ``"constant"``.
    """

    default_channels = IMU_CHANNELS
    test_params: ClassVar[dict] = {"epochs": 2, "widths": (8, 8), "dilations": (1, 2),
                                   "random_state": 0, "n_threads": 1}

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 input_channels: Sequence[str] | None = None,
                 motor_channels: Sequence[str] | None = None,
                 widths: Sequence[int] = (32, 32, 48), dilations: Sequence[int] = (1, 2, 4),
                 kernel_size: int = 3, stem_stride: int = 1, dropout: float = 0.1,
                 epochs: int = 20, batch_size: int = 64, lr: float = 2e-3,
                 weight_decay: float = 1e-4, random_state: int | None = None,
                 n_threads: int | None = None, max_train_windows: int | None = None,
                 frontend: str = "spectrogram", frame_s: float = 0.32, frame_hop_s: float = 0.08,
                 center: bool = True, schedule: str = "cosine"):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.input_channels = input_channels
        self.motor_channels = motor_channels
        self.max_train_windows = max_train_windows
        self.center = center
        self.frontend = frontend
        self.frame_s = frame_s
        self.frame_hop_s = frame_hop_s
        self.schedule = schedule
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

    def _torch_params(self) -> dict:
        return {**super()._torch_params(), "schedule": self.schedule}

    def _features(self, X: np.ndarray) -> np.ndarray:
        """Network input before standardisation: the raw window (with ``center``, its IMU
        channels minus their window mean: the mean holds the sensor's tilt and biases, which
        differ from run to run more than from terrain to terrain), or with
        ``frontend="spectrogram"`` the IMU channels' log spectra frame by frame and the motor
        channels' frame means. Motor channels always keep their level (the load)."""
        if self.frontend not in FRONTENDS:
            raise ValueError(f"frontend must be one of {FRONTENDS}, got {self.frontend!r}")
        imu = ~self.motor_mask()
        if self.frontend == "spectrogram":
            frame = int(round(self.frame_s * self.sample_rate_hz))
            hop = max(1, int(round(self.frame_hop_s * self.sample_rate_hz)))
            parts = [log_spectrogram(X[..., imu], frame, hop)]
            if not imu.all():
                parts.append(frame_means(X[..., ~imu], frame, hop))
            return np.concatenate(parts, axis=2)
        if not self.center:
            return X
        X = X.copy()
        X[..., imu] -= X[..., imu].mean(axis=1, keepdims=True)
        return X

    def _fit_normaliser(self, X: np.ndarray) -> None:
        super()._fit_normaliser(self._features(X))

    def _inputs(self, X: np.ndarray) -> list[torch.Tensor]:
        return super()._inputs(self._features(X))

    def _module_args(self) -> tuple[int, int, int]:
        return len(self.mean_), self.window_samples_, len(self.classes_)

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
