"""The fused C++ tick (decentral/brain/fused.py) against the pure-PyTorch path it replaces, which stays the reference.

Forward and gradients agree to 1e-6 in float64 (float32: to float rounding) on the default controller, the real
143-neuron excerpt and a large-selection controller (configs/large_selection.yaml's selection on a small synthetic
MANC), with a lesion (silenced coordination edges) and a frozen member network. The build falls back to the
pure-PyTorch path, with one warning line, without a compiler or when the build fails, and DECENTRAL_FUSED=0 forces
that path; the compiled library is cached and reused.
"""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest
import torch

from decentral.brain import BrainRNN, BrainRNNUnion, fused
from decentral.config import load_config
from decentral.evaluation.lesions import zeroed_delayed_edges
from decentral.runners.train_runner import DecentralRunner

# Every test but the fallback's needs the built kernel (a machine without a compiler runs only the fallback's).
needs_kernel = pytest.mark.skipif(not fused.available(), reason=f"fused kernel not built: {fused.failure()}")

TINY = ["env.num_envs=4", "ppo.num_steps_per_env=8", "run.progress=false"]


def controller_union(config, overrides=()) -> BrainRNNUnion:
    runner = DecentralRunner(load_config(config, TINY + list(overrides)), run_dir=None)
    return copy.deepcopy(runner.alg.actor.union)  # (a deep copy: the pickled core rebuilds its kernel plan)


@pytest.fixture(scope="module")
def default_union() -> BrainRNNUnion:
    return controller_union(None)


@pytest.fixture(scope="module")
def bilateral_union() -> BrainRNNUnion:
    return controller_union("configs/bilateral.yaml")


@pytest.fixture(scope="module")
def large_selection_union(tmp_path_factory) -> BrainRNNUnion:
    from decentral.connectome.synthetic_scaled import write_scaled_connectome

    folder = tmp_path_factory.mktemp("manc_small")
    write_scaled_connectome(folder, scale=0.05, seed=0)
    return controller_union("configs/large_selection.yaml", [f"connectome.source={folder}"])


