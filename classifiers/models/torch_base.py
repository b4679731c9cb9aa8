"""The torch methods' shared machinery: seeding, thread control, the one training loop, and
``TorchWindowClassifier`` (normalisation hook, batched inference, state for ``io``), so a method
only builds its ``nn.Module`` (``deep``, ``tcn``, ``fusion``)."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from classifiers.base import WindowClassifier, evenly_spaced, require
from classifiers.features.motor import MOTOR_CHANNELS

LABEL_UPDATES = ("joint", "separate")
SCHEDULES = ("constant", "cosine")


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
    schedule: str = "constant",
) -> list[float]:
    """The one training loop (Adam, shuffled mini-batches); returns the mean loss per epoch.

    ``schedule="cosine"`` lowers the learning rate from ``lr`` to 0 along a half cosine over
    the epochs (set per epoch), which makes the final weights depend less on the last batches.

    Single-label: cross-entropy on integer targets. Multi-label: masked BCE. With
    ``label_update="separate"`` (paper 002, section 2.6) every batch gives one forward, backward
    and Adam step *per label*, each on that label's masked loss alone: four updates per batch,
    a label's gradient never mixes with another's, and a label fully masked in the batch is
    skipped. ``"joint"`` sums the labels into one step.
    """
    if schedule not in SCHEDULES:
        raise ValueError(f"schedule must be one of {SCHEDULES}, got {schedule!r}")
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
    for epoch in range(epochs):
        if schedule == "cosine":
            for group in opt.param_groups:
                group["lr"] = lr * 0.5 * (1.0 + math.cos(math.pi * epoch / epochs))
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
    A method with a ``max_train_windows`` parameter trains on that many evenly spaced windows.
    """

    default_channels: ClassVar[tuple[str, ...] | None] = None  # None: every offered channel
    test_params: ClassVar[dict] = {"epochs": 2, "random_state": 0, "n_threads": 1}

    def _torch_params(self) -> dict:
        return dict(epochs=self.epochs, batch_size=self.batch_size, lr=self.lr,
                    weight_decay=self.weight_decay)

    # -- hooks ----------------------------------------------------------------------------------
    def required_channels(self, channels: Sequence[str]) -> list[str]:
        wanted = self.input_channels if self.input_channels is not None else self.default_channels
        if wanted is None:  # every offered channel but the motor ones (``motor_channels``)
            return [c for c in channels if c not in MOTOR_CHANNELS]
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
        keep = evenly_spaced(len(X), getattr(self, "max_train_windows", None))
        X, y = X[keep], y[keep]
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
