"""Tests of the paper-002 fusion network, its blocks, the heatmap and the torch baselines."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch

from classifiers.base import make
from classifiers.features.heatmap import MinMaxBounds, fit_minmax, heatmap_image
from classifiers.models.deep import masked_bce
from classifiers.models.fusion import (
    COMMAND_CHANNELS,
    FUSION_CHANNELS,
    Fusion2025,
    masked_label_accuracy,
)
from classifiers.models.fusion_blocks import BRANCHES, FusionNet, TimeTunnels
from classifiers.models.resnet import count_parameters, resnet18, resnet34

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


ALL = list(FUSION_CHANNELS) + list(COMMAND_CHANNELS)
TINY = dict(Fusion2025.test_params)


def separable(n: int = 160, seed: int = 0, t: int = 25) -> tuple[np.ndarray, np.ndarray]:
    """Label i present <=> channel 3*i shifted by +2 (unit noise); 1 in 5 slippages masked."""
    rng = np.random.default_rng(seed)
    Y = rng.integers(0, 2, size=(n, 4)).astype(np.float64)
    X = rng.normal(size=(n, t, len(ALL)))
    for i in range(4):
        X[:, :, 3 * i] += 2.0 * Y[:, i : i + 1]
    Y[::5, 1] = np.nan
    return X, Y


# -- ResNet -------------------------------------------------------------------------------------
def test_resnet_parameter_counts_match_torchvision_bodies():
    assert count_parameters(resnet18(3)) == 11_176_512  # torchvision resnet18 minus its fc
    assert count_parameters(resnet18(1)) == 11_176_512 - 2 * 64 * 7 * 7
    assert count_parameters(resnet34(3)) == 21_284_672
    assert count_parameters(resnet18(1, stem="cifar")) == 11_176_512 - 64 * (3 * 49 - 9)


@pytest.mark.parametrize("stem,size", [("cifar", (18, 25)), ("imagenet", (64, 64))])
def test_resnet_feature_shape(stem, size):
    out = resnet18(1, stem=stem).eval()(torch.zeros(2, 1, *size))
    assert out.shape == (2, 512)


# -- blocks -------------------------------------------------------------------------------------
def test_time_tunnels_give_paper_sizes_without_adapter():
    tunnels = TimeTunnels(18, 25)  # width 8: 32 ch x 7 steps = 224 per tunnel
    assert tunnels.adjust is None and tunnels.out_features == 4032
    assert tunnels.eval()(torch.zeros(3, 25, 18)).shape == (3, 4032)
    other = TimeTunnels(18, 40)  # other window length: the linear adjustment appears
    assert other.adjust is not None and other.eval()(torch.zeros(2, 40, 18)).shape == (2, 4032)


def test_time_tunnels_are_independent_per_channel():
    tunnels = TimeTunnels(4, 25, width=2, out_features=8).eval()
    x = torch.randn(2, 25, 4)
    y0 = tunnels(x)
    x[:, :, 2] += 5.0  # only tunnel 2's features may change
    y1 = tunnels(x)
    changed = (y0 - y1).abs().view(2, 4, 8).amax(dim=(0, 2)) > 0
    assert changed.tolist() == [False, False, True, False]


def test_heatmap_image_rows_are_channels_and_clipped():
    X = np.random.default_rng(1).normal(size=(10, 25, 18))
    b = fit_minmax(X)
    img = heatmap_image(X[0] * 10, b)
    assert img.shape == (18, 25) and img.dtype == np.float32
    assert img.min() >= 0.0 and img.max() <= 1.0
    assert heatmap_image(X, b).shape == (10, 18, 25)
    const = MinMaxBounds(np.zeros(2), np.zeros(2))  # constant channels: no division by zero
    assert np.all(np.isfinite(heatmap_image(np.ones((5, 2)), const)))


# -- masked loss --------------------------------------------------------------------------------
def _grads(net: torch.nn.Module, x, cmd, target, mask=None) -> list[torch.Tensor]:
    net.zero_grad()
    masked_bce(net(x, cmd), target, mask).backward()
    return [p.grad.clone() for p in net.parameters() if p.grad is not None]


def test_masked_labels_contribute_nothing_to_the_gradient():
    torch.manual_seed(0)
    net = FusionNet(18, 25, 4, 6, backbone="small", tunnel_width=2, tunnel_features=8,
                    head_hidden=8, label_hidden=4).eval()  # eval: BN fixed, pure function
    x, cmd = torch.rand(6, 25, 18), torch.rand(6, 6)
    target = torch.randint(0, 2, (6, 4)).float()
    mask = torch.ones(6, 4, dtype=torch.bool)
    mask[0, :], mask[3, 1], mask[:, 2] = False, False, False
    g0 = _grads(net, x, cmd, target, mask)
    changed = target.clone()
    changed[~mask] = 1.0 - changed[~mask]
    g1 = _grads(net, x, cmd, changed, mask)
    nan = target.clone()
    nan[~mask] = float("nan")  # the public convention: NaN = masked, default mask
    g2 = _grads(net, x, cmd, nan)
    for a, b, c in zip(g0, g1, g2, strict=True):
        assert torch.equal(a, b) and torch.equal(a, c)
    assert all(torch.all(p.grad == 0) for p in net.heads[2].parameters())


def test_always_masked_label_head_is_never_updated():
    X, Y = separable(60)
    Y[:, 3] = np.nan
    m = Fusion2025(channels=ALL, **TINY)
    torch.manual_seed(TINY["random_state"])
    ref = FusionNet(18, 25, 4, 6, backbone="small", tunnel_width=2, tunnel_features=8,
                    command_hidden=8, head_hidden=16, label_hidden=8)
    m.fit(X, Y)  # same seed and architecture: the module starts from ``ref``'s weights
    for a, b in zip(ref.heads[3].parameters(), m.module_.heads[3].parameters(), strict=True):
        assert torch.equal(a, b)
    assert not torch.equal(ref.heads[0][0].weight, m.module_.heads[0][0].weight)


def test_masked_label_accuracy_by_hand():
    y = np.array([[1, 0, np.nan], [0, np.nan, np.nan], [1, 1, np.nan]])
    p = np.array([[0.9, 0.2, 0.9], [0.7, 0.9, 0.1], [0.6, 0.4, 0.5]])
    acc = masked_label_accuracy(y, p)
    assert acc["mean"] == pytest.approx(3 / 5)
    assert acc["per_label"]["roughness"] == pytest.approx(2 / 3)
    assert acc["per_label"]["slippage"] == pytest.approx(1 / 2)
    assert np.isnan(acc["per_label"]["softness"]) and acc["counts"]["softness"] == 0
    with pytest.raises(ValueError, match="must be equal"):
        masked_label_accuracy(y, p[:, :2])


# -- the classifier -----------------------------------------------------------------------------
def test_fit_predict_shapes_and_default_channels():
    X, Y = separable(50)
    m = Fusion2025(channels=ALL, **TINY).fit(X, Y)
    p = m.predict_proba(X[:7])
    assert p.shape == (7, 4) and np.all((p >= 0) & (p <= 1))
    assert m.used_channels_ == tuple(ALL) and m.branches_ == ("time", "heatmap", "command")
    assert m.n_parameters_ == count_parameters(m.module_)
    assert list(m.classes_) == ["roughness", "slippage", "softness", "slope"]


@pytest.mark.parametrize(
    "branches", [b for r in (1, 2, 3) for b in itertools.combinations(
        ("time", "heatmap", "command"), r)]
)
def test_branch_ablations_build_and_predict(branches):
    X, Y = separable(30)
    m = Fusion2025(channels=ALL, branches=branches, **{**TINY, "epochs": 1}).fit(X, Y)
    assert m.branches_ == branches
    assert m.predict_proba(X[:3]).shape == (3, 4)
    assert (m.module_.time is None) == ("time" not in branches)
    assert (m.module_.heatmap is None) == ("heatmap" not in branches)


def test_command_branch_needs_command_channels():
    X, Y = separable(30)
    sensors = list(FUSION_CHANNELS)
    m = Fusion2025(channels=sensors, **{**TINY, "epochs": 1}).fit(X[:, :, :18], Y)
    assert m.branches_ == ("time", "heatmap")  # absent channels: silently off by default
    with pytest.raises(ValueError, match="cmd_vx"):
        Fusion2025(channels=sensors, branches=("time", "command"), **TINY).fit(X[:, :, :18], Y)
    with pytest.raises(ValueError, match="branches"):
        Fusion2025(channels=ALL, branches=("time", "radar"), **TINY).fit(X, Y)
    with pytest.raises(ValueError, match="heatmap_backbone"):
        Fusion2025(channels=ALL, **{**TINY, "heatmap_backbone": "vgg"}).fit(X, Y)


def test_minmax_bounds_come_from_training_data_only():
    X, Y = separable(40)
    m = Fusion2025(channels=ALL, **{**TINY, "epochs": 1}).fit(X, Y)
    np.testing.assert_array_equal(m.lo_, X.min(axis=(0, 1)))
    np.testing.assert_array_equal(m.hi_, X.max(axis=(0, 1)))
    lo = m.lo_.copy()
    p = m.predict_proba(X * 100.0)  # far outside the training range: bounds unchanged
    np.testing.assert_array_equal(m.lo_, lo)
    assert np.all(np.isfinite(p))


def test_deterministic_with_random_state():
    X, Y = separable(50)
    p1 = Fusion2025(channels=ALL, **TINY).fit(X, Y).predict_proba(X)
    p2 = Fusion2025(channels=ALL, **TINY).fit(X, Y).predict_proba(X)
    p3 = Fusion2025(channels=ALL, **{**TINY, "random_state": 1}).fit(X, Y).predict_proba(X)
    np.testing.assert_array_equal(p1, p2)
    assert not np.array_equal(p1, p3)
    assert not torch.are_deterministic_algorithms_enabled()  # global state restored


@pytest.mark.parametrize("label_update", ["separate", "joint"])
def test_learns_a_separable_multilabel_problem(label_update):
    X, Y = separable(200, seed=0)
    Xt, Yt = separable(200, seed=1)
    params = {**TINY, "epochs": 6, "tunnel_width": 4, "head_hidden": 32, "lr": 3e-3}
    m = Fusion2025(channels=ALL, label_update=label_update, **params).fit(X, Y)
    acc = masked_label_accuracy(Yt, m.predict_proba(Xt))
    assert acc["mean"] > 0.9, acc


def test_state_round_trip_gives_identical_predictions():
    X, Y = separable(30)
    m = Fusion2025(channels=ALL, **TINY).fit(X, Y)
    meta, arrays = m._get_state()
    m2 = Fusion2025(**m.get_params())
    m2._set_state(meta, {k: v.copy() for k, v in arrays.items()})
    np.testing.assert_array_equal(m.predict_proba(X), m2.predict_proba(X))


# -- torch baselines ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["cnn1d", "transformer", "lstm"])
def test_single_label_baselines_learn(name):
    rng = np.random.default_rng(0)
    y = np.repeat(np.array(["ice", "sand", "snow"]), 40)
    X = rng.normal(size=(120, 40, 6))
    for k, cls in enumerate(["ice", "sand", "snow"]):
        X[y == cls, :, k] += 1.5
    ch = ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]
    m = make(name, channels=ch, lr=3e-3, epochs=15, batch_size=16, random_state=0,
             n_threads=1)
    acc = (m.fit(X, y).predict(X) == y).mean()
    assert acc > 0.9, (name, acc)
    assert m.predict_proba(X[:2]).sum(axis=1) == pytest.approx(np.ones(2))


@pytest.mark.parametrize("name", ["cnn1d-ml", "transformer-ml", "lstm-ml"])
def test_multilabel_baselines(name):
    X, Y = separable(40)
    cls = type(make(name))
    m = make(name, channels=ALL, input_channels=list(FUSION_CHANNELS), **cls.test_params)
    p = m.fit(X, Y).predict_proba(X)
    assert cls.multilabel and p.shape == (40, 4) and np.all((p > 0) & (p < 1))


def test_cnn1d_defaults_to_imu_channels():
    m = make("cnn1d")
    assert m.required_channels(ALL) == ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]
    with pytest.raises(ValueError, match="gyro_x"):
        m.required_channels(["acc_x", "acc_y", "acc_z"])


# -- eval fast path (EvalPlan) ------------------------------------------------------------------
def _random_eval_net(n_samples: int, branches, seed: int = 0, **kw) -> FusionNet:
    """A FusionNet with random weights and random BatchNorm statistics, in eval mode."""
    torch.manual_seed(seed)
    net = FusionNet(18, n_samples, 4, 6, branches, **kw)
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
                m.running_mean.uniform_(-1, 1)
                m.running_var.uniform_(0.5, 2)
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.5, 0.5)
    return net.eval()


def _assert_fast_equals_eval(net: FusionNet, n_samples: int, n: int = 3) -> None:
    x, cmd = torch.rand(n, n_samples, 18) * 1.2 - 0.1, torch.rand(n, 6)
    with torch.no_grad():
        ref = net(x, cmd)
    fast = net.fast_forward(x, cmd)
    one = torch.cat([net.fast_forward(x[i : i + 1], cmd[i : i + 1]) for i in range(n)])
    assert fast.shape == ref.shape == (n, 4)
    torch.testing.assert_close(fast, ref, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(one, ref, atol=1e-5, rtol=1e-5)


ALL_BRANCHES = [b for r in (1, 2, 3) for b in itertools.combinations(BRANCHES, r)]


@pytest.mark.parametrize("branches", ALL_BRANCHES)
@pytest.mark.parametrize("n_samples", [25, 40])  # 40: the tunnels' linear adapter is on
def test_fast_eval_path_equals_module_eval_forward(branches, n_samples):
    net = _random_eval_net(n_samples, branches, backbone="small")
    _assert_fast_equals_eval(net, n_samples)


@pytest.mark.parametrize("kw", [
    {"backbone": "resnet18"},
    {"backbone": "small", "heatmap_size": (20, 24)},
    {"backbone": "small", "tunnel_width": 3, "tunnel_features": 16, "head_hidden": 32,
     "label_hidden": 8, "command_hidden": 4},
])
@pytest.mark.parametrize("n_samples", [25, 10])
def test_fast_eval_path_other_configurations(kw, n_samples):
    net = _random_eval_net(n_samples, BRANCHES, **kw)
    _assert_fast_equals_eval(net, n_samples)


def test_fast_eval_plan_follows_weight_changes_and_train_mode():
    net = _random_eval_net(25, BRANCHES, backbone="small")
    x, cmd = torch.rand(2, 25, 18), torch.rand(2, 6)
    before = net.fast_forward(x, cmd)
    plan = net._plan
    assert net.fast_forward(x, cmd) is not None and net._plan is plan  # cached
    with torch.no_grad():  # an in-place change (as an optimiser step) invalidates the plan
        net.time.reduce[0].weight.mul_(1.5)
        net.trunk[1].running_mean.add_(0.3)
    after = net.fast_forward(x, cmd)
    assert net._plan is not plan and not torch.allclose(before, after)
    with torch.no_grad():
        torch.testing.assert_close(after, net(x, cmd), atol=1e-5, rtol=1e-5)
    net.train()  # mode changes drop the plan; the fast path is eval maths in any mode
    assert net._plan is None
    fast_in_train = net.fast_forward(x, cmd)
    net.eval()
    with torch.no_grad():
        torch.testing.assert_close(fast_in_train, net(x, cmd), atol=1e-5, rtol=1e-5)
    state = {k: v.clone() for k, v in net.state_dict().items()}
    other = _random_eval_net(25, BRANCHES, seed=1, backbone="small")
    other.fast_forward(x, cmd)
    other.load_state_dict(state)  # load_state_dict copies in place: the plan is rebuilt
    torch.testing.assert_close(other.fast_forward(x, cmd), net.fast_forward(x, cmd))


def test_fitted_fusion_predicts_through_the_fast_path_like_the_module():
    X, Y = separable(40)
    m = Fusion2025(channels=ALL, **TINY).fit(X, Y)
    p = m.predict_proba(X[:5])
    Xs = X[:5][:, :, m.channel_index_]
    with torch.no_grad():
        ref = torch.sigmoid(m.module_.eval()(*m._inputs(Xs))).double().numpy()
    np.testing.assert_allclose(p, ref, atol=1e-6)
    single = np.concatenate([m.predict_proba(X[i : i + 1]) for i in range(5)])
    np.testing.assert_allclose(single, p, atol=1e-6)


def test_default_hop_is_the_papers_stride():
    from classifiers.online import OnlineClassifier

    X, Y = separable(30)
    m = Fusion2025(channels=ALL, **{**TINY, "epochs": 1}).fit(X, Y)
    assert Fusion2025.default_hop_s == 0.1
    online = OnlineClassifier(m, 400.0, ALL)
    assert online.hop == 5 and online.hop_s == 0.1  # 5 samples at 50 Hz
    assert OnlineClassifier(m, 400.0, ALL, hop_s=0.04).hop == 2  # a given hop_s wins
