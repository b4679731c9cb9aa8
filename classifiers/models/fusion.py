"""``fusion2025``: the multi-label terrain-characteristic fusion network of paper 002.

Labels (roughness, slippage, softness, slope), NaN = masked. Per window: 18 proprioceptive
channels (IMU acc + gyro, four feet's body-relative velocity, FL FR RL RR), min-max normalised
with training-set bounds, feed a time branch (18 inception-like 1-D CNN tunnels, 224 features
each) and a heatmap branch (the 18 x 25 image into a ResNet-18); the window's mean 6-D velocity
command feeds a small MLP. A shared FC layer and one sigmoid head per label follow; training is
binary cross-entropy, by default one forward/backward/Adam step per label per batch. See
docs/classifiers.md for the mapping to the paper and the deviations.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from classifiers.base import LABEL_NAMES, register, require
from classifiers.features.heatmap import MinMaxBounds, fit_minmax
from classifiers.models import fusion_kernels as fk
from classifiers.models.fusion_blocks import BACKBONES, BRANCHES, FusionNet
from classifiers.models.torch_base import LABEL_UPDATES, TorchWindowClassifier, torch_threads

IMU = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")
FEET = ("FL", "FR", "RL", "RR")
FUSION_CHANNELS: tuple[str, ...] = IMU + tuple(
    f"foot_vel_{f}_{a}" for f in FEET for a in "xyz"
)
COMMAND_CHANNELS: tuple[str, ...] = ("cmd_vx", "cmd_vy", "cmd_vz", "cmd_wx", "cmd_wy", "cmd_wz")

__all__ = ["Fusion2025", "FUSION_CHANNELS", "COMMAND_CHANNELS", "masked_label_accuracy"]


def _sigmoid(logits: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-logits.astype(np.float64)))


def masked_label_accuracy(
    y_true: np.ndarray, proba: np.ndarray, threshold: float = 0.5,
    label_names: Sequence[str] = LABEL_NAMES,
) -> dict:
    """Label accuracy over unmasked (finite) entries of ``y_true`` [n, labels].

    Returns ``{"mean": accuracy over all unmasked entries, "per_label": {name: accuracy or NaN
    when that label is always masked}, "counts": {name: unmasked entries}}``.
    """
    y_true = np.asarray(y_true, dtype=np.float64)
    proba = np.asarray(proba, dtype=np.float64)
    if y_true.shape != proba.shape or y_true.ndim != 2:
        raise ValueError(f"y_true {y_true.shape} and proba {proba.shape} must be equal [n, labels]")
    mask = np.isfinite(y_true)
    hit = (proba >= threshold) == (np.nan_to_num(y_true) >= 0.5)
    names = list(label_names)[: y_true.shape[1]]
    names += [f"label{i}" for i in range(len(names), y_true.shape[1])]
    counts = mask.sum(axis=0)
    per = {n: float(hit[mask[:, i], i].mean()) if counts[i] else float("nan")
           for i, n in enumerate(names)}
    mean = float(hit[mask].mean()) if mask.any() else float("nan")
    return {"mean": mean, "per_label": per, "counts": dict(zip(names, counts.tolist(),
                                                                  strict=True))}


@register("fusion2025")
class Fusion2025(TorchWindowClassifier):
    """Paper-002 fusion network (time tunnels + heatmap ResNet + command MLP, multi-label).

    Parameters beyond the base: ``input_channels`` (sensor rows, default the paper's 18),
    ``command_channels`` (default cmd_vx..cmd_wz), ``branches`` (any non-empty subset of
    time/heatmap/command; ``None`` = all, command only when its channels are offered),
    ``heatmap_backbone`` (resnet18 | resnet34 | small), ``heatmap_size`` (``None`` = native
    image with a 3x3 stem; e.g. (224, 224) = the paper's resize with the ImageNet stem),
    ``label_update`` (separate = paper, joint = summed loss). Paper defaults: Adam lr 1e-5,
    batch 25. Online (``OnlineClassifier``/``TerrainBelief`` without ``hop_s``) a window ends
    every ``default_hop_s`` = 0.1 s: the paper's stride of 5 samples at 50 Hz.
    """

    multilabel = True
    default_hop_s: ClassVar[float] = 0.1  # paper: 25-sample windows, stride 5, at 50 Hz
    test_params: ClassVar[dict] = {
        "epochs": 2, "heatmap_backbone": "small", "tunnel_width": 2, "tunnel_features": 8,
        "command_hidden": 8, "head_hidden": 16, "label_hidden": 8, "lr": 1e-3,
        "random_state": 0, "n_threads": 1,
    }

    def __init__(
        self,
        sample_rate_hz: float = 50.0,
        channels: Sequence[str] = (),
        input_channels: Sequence[str] | None = None,
        command_channels: Sequence[str] | None = None,
        branches: Sequence[str] | None = None,
        heatmap_backbone: str = "resnet18",
        heatmap_size: tuple[int, int] | None = None,
        tunnel_width: int = 8,
        tunnel_features: int = 224,
        command_hidden: int = 32,
        head_hidden: int = 256,
        label_hidden: int = 64,
        dropout: float = 0.1,
        label_update: str = "separate",
        epochs: int = 10,
        batch_size: int = 25,
        lr: float = 1e-5,
        weight_decay: float = 0.0,
        random_state: int | None = None,
        n_threads: int | None = None,
    ):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.input_channels = input_channels
        self.command_channels = command_channels
        self.branches = branches
        self.heatmap_backbone = heatmap_backbone
        self.heatmap_size = heatmap_size
        self.tunnel_width = tunnel_width
        self.tunnel_features = tunnel_features
        self.command_hidden = command_hidden
        self.head_hidden = head_hidden
        self.label_hidden = label_hidden
        self.dropout = dropout
        self.label_update = label_update
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.random_state = random_state
        self.n_threads = n_threads

    # -- channel and branch resolution ----------------------------------------------------------
    def _resolve(self, channels: Sequence[str]) -> tuple[list[str], list[str], tuple[str, ...]]:
        """(sensor channels, command channels, active branches) for the offered ``channels``."""
        sensors = list(FUSION_CHANNELS if self.input_channels is None else self.input_channels)
        cmds = list(COMMAND_CHANNELS if self.command_channels is None else self.command_channels)
        if self.branches is None:
            branches = ["time", "heatmap"]
            if cmds and all(c in channels for c in cmds):
                branches.append("command")
        else:
            branches = list(self.branches)
            bad = [b for b in branches if b not in BRANCHES]
            if bad or not branches or len(set(branches)) != len(branches):
                raise ValueError(f"branches must be a non-empty subset of {BRANCHES} without "
                                 f"repeats, got {tuple(self.branches)}")
        if "command" in branches:
            if not cmds:
                raise ValueError("the command branch needs command_channels, got none")
            cmds = require(channels, cmds, "fusion2025 command branch")
        else:
            cmds = []
        if branches != ["command"]:
            if not sensors:
                raise ValueError("input_channels is empty but the time/heatmap branch needs them")
            sensors = require(channels, sensors, "fusion2025")
        else:
            sensors = []
        return sensors, cmds, tuple(b for b in BRANCHES if b in branches)

    def required_channels(self, channels: Sequence[str]) -> list[str]:
        sensors, cmds, _ = self._resolve(channels)
        return sensors + cmds

    def _check_params(self) -> None:
        if self.heatmap_backbone not in BACKBONES:
            raise ValueError(f"heatmap_backbone must be one of {BACKBONES}, "
                             f"got {self.heatmap_backbone!r}")
        if self.label_update not in LABEL_UPDATES:
            raise ValueError(f"label_update must be one of {LABEL_UPDATES}, "
                             f"got {self.label_update!r}")
        if self.heatmap_size is not None and (
            len(self.heatmap_size) != 2 or min(self.heatmap_size) < 8
        ):
            raise ValueError(f"heatmap_size must be None or (height, width) >= 8 for the "
                             f"ImageNet stem, got {self.heatmap_size!r}")

    # -- normalisation: per-sensor min-max from the training windows ----------------------------
    def _fit_normaliser(self, X: np.ndarray) -> None:
        self._check_params()
        b = fit_minmax(X)
        self.lo_, self.hi_ = b.lo, b.hi

    def _predict_proba(self, X: np.ndarray) -> np.ndarray:
        """Label probabilities through ``FusionNet.fast_forward_numpy`` (no tensors for the
        inputs and outputs), in chunks of 1024 windows."""
        xn, cn = self._arrays(X)
        out = np.empty((len(xn), len(self.classes_)))
        with torch_threads(self.n_threads):
            for start in range(0, len(xn), 1024):
                logits = self.module_.fast_forward_numpy(xn[start:start + 1024],
                                                         cn[start:start + 1024])
                out[start:start + len(logits)] = _sigmoid(logits)
        return out

    def window_predictor(self) -> Callable[[np.ndarray], np.ndarray]:
        """``window [T, channels] -> probabilities``, equal to ``_predict_proba(window[None])[0]``
        with the weights as they are now (``OnlineClassifier`` takes one at each reset): the
        eval plan, bounds and thread count are looked up once instead of per window."""
        plan = self.module_.eval_plan()
        lo, span, n_s = self._bounds()
        run, split, threads = plan.run, fk.minmax_split, self.n_threads
        uses_torch = plan.uses_torch

        def predict(window: np.ndarray) -> np.ndarray:
            x, cmd = split(np.ascontiguousarray(window[None], dtype=np.float64), lo, span, n_s)
            if uses_torch:  # a ResNet backbone or a resize: as _predict_proba
                with torch_threads(threads):
                    return _sigmoid(run(x, cmd))[0]
            return _sigmoid(run(x, cmd))[0]

        return predict

    def _inputs(self, X: np.ndarray) -> list[torch.Tensor]:
        return [torch.from_numpy(a) for a in self._arrays(X)]

    def _bounds(self) -> tuple[np.ndarray, np.ndarray, int]:
        """(lo, span, sensor count) of the fitted normaliser, cached: this runs per window."""
        key = (self.lo_, self.hi_, self.used_channels_)
        cache = getattr(self, "_inputs_cache", None)
        if cache is None or any(a is not b for a, b in zip(cache[0], key, strict=True)):
            b = MinMaxBounds(self.lo_, self.hi_)
            cache = self._inputs_cache = (key, b.lo, b.span, len(self._resolve(key[2])[0]))
        return cache[1:]

    def _arrays(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Min-max normalised sensor windows ``[n, T, sensors]`` and window-mean commands
        ``[n, n_cmd]``, float32 (the network's two inputs)."""
        lo, span, n_s = self._bounds()
        X = np.ascontiguousarray(X, dtype=np.float64)
        if X.ndim != 3 or X.shape[-1] != lo.shape[0]:
            raise ValueError(f"X must be [n, T, {lo.shape[0]}] (the bounds' channels), got "
                             f"{X.shape}")
        return fk.minmax_split(X, lo, span, n_s)

    def _build_module(self, n_channels: int, n_samples: int, n_outputs: int) -> nn.Module:
        self._check_params()
        sensors, cmds, branches = self._resolve(self.used_channels_)
        self.branches_ = branches
        return FusionNet(
            len(sensors), n_samples, n_outputs, len(cmds), branches,
            backbone=self.heatmap_backbone, heatmap_size=self.heatmap_size,
            tunnel_width=self.tunnel_width, tunnel_features=self.tunnel_features,
            command_hidden=self.command_hidden, head_hidden=self.head_hidden,
            label_hidden=self.label_hidden, dropout=self.dropout,
        )
