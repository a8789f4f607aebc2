"""The layered update against a slow, obviously-correct node-by-node reference, tick for tick.

The reference below is written straight from the update rule (report 3.1.2): layers in order; node j of layer
i sums bias, input, drive, and W[m, j] times the *current-tick* value of m when m's layer is before i, else
m's *previous-tick* value. It also gives reference gradients (plain autograd through it), against which the
hand-written backward pass is checked; `gradcheck` checks that backward against finite differences.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from decentral.brain import BrainRNN, BrainRNNUnion
from decentral.brain.core import _LayeredSequence

ACTS = {"tanh": torch.tanh, "sigmoid": torch.sigmoid, "relu": torch.relu, "identity": lambda a: a}


def random_graph(rng: np.random.Generator, n: int, density: float = 0.3, self_loops: bool = True) -> np.ndarray:
    adjacency = (rng.random((n, n)) < density) * rng.integers(5, 200, size=(n, n))
    if not self_loops:
        np.fill_diagonal(adjacency, 0)
    return adjacency.astype(float)


def random_net(seed: int, backend: str = "dense", activation: str = "tanh", n: int | None = None,
               n_inputs: int = 3, n_outputs: int = 2, init: str = "pytorch", **kwargs) -> BrainRNN:
    rng = np.random.default_rng(seed)
    n = n or int(rng.integers(4, 14))
    is_motor = rng.random(n) < 0.3
    transmitters = list(rng.choice(["acetylcholine", "gaba", "glutamate", ""], size=n))
    net = BrainRNN(random_graph(rng, n), n_inputs=n_inputs, n_outputs=n_outputs, is_motor=is_motor,
                   transmitters=transmitters, init=init, activation=activation, seed=seed, backend=backend,
                   **kwargs)
    return net.double()


def reference_tick(net: BrainRNN, x, h, drive=None):
    """One tick, node by node (slow on purpose)."""
    n = net.n_nodes
    W = net.weight_matrix()
    adjacency = net.adjacency
    layer_of = net.layer_of
    U = x.new_zeros(net.n_inputs, n)
    if net.n_inputs:
        U[:, torch.as_tensor(net.input_nodes)] = net.input_weight
    act = ACTS[net.activation]
    new = [None] * n
    for layer in net.layers:
        for j in layer:
            pre = net.bias[j] + x @ U[:, j]
            if drive is not None:
                pre = pre + drive[:, j]
            for m in range(n):
                if adjacency[m, j] > 0:
                    source = new[m] if layer_of[m] < layer_of[j] else h[:, m]
                    pre = pre + W[m, j] * source
            new[j] = act(pre)
    h_new = torch.stack(new, 1)
    y = h_new[:, torch.as_tensor(net.output_nodes, dtype=torch.long)] @ net.readout_weight.t() + net.readout_bias
    return y, h_new


def reference_union_tick(union: BrainRNNUnion, xs, h):
    """Each member's reference tick, with the delayed edges as drive computed from the previous state."""
    states = [union.net_state(h, k) for k in range(len(union.nets))]
    drives = [torch.zeros_like(s) for s in states]
    weights = union.delayed_weights()
    for e, (a, i, b, j, _) in enumerate(union.delayed_edges):
        drives[b] = drives[b] + torch.nn.functional.one_hot(torch.tensor(j), union.nets[b].n_nodes).to(h) \
            * (weights[e] * states[a][:, i]).unsqueeze(1)
    outs = [reference_tick(net, xs[k], states[k], drives[k]) for k, net in enumerate(union.nets)]
    return [y for y, _ in outs], torch.cat([s for _, s in outs], 1)


