"""Torch window classifiers: the shared training machinery and the deep baselines.

``TorchWindowClassifier`` owns everything the torch methods share (seeding, normalisation hook,
the one training loop, batched inference, state for ``io``), so a method only builds its
``nn.Module``. Baselines registered here:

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

import contextlib
from collections.abc import Iterator, Sequence
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from classifiers.base import WindowClassifier, register, require

IMU_CHANNELS: tuple[str, ...] = ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")
LABEL_UPDATES = ("joint", "separate")


# -- losses -------------------------------------------------------------------------------------
def masked_bce(logits: torch.Tensor, target: torch.Tensor,
               mask: torch.Tensor | None = None) -> torch.Tensor:
    """Mean binary cross-entropy over unmasked entries (default mask: finite ``target``).

    Masked entries are replaced by 0 *before* the loss and weighted 0, so their value can never
    reach the gradient (NaN * 0 would). Returns 0 (with a graph) when everything is masked.
    """
    if mask is None:
        mask = torch.isfinite(target)
    safe = torch.where(mask, target, torch.zeros_like(target))
    per = nn.functional.binary_cross_entropy_with_logits(logits, safe, reduction="none")
    per = torch.where(mask, per, torch.zeros_like(per))
    return per.sum() / mask.sum().clamp(min=1)


@contextlib.contextmanager
def torch_threads(n_threads: int | None) -> Iterator[None]:
    """Run with ``n_threads`` intra-op threads (None: leave as is), then restore the count.

    Tiny networks are many times slower with several threads on a loaded machine (measured: a
    test-size fusion fit 0.5 s on 1 thread, 11-20 s on 2 threads at load 7 on 2 cores)."""
    old = torch.get_num_threads()
    if n_threads is not None:
        if n_threads < 1:
            raise ValueError(f"n_threads must be None or >= 1, got {n_threads}")
        if n_threads != old:
            torch.set_num_threads(n_threads)
    try:
        yield
    finally:
        if torch.get_num_threads() != old:
            torch.set_num_threads(old)


@contextlib.contextmanager
def torch_seeded(seed: int, n_threads: int | None = None) -> Iterator[None]:
    """Seed torch, force deterministic kernels and optionally fix the thread count, then restore
    the caller's RNG, determinism flag and thread count (fit must not change global state)."""
    was_det = torch.are_deterministic_algorithms_enabled()
    with torch.random.fork_rng(devices=[]), torch_threads(n_threads):
        torch.manual_seed(seed)
        torch.use_deterministic_algorithms(True)
        try:
            yield
        finally:
            torch.use_deterministic_algorithms(was_det)


def train_module(
    module: nn.Module,
    inputs: Sequence[torch.Tensor],
    y: torch.Tensor,
    *,
    multilabel: bool,
    label_update: str = "joint",
    epochs: int = 10,
    batch_size: int = 32,
    lr: float = 1e-3,
    weight_decay: float = 0.0,
    seed: int = 0,
) -> list[float]:
    """The one training loop (Adam, shuffled mini-batches); returns the mean loss per epoch.

    Single-label: cross-entropy on integer targets. Multi-label: masked BCE. With
    ``label_update="separate"`` (paper 002, section 2.6) every batch gives one forward, backward
    and Adam step *per label*, each on that label's masked loss alone: four updates per batch,
    a label's gradient never mixes with another's, and a label fully masked in the batch is
    skipped. ``"joint"`` sums the labels into one step.
    """
    if label_update not in LABEL_UPDATES:
        raise ValueError(f"label_update must be one of {LABEL_UPDATES}, got {label_update!r}")
    if epochs < 0 or batch_size < 1:
        raise ValueError(f"need epochs >= 0 and batch_size >= 1, got {epochs}, {batch_size}")
    opt = torch.optim.Adam(module.parameters(), lr=lr, weight_decay=weight_decay)
    gen = torch.Generator().manual_seed(seed)
    n = y.shape[0]
    ce = nn.CrossEntropyLoss()
    history: list[float] = []
    module.train()
    for _ in range(epochs):
        order = torch.randperm(n, generator=gen)
        total, count = 0.0, 0
        for start in range(0, n, batch_size):
            idx = order[start : start + batch_size]
            if idx.numel() < 2 and n >= 2:  # BatchNorm cannot train on a single sample
                continue
            xb = [t[idx] for t in inputs]
            yb = y[idx]
            if not multilabel or label_update == "joint":
                groups: list[int | None] = [None]
            else:
                groups = [i for i in range(yb.shape[1]) if torch.isfinite(yb[:, i]).any()]
            for col in groups:
                opt.zero_grad(set_to_none=True)
                out = module(*xb)
                if not multilabel:
                    loss = ce(out, yb)
                elif col is None:
                    loss = masked_bce(out, yb)
                else:
                    loss = masked_bce(out[:, col], yb[:, col])
                loss.backward()
                opt.step()
                total += float(loss.detach()) * idx.numel()
                count += idx.numel()
        history.append(total / max(count, 1))
    module.eval()
    return history


