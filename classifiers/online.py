"""Turn any fitted window classifier into an online one: resampling, ring buffer, hop, smoothing.

The stream (e.g. the simulator's 400 Hz sensors) is resampled causally to the rate the classifier
was trained at, windows of the fitted length end every ``hop_s`` seconds, and the newest belief is
returned. Every stage keeps its own state, so feeding a stream in chunks of any size gives the
same beliefs, bit for bit, as feeding it at once (tests check it).
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import numpy as np
from numba import njit
from scipy.signal import firwin

from classifiers.base import WindowClassifier
from classifiers.features.motor import ChannelPlan


class StreamResampler:
    """Causal polyphase FIR resampler by ``L/M`` (anti-aliasing low-pass at 0.9 x the new Nyquist).

    Output sample ``k`` is the filtered value at input time ``k * M / L`` and is emitted as soon as
    the input at that time has arrived. The history before the first sample is taken equal to the
    first sample (no start transient on a sensor offset such as gravity). The filter delays the
    signal by ``delay_s``.
    """

    def __init__(self, rate_in: float, rate_out: float, n_channels: int, taps_per_phase: int = 12):
        if not (rate_in > 0 and rate_out > 0):
            raise ValueError(f"rates must be > 0, got {rate_in!r} -> {rate_out!r}")
        ratio = Fraction(float(rate_out) / float(rate_in)).limit_denominator(1000)
        if abs(float(ratio) - rate_out / rate_in) > 1e-9 * rate_out / rate_in:
            raise ValueError(f"cannot resample {rate_in} Hz -> {rate_out} Hz with a ratio of "
                             f"integers <= 1000")
        self.L, self.M = ratio.numerator, ratio.denominator
        self.n_channels = int(n_channels)
        if self.L == self.M == 1:
            h = np.ones(1)
        else:
            n = taps_per_phase * max(self.L, self.M) + 1
            h = firwin(n, 0.9 / max(self.L, self.M), window=("kaiser", 5.0)) * self.L
        self.Q = -(-len(h) // self.L)
        padded = np.zeros(self.Q * self.L)
        padded[: len(h)] = h
        self._phases = np.ascontiguousarray(padded.reshape(self.Q, self.L).T)  # [L, Q]: h[p + q L]
        self.delay_s = (len(h) - 1) / 2 / (rate_in * self.L)
        self.reset()

    def reset(self) -> None:
        self.n_in = 0
        self.n_out = 0
        self._hist = np.zeros((0, self.n_channels))

    def update(self, x: np.ndarray) -> np.ndarray:
        """Input samples ``[n, C]`` -> the output samples they complete ``[k, C]``."""
        x = np.asarray(x, dtype=np.float64)
        if len(x) == 0:
            return np.zeros((0, self.n_channels))
        if self.L == self.M == 1:
            self.n_in += len(x)
            self.n_out += len(x)
            return x.copy()
        if self.n_in == 0:
            self._hist = np.repeat(x[:1], self.Q - 1, axis=0)
        buf = np.concatenate([self._hist, x])
        n_after = self.n_in + len(x)
        k_end = -(-(n_after * self.L) // self.M)
        y = np.zeros((k_end - self.n_out, self.n_channels))
        _polyphase(buf, self._phases, self.n_out, self.n_in, self.L, self.M, y)
        self._hist = buf[len(buf) - (self.Q - 1):] if self.Q > 1 else buf[:0]
        self.n_in, self.n_out = n_after, k_end
        return y

    def input_index(self, k: np.ndarray) -> np.ndarray:
        """Index of the input sample at which output ``k`` became available."""
        return (np.asarray(k) * self.M) // self.L


@njit(cache=True)
def _polyphase(buf, phases, k0, n_in, L, M, y):
    """Output samples ``k0 ..`` of the polyphase filter into ``y``; ``buf`` holds the Q - 1
    history samples then the new input (input index ``n_in`` at ``buf[Q - 1]``). The taps are
    summed in a fixed order, so every chunking of the stream gives identical outputs."""
    Q = phases.shape[1]
    for r in range(y.shape[0]):
        pos = (k0 + r) * M
        phase, local = pos % L, pos // L - n_in + Q - 1
        for q in range(Q):
            h = phases[phase, q]
            for c in range(y.shape[1]):
                y[r, c] += h * buf[local - q, c]


class OnlineClassifier:
    """A fitted window classifier fed a sample stream (implements ``OnlineTerrainClassifier``).

    ``window_s``: None takes the fitted window (``window_samples_`` at the classifier's rate);
    a value must agree with it. ``hop_s``: time between beliefs; None takes the classifier's
    ``default_hop_s`` (its paper's stride, 0.05 s unless it says otherwise; ``fusion2025``:
    0.1 s). ``smoothing`` in [0, 1): weight of
    the previous belief in an exponential moving average (0 = the newest window alone).
    After each ``update``, ``events`` lists ``(stream_sample_index, belief)`` for every window
    completed, and ``belief_age_s`` is the time from the end of the newest belief's window to the
    newest sample (at the classifier's rate; the resampler adds ``resampler.delay_s``).
    ``reset()`` takes the classifier's ``window_predictor()`` if it has one: weights changed
    in place (further training) take effect at the next reset.

    Each window's probabilities go through the classifier's calibration (when it has one).
    ``bayes_switch`` (a probability per hop; see :mod:`classifiers.filters`) replaces the EMA
    by an HMM forward filter over the classes. ``novelty=True`` (a classifier fitted with a
    novelty threshold) appends an ``unknown`` entry: per window the novelty score above the
    threshold is a flag, filtered like the classes (Bayes: a two-state filter that takes the
    flag as evidence with the threshold's false-alarm rate and an assumed 90 % hit rate; EMA
    otherwise); the known classes share the rest. ``raw_events`` keep each window's
    calibrated probabilities before any filtering, so a filter can be replayed offline.
    """

    #: assumed share of windows from unseen ground the novelty flag catches (Bayes evidence)
    NOVELTY_HIT_RATE = 0.9

    def __init__(self, window_clf: WindowClassifier, stream_rate_hz: float,
                 stream_channels: Sequence[str], window_s: float | None = None,
                 hop_s: float | None = None, smoothing: float = 0.0,
                 bayes_switch: float | None = None, novelty: bool = False):
        if not hasattr(window_clf, "window_samples_"):
            raise ValueError(f"{type(window_clf).__name__} is not fitted: call fit(X, y) first")
        self.clf = window_clf
        self.rate = float(window_clf.sample_rate_hz)
        self.window = int(window_clf.window_samples_)
        if window_s is not None and abs(window_s * self.rate - self.window) > 0.5:
            raise ValueError(f"window_s={window_s} s is {window_s * self.rate:.1f} samples at "
                             f"{self.rate} Hz but the classifier was fitted on {self.window}")
        if hop_s is None:
            hop_s = float(getattr(window_clf, "default_hop_s", 0.05))
        self.hop_s = float(hop_s)
        self.hop = int(round(hop_s * self.rate))
        if self.hop < 1:
            raise ValueError(f"hop_s={hop_s!r} is under one sample at {self.rate} Hz")
        if not 0 <= smoothing < 1:
            raise ValueError(f"smoothing must be in [0, 1), got {smoothing!r}")
        self.smoothing = float(smoothing)
        self.channels = tuple(stream_channels)
        self.sample_rate_hz = float(stream_rate_hz)
        # stream columns read (derived motor channels are made from them after resampling)
        needed = list(getattr(window_clf, "stream_channels_", window_clf.used_channels_))
        plan = getattr(window_clf, "channel_plan", None)
        self._plan = plan() if plan is not None else ChannelPlan(needed, needed)
        missing = [c for c in needed if c not in self.channels]
        if missing:
            raise ValueError(f"the stream lacks channels {missing} that {type(window_clf).__name__}"
                             f" reads; stream channels: {list(self.channels)}")
        self._cols = np.array([self.channels.index(c) for c in needed], dtype=np.int64)
        p = self._plan
        # stream columns of each input, of the derived inputs' positions and second columns
        self._direct = (self._cols[p._first], p._dpos, self._cols[p._dsecond])
        self.classes = tuple(str(c) for c in window_clf.classes_)
        if bayes_switch is not None and not (isinstance(bayes_switch, int | float)
                                             and 0 <= bayes_switch < 1):
            raise ValueError(f"bayes_switch must be a probability in [0, 1), got "
                             f"{bayes_switch!r}")
        if bayes_switch is not None and window_clf.multilabel:
            raise ValueError("the Bayes filter is over classes; a multi-label method takes "
                             "the EMA (smoothing)")
        if novelty and not hasattr(window_clf, "novelty_threshold_"):
            raise ValueError(f"{type(window_clf).__name__} has no novelty threshold (fit it "
                             "with this version, e.g. fit(X, y, groups=runs)); novelty=False")
        if novelty and window_clf.multilabel:
            raise ValueError("novelty adds an 'unknown' class: not for a multi-label method")
        self.bayes_switch = None if bayes_switch is None else float(bayes_switch)
        self.novelty = bool(novelty)
        self.n_known = len(self.classes)
        if self.novelty:
            self.classes = (*self.classes, window_clf.unknown_label)
        self.resampler = StreamResampler(self.sample_rate_hz, self.rate, len(needed))
        make_extractor = getattr(window_clf, "streaming_extractor", None)
        self._extractor = make_extractor(self.hop) if make_extractor else None
        # the 'mahalanobis' score of a streaming method is on its own streamed features
        self._streamed_novelty = self.novelty and self._extractor is not None and \
            hasattr(window_clf, "novelty_from_streaming") and \
            hasattr(window_clf, "novelty_centres_") and \
            window_clf._active_novelty() == "mahalanobis"
        self.reset()

    def __reduce__(self):
        # pickled as its arguments (the one-window predictor may be a closure): a copy starts
        # afresh, like a pickled env (window_s None: the fitted window, checked at build)
        return (type(self), (self.clf, self.sample_rate_hz, self.channels, None, self.hop_s,
                             self.smoothing, self.bayes_switch, self.novelty))

    def reset(self) -> None:
        # a classifier may offer a faster one-window predictor bound to its current weights
        make = getattr(self.clf, "window_predictor", None)
        clf = self.clf
        self._predict_one = make() if make is not None else (
            lambda w: clf._predict_proba(w[None])[0])
        make_scorer = getattr(clf, "window_novelty_scorer", None)  # likewise, for novelty
        self._novelty_one = make_scorer(self.window) if self.novelty and make_scorer else None
        self.resampler.reset()
        if self._extractor is not None:
            self._extractor.reset()
        # the stream's recent samples, for methods that score windows (see _append)
        self._hist = np.zeros((self.window + 4096, len(self._plan.inputs)))
        self._start = self._fill = 0
        self._n = 0  # resampled samples seen
        self.belief: np.ndarray | None = None
        self.belief_age_s = float("inf")
        self._last_end = None
        self.events: list[tuple[int, np.ndarray]] = []
        self.raw_events: list[tuple[int, np.ndarray, float]] = []
        if self.bayes_switch is not None:
            from classifiers.filters import BayesFilter

            self._filter = BayesFilter(self.n_known, self.bayes_switch)
        self._known_post: np.ndarray | None = None
        self._unknown = 0.0
        self.entropy = float("nan")

    def update(self, samples: np.ndarray) -> np.ndarray | None:
        samples = np.asarray(samples)
        if samples.ndim != 2 or samples.shape[1] != len(self.channels):
            raise ValueError(f"expected samples [n, {len(self.channels)}], got {samples.shape}")
        if self.resampler.L == self.resampler.M == 1:
            # same rate: the column choice and the derived channels in one gather (float64
            # sums of the same values, so identical to selecting, converting, then the plan)
            self.resampler.n_in += len(samples)
            self.resampler.n_out += len(samples)
            x = samples.take(self._direct[0], axis=1).astype(np.float64)
            if len(self._direct[1]):
                x[:, self._direct[1]] += self._plan._dsign * samples.take(
                    self._direct[2], axis=1).astype(np.float64)
        else:
            x = self._plan.apply(self.resampler.update(
                samples[:, self._cols].astype(np.float64)))
        ends, proba, flags = self._windows(x)
        self._n += len(x)
        self.events, self.raw_events = [], []
        for end, p, flag in zip(ends, proba, flags, strict=True):
            p = self.clf.calibrated(p[None])[0]
            index = int(self.resampler.input_index(end))
            self.raw_events.append((index, p.copy(), float(flag)))
            self.belief = self._filtered(p, float(flag))
            self._last_end = int(end)
            self.events.append((index, self.belief.copy()))
        if self._last_end is not None:
            self.belief_age_s = (self._n - 1 - self._last_end) / self.rate
        return None if self.belief is None else self.belief.copy()

    def _filtered(self, p: np.ndarray, flag: float) -> np.ndarray:
        """The belief after one window's calibrated probabilities and novelty flag."""
        if self.bayes_switch is None:  # EMA (smoothing 0: the newest window alone)
            new = np.append(p, flag) if self.novelty else p
            if self.belief is None or self.smoothing == 0:
                self.entropy = _entropy(new)
                return new
            b = self.smoothing * self.belief + (1 - self.smoothing) * new
            self.entropy = _entropy(b)
            return b
        post = self._filter.update(p)
        self.entropy = self._filter.entropy()
        if not self.novelty:
            return post.copy()
        s, hit, fa = self.bayes_switch, self.NOVELTY_HIT_RATE, self.clf.novelty_fpr_
        u = (1 - s) * self._unknown + s * (1 - self._unknown)
        lu, lk = (hit, fa) if flag else (1 - hit, 1 - fa)
        self._unknown = u = u * lu / (u * lu + (1 - u) * lk)
        out = np.empty(len(post) + 1)
        np.multiply(post, 1 - u, out=out[:-1])
        out[-1] = u
        return out

    def _append(self, x: np.ndarray) -> None:
        """Keep the stream's last ``window - 1`` samples and ``x`` contiguous in ``_hist``
        (global sample ``_start`` first): windows are then views, not copies."""
        n, keep = len(x), min(self._fill, self.window - 1)
        if self._fill + n > len(self._hist):
            old = self._hist[self._fill - keep:self._fill].copy()
            if keep + n > len(self._hist):
                self._hist = np.empty((keep + n + self.window, self._hist.shape[1]))
            self._hist[:keep] = old
            self._start += self._fill - keep
            self._fill = keep
        self._hist[self._fill:self._fill + n] = x
        self._fill += n

    def _window_at(self, end: int) -> np.ndarray:
        """The window whose last sample is global index ``end`` (a view into ``_hist``)."""
        i = int(end) - self._start + 1
        return self._hist[i - self.window:i]

    def _windows(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Windows completed by the resampled block ``x``: end indices, raw probabilities and
        novelty flags (0 without novelty)."""
        m = self.n_known
        streamed_novelty = self._streamed_novelty
        if self._extractor is None or (self.novelty and not streamed_novelty):
            self._append(x)
        if self._extractor is not None:
            ends, feats = self._extractor.update(x)
            # one window at a time: a matrix product's rounding depends on its batch size
            proba = np.array([self.clf.proba_from_streaming(f[None])[0] for f in feats])
        else:
            first = max(self.window - 1, self._n)
            first += (-(first - (self.window - 1))) % self.hop
            ends = np.arange(first, self._n + len(x), self.hop)
            proba = np.array([self._predict_one(self._window_at(e)) for e in ends])
        proba = proba.reshape(len(ends), m)
        flags = np.zeros(len(ends))
        if streamed_novelty and len(ends):
            scores = np.array([self.clf.novelty_from_streaming(f[None])[0] for f in feats])
            flags = (scores > self.clf.novelty_threshold_).astype(float)
        elif self.novelty and len(ends):
            one = self._novelty_one
            scores = self.clf._novelty(np.stack([self._window_at(e) for e in ends])) \
                if one is None else np.array([one(self._window_at(e)) for e in ends])
            flags = (scores > self.clf.novelty_threshold_).astype(float)
        return ends, proba, flags


def _entropy(p: np.ndarray) -> float:
    q = np.asarray(p, np.float64)
    q = q[q > 0] / max(float(q.sum()), 1e-300)
    return float(-(q * np.log(q)).sum())


def run_offline(online: OnlineClassifier, stream: np.ndarray,
                chunk: int | None = None) -> list[tuple[int, np.ndarray]]:
    """Reset and feed ``stream [T, C]`` (in chunks of ``chunk`` samples, default all at once).

    Returns every ``(stream_sample_index, belief)``; equals what the loop sees step by step.
    """
    online.reset()
    step = len(stream) if chunk is None else int(chunk)
    if step < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk!r}")
    out: list[tuple[int, np.ndarray]] = []
    for i in range(0, len(stream), step):
        online.update(stream[i : i + step])
        out.extend(online.events)
    return out