def union_inputs(union: BrainRNNUnion, T: int, B: int, dtype, seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    xs = [torch.randn(T, B, k, generator=gen, dtype=dtype, requires_grad=True) for k in union.n_inputs]
    h0 = torch.randn(B, union.hidden_size, generator=gen, dtype=dtype, requires_grad=True)
    return xs, h0


def run_both(model, inputs, loss_of, dtype):
    """(outputs, gradients) of the pure-PyTorch and the fused path; gradients over the trainable parameters and the
    differentiable inputs. Also checks that each path really ran as asked."""
    calls = {"n": 0}
    forward = fused.forward

    def counted(*args):
        calls["n"] += 1
        return forward(*args)

    results = []
    for use_fused in (False, True):
        model.core.use_fused = use_fused
        calls["n"] = 0
        fused.forward, saved = counted, fused.forward
        try:
            outs = loss_of(model, *inputs)
        finally:
            fused.forward = saved
        assert (calls["n"] > 0) == use_fused
        leaves = [p for p in model.parameters() if p.requires_grad]
        leaves += [t for t in _flat(inputs) if t.requires_grad]
        grads = torch.autograd.grad(outs[-1], leaves)
        results.append(([o.detach() for o in outs[:-1]], grads))
    model.core.use_fused = True
    return results


def _flat(inputs):
    for x in inputs:
        yield from (x if isinstance(x, list) else [x])


def sequence_loss(union, xs, h0):
    ys, h_T = union.forward_sequence(xs, h0)
    y = torch.cat(ys, -1)
    weights = torch.linspace(-1, 1, y.numel(), dtype=y.dtype).view(y.shape)
    return y, h_T, (y * weights).sum() + h_T.sin().sum()


def tick_loss(union, xs, h0):
    """Tick by tick through `forward` (the rollout's call), with autograd."""
    h, ys = h0, []
    for t in range(xs[0].shape[0]):
        y, h = union([x[t] for x in xs], h)
        ys.append(torch.cat(y, -1))
    y = torch.stack(ys)
    return y, h, (y.cos()).sum() + h.square().sum()


def assert_same(results, tol):
    (out_a, grad_a), (out_b, grad_b) = results
    for a, b in zip(out_a + list(grad_a), out_b + list(grad_b)):
        scale = max(1.0, a.abs().max().item()) if a.numel() else 1.0
        torch.testing.assert_close(b, a, rtol=0, atol=tol * scale)


@needs_kernel
@pytest.mark.parametrize("loss", [sequence_loss, tick_loss], ids=["sequence", "tick"])
def test_default_controller_fused_equals_pure_pytorch(default_union, loss):
    union = copy.deepcopy(default_union).double()
    results = run_both(union, union_inputs(union, T=8, B=5, dtype=torch.float64), loss, torch.float64)
    assert_same(results, 1e-6)
    assert all(g.abs().sum() > 0 for g in results[1][1] if g.numel())  # every gradient is really there


@needs_kernel
def test_bilateral_controller_with_shared_nets_and_tied_edges_fused_equals_pure_pytorch(bilateral_union):
    union = copy.deepcopy(bilateral_union).double()
    assert union.tied and len({id(net) for net in union.nets}) < len(union.nets)  # twins share modules and edges
    results = run_both(union, union_inputs(union, T=6, B=4, dtype=torch.float64, seed=6), sequence_loss,
                       torch.float64)
    assert_same(results, 1e-6)


@needs_kernel
def test_default_controller_in_float32_agrees_to_float_rounding(default_union):
    union = copy.deepcopy(default_union)
    assert union.delayed_weight.dtype == torch.float32
    results = run_both(union, union_inputs(union, T=8, B=64, dtype=torch.float32), sequence_loss, torch.float32)
    assert_same(results, 1e-4)


@needs_kernel
def test_lesion_and_frozen_member_fused_equals_pure_pytorch(default_union):
    union = copy.deepcopy(default_union).double()
    coordination = len(union.nets) - 1
    edges = np.asarray(union.delayed_edges)
    silenced = (edges[:, 0] == coordination) & (edges[:, 2] != coordination)
    assert silenced.any()
    union.nets[1].requires_grad_(False)  # a frozen agent: no gradient, and the others unchanged
    with zeroed_delayed_edges(union, silenced):
        results = run_both(union, union_inputs(union, T=6, B=4, dtype=torch.float64, seed=1), sequence_loss,
                           torch.float64)
        assert_same(results, 1e-6)
        # the lesion really is in both: the silenced edges read zero weights
        assert (union.delayed_weights()[torch.as_tensor(silenced)] == 0).all()
    n_trainable = sum(p.requires_grad for p in union.parameters())
    assert len(results[1][1]) == n_trainable + len(union.nets) + 1  # + the inputs and h0


@needs_kernel
def test_rollout_tick_without_autograd_equals_pure_pytorch(default_union):
    union = copy.deepcopy(default_union)
    gen = torch.Generator().manual_seed(2)
    x = [torch.randn(16, k, generator=gen) for k in union.n_inputs]
    h = union.initial_state(16, gen)
    out = []
    with torch.inference_mode():
        for use_fused in (False, True):
            union.core.use_fused = use_fused
            hs, ht = [], h
            for _ in range(20):
                y, ht = union(x, ht)
                hs.append(torch.cat([*y, ht], 1))
            out.append(torch.stack(hs))
        # and the cache of values follows a parameter update (as the optimiser's step makes one)
        union.nets[0].bias.add_(0.5)
        union.core.use_fused = True
        after = union(x, h)[1]
        union.core.use_fused = False
        expected = union(x, h)[1]
    torch.testing.assert_close(out[1], out[0], rtol=0, atol=1e-5)
    torch.testing.assert_close(after, expected, rtol=0, atol=1e-5)


@needs_kernel
def test_real_excerpt_fused_equals_pure_pytorch(real_excerpt):
    adjacency, is_motor, transmitters = real_excerpt
    for activation, init in (("tanh", "dale"), ("sigmoid", "connectome"), ("relu", "pytorch")):
        net = BrainRNN(adjacency, n_inputs=5, n_outputs=2, is_motor=is_motor, transmitters=transmitters,
                       init=init, activation=activation, seed=3).double()
        gen = torch.Generator().manual_seed(4)
        xs = torch.randn(7, 3, 5, generator=gen, dtype=torch.float64, requires_grad=True)
        drives = torch.randn(7, 3, net.n_nodes, generator=gen, dtype=torch.float64, requires_grad=True)
        h0 = net.initial_state(3, gen).requires_grad_()

        def loss(model, xs, h0, drives):
            ys, h_T = model.forward_sequence(xs, h0, drives)
            return ys, h_T, ys.square().sum() + (h_T * h_T.detach().sign()).sum()

        assert_same(run_both(net, (xs, h0, drives), loss, torch.float64), 1e-6)


@needs_kernel
@pytest.mark.parametrize("backend", ["sparse", "dense"])
def test_large_selection_controller_fused_equals_pure_pytorch(large_selection_union, backend):
    # At this scale the selection has ~140 neurons, under "auto"'s sparse threshold; the full one (~2,760) runs on
    # the sparse backend, so the pure-PyTorch path is compared on that backend too.
    union = BrainRNNUnion.from_wiring({**large_selection_union.wiring(), "backend": backend})
    union.load_state_dict(large_selection_union.state_dict())
    union = union.double()
    assert union.core.backend == backend
    results = run_both(union, union_inputs(union, T=5, B=6, dtype=torch.float64, seed=5), sequence_loss,
                       torch.float64)
    assert_same(results, 1e-6)


# ---------------------------------------------------------------------------------------------------------------
# Build and fallback. (The tests reuse the library the session built: none compiles it again.)
@pytest.fixture
def reloaded(monkeypatch):
    """The loader as on first use in a new process; restored (and the library reloaded) afterwards."""
    fused._reset_for_tests()
    yield
    monkeypatch.undo()
    fused._reset_for_tests()  # the next use loads the library as before (or warns again where there is none)


@needs_kernel
def test_switch_forces_the_pure_pytorch_path_with_the_same_numbers(default_union, reloaded, monkeypatch):
    union = copy.deepcopy(default_union)
    xs, h0 = union_inputs(union, T=4, B=3, dtype=torch.float32)
    with torch.no_grad():
        fused_out = union.forward_sequence(xs, h0)[1]
    monkeypatch.setenv("DECENTRAL_FUSED", "0")
    fused._reset_for_tests()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # switched off on purpose: no warning
        assert fused.library() is None
    assert not union.core.fused_ready(union.delayed_weight, h0, xs[0])
    with torch.no_grad():
        pure_out = union.forward_sequence(xs, h0)[1]
    torch.testing.assert_close(pure_out, fused_out, rtol=0, atol=1e-5)


@pytest.mark.parametrize("compiler", [None, "/bin/false"], ids=["no compiler", "build fails"])
def test_without_a_working_compiler_one_warning_line_and_the_pure_pytorch_path(default_union, reloaded,
                                                                            monkeypatch, tmp_path, compiler):
    monkeypatch.setenv("DECENTRAL_CACHE_DIR", str(tmp_path))  # an empty cache: nothing to load
    monkeypatch.setattr(fused, "_compiler", lambda: compiler)
    with pytest.warns(RuntimeWarning) as record:
        assert fused.library() is None
        assert fused.library() is None  # asked again: no second warning
    assert len(record) == 1
    message = str(record[0].message)
    assert "\n" not in message and "pure-PyTorch" in message and "DECENTRAL_FUSED=0" in message
    assert ("no C++ compiler" in message) if compiler is None else ("could not build" in message)
    assert not list(tmp_path.glob("fused-*/*.so"))  # a failed build leaves nothing to load next time
    union = copy.deepcopy(default_union)
    xs, h0 = union_inputs(union, T=3, B=2, dtype=torch.float32)
    ys, h_T = union.forward_sequence(xs, h0)  # runs, on the pure-PyTorch path
    assert torch.isfinite(h_T).all()


@needs_kernel
def test_the_build_is_cached_and_reused(reloaded, monkeypatch):
    def no_compiling(*args, **kwargs):
        raise AssertionError("compiled again")

    monkeypatch.setattr(fused.subprocess, "run", no_compiling)
    lib = fused.library()
    assert lib is not None
    assert str(fused.cache_dir()) in lib._name and lib._name.endswith("libdecentral_fused.so")


@needs_kernel
def test_one_update_from_the_same_rollout_gives_the_same_losses():
    from decentral.brain.core import LayeredCore

    runner = DecentralRunner(load_config(None, ["env.num_envs=4", "ppo.num_steps_per_env=16", "ppo.num_mini_batches=2",
                                               "ppo.num_learning_epochs=2", "run.progress=false"]), run_dir=None)
    runner.alg.train_mode()
    runner.apply_phase(10**9)  # every agent learns
    pure = copy.deepcopy(runner.alg)
    cores = [m for m in pure.actor.modules() if isinstance(m, LayeredCore)]
    assert cores
    for core in cores:
        core.use_fused = False
    obs = runner.env.get_observations()
    with torch.inference_mode():
        for _ in range(16):
            actions = runner.alg.act(obs)
            obs, rewards, dones, extras = runner.env.step(actions)
            runner.alg.process_env_step(obs, rewards, dones, extras)
        runner.alg.compute_returns(obs)
    pure.storage = copy.deepcopy(runner.alg.storage)
    fused_losses, pure_losses = runner.alg.update(), pure.update()
    assert fused_losses.keys() == pure_losses.keys()
    for key in fused_losses:
        torch.testing.assert_close(float(fused_losses[key]), float(pure_losses[key]), rtol=1e-5, atol=1e-7)
    for a, b in zip(runner.alg.actor.parameters(), pure.actor.parameters()):  # and the same step
        torch.testing.assert_close(a, b, rtol=0, atol=1e-5)