# -- base ---------------------------------------------------------------------------------------
class TorchWindowClassifier(WindowClassifier):
    """Shared fit/predict/state for torch methods; subclasses implement ``_build_module``.

    Inputs are standardised per channel (mean/std of the training windows, ``mean_``/``std_``);
    override ``_fit_normaliser``/``_inputs`` for another scheme. ``module_`` is the fitted network.
    """

    default_channels: ClassVar[tuple[str, ...] | None] = None  # None: every offered channel
    test_params: ClassVar[dict] = {"epochs": 2, "random_state": 0, "n_threads": 1}

    def _torch_params(self) -> dict:
        return dict(epochs=self.epochs, batch_size=self.batch_size, lr=self.lr,
                    weight_decay=self.weight_decay)

    # -- hooks ----------------------------------------------------------------------------------
    def required_channels(self, channels: Sequence[str]) -> list[str]:
        wanted = self.input_channels if self.input_channels is not None else self.default_channels
        if wanted is None:
            return list(channels)
        return require(channels, list(wanted), type(self).__name__)

    def _build_module(self, n_channels: int, n_samples: int, n_outputs: int) -> nn.Module:
        raise NotImplementedError

    def _fit_normaliser(self, X: np.ndarray) -> None:
        self.mean_ = X.mean(axis=(0, 1))
        std = X.std(axis=(0, 1))
        self.std_ = np.where(std > 1e-12, std, 1.0)

    def _inputs(self, X: np.ndarray) -> list[torch.Tensor]:
        return [torch.as_tensor((X - self.mean_) / self.std_, dtype=torch.float32)]

    def _module_args(self) -> tuple[int, int, int]:
        return len(self.used_channels_), self.window_samples_, len(self.classes_)

    # -- fit / predict --------------------------------------------------------------------------
    def _seed(self) -> int:
        if self.random_state is None:
            return int(np.random.SeedSequence().entropy % (2**31))
        return int(self.random_state)

    def _fit(self, X: np.ndarray, y: np.ndarray) -> None:
        seed = self._seed()
        with torch_seeded(seed, self.n_threads):
            self._fit_normaliser(X)
            inputs = self._inputs(X)
            self.module_ = self._build_module(*self._module_args())
            target = torch.as_tensor(y, dtype=torch.float32 if self.multilabel else torch.long)
            self.history_ = train_module(
                self.module_, inputs, target, multilabel=self.multilabel,
                label_update=getattr(self, "label_update", "joint"), seed=seed,
                **self._torch_params(),
            )
        self.n_parameters_ = sum(p.numel() for p in self.module_.parameters())

    def _predict_proba(self, X: np.ndarray) -> np.ndarray:
        """Eval-mode probabilities in chunks of 1024 windows. A module with a ``fast_forward``
        (an eval-only path for the same maths, e.g. ``FusionNet``) is run through it, and is
        not switched to eval mode since that path ignores the mode; others are put in eval."""
        fast = getattr(self.module_, "fast_forward", None)
        if fast is None:
            self.module_.eval()
        inputs = self._inputs(X)
        outs = []
        with torch_threads(self.n_threads), torch.inference_mode():
            forward = self.module_ if fast is None else fast
            for start in range(0, X.shape[0], 1024):
                logits = forward(*[t[start : start + 1024] for t in inputs])
                outs.append(torch.sigmoid(logits) if self.multilabel
                            else torch.softmax(logits, 1))
        return torch.cat(outs).double().numpy() if outs else np.zeros((0, len(self.classes_)))

    # -- state for classifiers.io ---------------------------------------------------------------
    _transient_state: ClassVar[tuple[str, ...]] = ("module_",)
    _MODULE_PREFIX: ClassVar[str] = "module_."

    def _get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        """Base state (normaliser arrays, classes, channels) + the network's weights as arrays."""
        meta, arrays = super()._get_state()
        for k, v in self.module_.state_dict().items():
            arrays[self._MODULE_PREFIX + k] = np.ascontiguousarray(v.detach().cpu().numpy())
        return meta, arrays

    def _set_state(self, meta: dict, arrays: dict[str, np.ndarray]) -> None:
        """Inverse of ``_get_state``: restore attributes, rebuild the network, load its weights."""
        p = self._MODULE_PREFIX
        weights = {k[len(p):]: torch.as_tensor(np.array(v)) for k, v in arrays.items()
                   if k.startswith(p)}
        super()._set_state(meta, {k: v for k, v in arrays.items() if not k.startswith(p)})
        self.module_ = self._build_module(*self._module_args())
        self.module_.load_state_dict(weights)
        self.module_.eval()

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
    """Small 1-D CNN on standardised raw windows (conv-BN-ReLU x len(widths), GAP, linear)."""

    default_channels = IMU_CHANNELS
    test_params: ClassVar[dict] = {"epochs": 2, "widths": (8, 8), "random_state": 0,
                                   "n_threads": 1}

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 input_channels: Sequence[str] | None = None,
                 widths: Sequence[int] = (32, 64, 128), kernel_size: int = 5,
                 dropout: float = 0.2, epochs: int = 30, batch_size: int = 64, lr: float = 1e-3,
                 weight_decay: float = 1e-4, random_state: int | None = None,
                 n_threads: int | None = None):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.input_channels = input_channels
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
    """Transformer encoder over time steps (each step = the vector of all sensors)."""

    test_params: ClassVar[dict] = {"epochs": 2, "d_model": 16, "n_heads": 2, "n_layers": 1,
                                   "random_state": 0, "n_threads": 1}

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 input_channels: Sequence[str] | None = None, d_model: int = 64,
                 n_heads: int = 4, n_layers: int = 2, dropout: float = 0.1, epochs: int = 30,
                 batch_size: int = 64, lr: float = 1e-3, weight_decay: float = 1e-4,
                 random_state: int | None = None, n_threads: int | None = None):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.input_channels = input_channels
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
    """LSTM over the time steps; the last layer's final hidden state feeds a linear output."""

    test_params: ClassVar[dict] = {"epochs": 2, "hidden": 8, "n_layers": 1, "random_state": 0,
                                   "n_threads": 1}

    def __init__(self, sample_rate_hz: float = 100.0, channels: Sequence[str] = (),
                 input_channels: Sequence[str] | None = None, hidden: int = 64,
                 n_layers: int = 2, dropout: float = 0.1, epochs: int = 30,
                 batch_size: int = 64, lr: float = 1e-3, weight_decay: float = 1e-4,
                 random_state: int | None = None, n_threads: int | None = None):
        super().__init__(sample_rate_hz=sample_rate_hz, channels=channels)
        self.input_channels = input_channels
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