@pytest.mark.parametrize("backend", ["dense", "sparse"])
@pytest.mark.parametrize("seed", range(4))
def test_every_path_matches_the_reference_tick_for_tick(seed, backend):
    activation = ["tanh", "sigmoid", "relu", "identity"][seed]
    net = random_net(seed, backend, activation)
    gen = torch.Generator().manual_seed(seed)
    B, T = 3, 6
    xs = torch.randn(T, B, net.n_inputs, generator=gen, dtype=torch.float64)
    drives = torch.randn(T, B, net.n_nodes, generator=gen, dtype=torch.float64)
    h0 = net.initial_state(B, gen)
    with torch.no_grad():
        h_ref, ref = h0, []
        for t in range(T):
            y, h_ref = reference_tick(net, xs[t], h_ref, drives[t])
            ref.append((y, h_ref))
        # inference path (traced / scripted in-place kernel), called tick by tick, more than the JIT's warm-up
        for _ in range(3):
            h = h0
            for t in range(T):
                y, h = net(xs[t], h, drives[t])
                torch.testing.assert_close(y, ref[t][0], rtol=1e-10, atol=1e-10)
                torch.testing.assert_close(h, ref[t][1], rtol=1e-10, atol=1e-10)
        ys, h_T = net.forward_sequence(xs, h0, drives)
        torch.testing.assert_close(ys, torch.stack([y for y, _ in ref]), rtol=1e-10, atol=1e-10)
        torch.testing.assert_close(h_T, ref[-1][1], rtol=1e-10, atol=1e-10)
    # training paths: custom autograd Function, and plain autograd
    for manual in (True, False):
        net.manual_backward = manual
        ys, h_T = net.forward_sequence(xs, h0, drives)
        torch.testing.assert_close(ys.detach(), torch.stack([y for y, _ in ref]), rtol=1e-10, atol=1e-10)
        h = h0
        for t in range(T):
            y, h = net(xs[t], h, drives[t])
            torch.testing.assert_close(y.detach(), ref[t][0], rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("backend", ["dense", "sparse"])
@pytest.mark.parametrize("init", ["pytorch", "dale"])
def test_hand_written_backward_equals_autograd_through_the_reference(backend, init):
    net = random_net(7, backend, "tanh", n=10, init=init)
    gen = torch.Generator().manual_seed(0)
    B, T = 4, 5
    xs = torch.randn(T, B, net.n_inputs, generator=gen, dtype=torch.float64, requires_grad=True)
    drives = torch.randn(T, B, net.n_nodes, generator=gen, dtype=torch.float64, requires_grad=True)
    h0 = net.initial_state(B, gen).requires_grad_()
    target = torch.randn(T, B, net.n_outputs, generator=gen, dtype=torch.float64)

    def grads(run):
        net.zero_grad()
        for t in (xs, drives, h0):
            t.grad = None
        ys, h_T = run()
        ((ys - target).square().sum() + h_T.sin().sum()).backward()
        return [p.grad.clone() for p in net.parameters()] + [xs.grad.clone(), drives.grad.clone(), h0.grad.clone()]

    def reference():
        h, ys = h0, []
        for t in range(T):
            y, h = reference_tick(net, xs[t], h, drives[t])
            ys.append(y)
        return torch.stack(ys), h

    def per_tick():
        h, ys = h0, []
        for t in range(T):
            y, h = net(xs[t], h, drives[t])
            ys.append(y)
        return torch.stack(ys), h

    expected = grads(reference)
    for run in (lambda: net.forward_sequence(xs, h0, drives), per_tick):
        for got, want in zip(grads(run), expected):
            torch.testing.assert_close(got, want, rtol=1e-9, atol=1e-11)


@pytest.mark.parametrize("backend", ["dense", "sparse"])
def test_backward_passes_gradcheck(backend):
    net = random_net(3, backend, "tanh", n=7, n_inputs=2, n_outputs=2)
    gen = torch.Generator().manual_seed(1)
    xs = torch.randn(3, 2, 2, generator=gen, dtype=torch.float64, requires_grad=True)
    drives = torch.randn(3, 2, net.n_nodes, generator=gen, dtype=torch.float64, requires_grad=True)
    h0 = torch.randn(2, net.n_nodes, generator=gen, dtype=torch.float64, requires_grad=True)
    values = net.values().detach().requires_grad_()
    assert torch.autograd.gradcheck(lambda *a: _LayeredSequence.apply(net.core, *a), (xs, h0, drives, values))


def make_union(backend: str, delayed: bool, init: str = "pytorch"):
    nets = [random_net(10 + k, "dense", "tanh", n=int(n), n_inputs=int(i), n_outputs=int(o), init=init)
            for k, (n, i, o) in enumerate([(9, 3, 1), (6, 2, 2), (12, 0, 0)])]
    edges = None
    if delayed:
        rng = np.random.default_rng(5)
        pairs = set()
        while len(pairs) < 12:
            a, b = (int(v) for v in rng.integers(0, 3, size=2))
            if a == b:
                continue
            pairs.add((a, int(rng.integers(nets[a].n_nodes)), b, int(rng.integers(nets[b].n_nodes))))
        edges = [(*p, float(rng.integers(5, 100))) for p in sorted(pairs)]
    return BrainRNNUnion(nets, edges, backend=backend).double()


@pytest.mark.parametrize("backend", ["dense", "sparse"])
def test_union_without_delayed_edges_equals_the_nets_one_by_one(backend):
    union = make_union(backend, delayed=False)
    gen = torch.Generator().manual_seed(2)
    B, T = 3, 5
    xs = [torch.randn(T, B, net.n_inputs, generator=gen, dtype=torch.float64) for net in union.nets]
    h0 = union.initial_state(B, gen)
    targets = [torch.randn(T, B, net.n_outputs, generator=gen, dtype=torch.float64) for net in union.nets]

    def loss(ys):
        return sum((y - t).square().sum() for y, t in zip(ys, targets))

    # one by one (each net's own path) ...
    union.zero_grad()
    sep_y, sep_h = [], []
    for k, net in enumerate(union.nets):
        ys, h = net.forward_sequence(xs[k], union.net_state(h0, k))
        sep_y.append(ys)
        sep_h.append(h)
    loss(sep_y).backward()
    sep_grads = [p.grad.clone() for p in union.nets.parameters()]
    # ... against one block-structured pass per tick, in every mode
    union.zero_grad()
    ys, h_T = union.forward_sequence(xs, h0)
    loss(ys).backward()
    torch.testing.assert_close(h_T, torch.cat(sep_h, 1))
    for a, b in zip(ys, sep_y):
        torch.testing.assert_close(a, b)
    for a, b in zip([p.grad for p in union.nets.parameters()], sep_grads, strict=True):
        torch.testing.assert_close(a, b)
    with torch.no_grad():
        for _ in range(3):
            h = h0
            for t in range(T):
                y, h = union([x[t] for x in xs], h)
                for k in range(3):
                    torch.testing.assert_close(y[k], sep_y[k][t])
        torch.testing.assert_close(h, torch.cat(sep_h, 1))


@pytest.mark.parametrize("backend", ["dense", "sparse"])
@pytest.mark.parametrize("init", ["pytorch", "dale"])
def test_union_with_delayed_edges_matches_the_reference(backend, init):
    union = make_union(backend, delayed=True, init=init)
    gen = torch.Generator().manual_seed(3)
    B, T = 2, 5
    xs = [torch.randn(T, B, net.n_inputs, generator=gen, dtype=torch.float64) for net in union.nets]
    h0 = union.initial_state(B, gen)

    def loss(ys, h):
        return sum(y.sin().square().sum() for y in ys) + h.sin().sum()

    def reference():
        h, ys = h0, []
        for t in range(T):
            y, h = reference_union_tick(union, [x[t] for x in xs], h)
            ys.append(y)
        return [torch.stack([y[k] for y in ys]) for k in range(3)], h

    ref_y, ref_h = reference()
    loss(ref_y, ref_h).backward()
    ref_grads = [torch.zeros_like(p) if p.grad is None else p.grad.clone() for p in union.parameters()]
    assert union.delayed_weight.grad.abs().sum() > 0
    union.zero_grad()
    ys, h_T = union.forward_sequence(xs, h0)
    loss(ys, h_T).backward()
    torch.testing.assert_close(h_T, ref_h.detach())
    for a, b in zip(ys, ref_y):
        torch.testing.assert_close(a, b.detach())
    for a, b in zip([p.grad for p in union.parameters()], ref_grads):
        torch.testing.assert_close(a, b)
    with torch.no_grad():
        h = h0
        for t in range(T):
            y, h = union([x[t] for x in xs], h)
        torch.testing.assert_close(h, ref_h)
    if init == "dale":  # delayed edges take the sign of their source neuron's transmitter
        w = union.delayed_weights().detach()
        for e, (a, i, *_rest) in enumerate(union.delayed_edges):
            expected = -1.0 if union.nets[a].transmitters[i] in ("gaba", "glutamate") else 1.0
            assert torch.sign(w[e]) == expected


def test_frozen_member_gets_no_gradient_and_the_others_do():
    union = make_union("dense", delayed=True)
    union.nets[1].requires_grad_(False)
    xs = [torch.randn(4, 2, net.n_inputs, dtype=torch.float64) for net in union.nets]
    ys, _ = union.forward_sequence(xs, union.initial_state(2))
    (ys[0].sum() + ys[1].sum()).backward()
    assert all(p.grad is None for p in union.nets[1].parameters())
    assert union.nets[0].edge_weight.grad.abs().sum() > 0
    assert union.delayed_weight.grad.abs().sum() > 0


def test_the_training_pass_holds_large_sparse_blocks_as_csr_with_the_same_values_and_gradients():
    # 80 nodes at 4% density: R (80 x 80) is large and sparse enough for CSR, the small forward blocks are not.
    rng = np.random.default_rng(11)
    adjacency = (rng.random((80, 80)) < 0.04) * rng.integers(5, 200, size=(80, 80))
    net = BrainRNN(adjacency.astype(float), n_inputs=3, n_outputs=2, is_motor=rng.random(80) < 0.2,
                   seed=11, backend="dense").double()
    choice = net.core.sequence_csr
    assert choice[0] and not all(choice), choice  # R as CSR, at least one forward block dense
    gen = torch.Generator().manual_seed(5)
    B, T = 4, 6
    xs = torch.randn(T, B, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    h0 = net.initial_state(B, gen).requires_grad_()

    def run(blocks_as_csr):
        net.core.sequence_csr = blocks_as_csr
        net.zero_grad()
        xs.grad = h0.grad = None
        ys, h_T = net.forward_sequence(xs, h0)
        (ys.sin().sum() + h_T.square().sum()).backward()
        return [ys.detach(), h_T.detach()] + [p.grad.clone() for p in net.parameters()] + [xs.grad, h0.grad]

    ref_h, ref_ys = h0.detach(), []
    with torch.no_grad():
        for t in range(T):
            y, ref_h = reference_tick(net, xs[t].detach(), ref_h)
            ref_ys.append(y)
    got = {name: run(csr) for name, csr in
           (("chosen", list(choice)), ("all dense", [False] * len(choice)), ("all csr", [True] * len(choice)))}
    torch.testing.assert_close(got["chosen"][0], torch.stack(ref_ys), rtol=1e-10, atol=1e-10)
    torch.testing.assert_close(got["chosen"][1], ref_h, rtol=1e-10, atol=1e-10)
    for other in ("all dense", "all csr"):
        for a, b in zip(got["chosen"], got[other], strict=True):
            torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)


def test_the_backward_reads_the_blocks_as_its_forward_held_them_even_if_the_choice_changes_in_between():
    rng = np.random.default_rng(11)
    adjacency = (rng.random((80, 80)) < 0.04) * rng.integers(5, 200, size=(80, 80))
    net = BrainRNN(adjacency.astype(float), n_inputs=3, n_outputs=2, is_motor=rng.random(80) < 0.2,
                   seed=11, backend="dense").double()
    choice = list(net.core.sequence_csr)
    xs = torch.randn(5, 3, 3, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    h0 = net.initial_state(3, torch.Generator().manual_seed(3))

    def gradients(flip_before_backward):
        net.core.sequence_csr = list(choice)
        net.zero_grad()
        ys, h_T = net.forward_sequence(xs, h0)
        if flip_before_backward:  # e.g. another forward pass re-chose the layout
            net.core.sequence_csr = [not csr for csr in choice]
        (ys.sin().sum() + h_T.square().sum()).backward()
        return [p.grad.clone() for p in net.parameters()]

    for a, b in zip(gradients(False), gradients(True), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)
    net.core.sequence_csr = choice


def test_sparse_backend_holds_every_block_as_csr_in_the_training_pass():
    net = random_net(2, "sparse", n=12)
    assert all(net.core.sequence_csr)
