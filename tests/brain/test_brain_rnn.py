"""BrainRNN: fixed 0/1 masks, gradients everywhere they should be, initialisation, wiring, caching, export."""

from __future__ import annotations

import io
import json
import warnings

import networkx as nx
import numpy as np
import pytest
import torch

from decentral.brain import INIT_SCHEMES, BrainRNN, BrainRNNUnion, kernels
from decentral.brain.init import connectome_sigma


def random_graph(seed: int, n: int = 30, density: float = 0.15) -> np.ndarray:
    rng = np.random.default_rng(seed)
    adjacency = (rng.random((n, n)) < density) * rng.integers(5, 300, size=(n, n))
    np.fill_diagonal(adjacency, 0)
    return adjacency.astype(float)


def random_transmitters(n: int, seed: int = 0) -> list[str]:
    return list(np.random.default_rng(seed).choice(["acetylcholine", "gaba", "glutamate"], size=n))



def train_steps(net: BrainRNN, steps: int = 5, lr: float = 0.05, T: int = 6, B: int = 4) -> None:
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=0.1)
    gen = torch.Generator().manual_seed(0)
    for _ in range(steps):
        xs = torch.randn(T, B, net.n_inputs, generator=gen)
        ys, h = net.forward_sequence(xs, net.initial_state(B, gen))
        loss = ys.square().mean() - h.mean()
        opt.zero_grad()
        loss.backward()
        opt.step()


@pytest.mark.parametrize("backend", ["dense", "sparse"])
@pytest.mark.parametrize("init", INIT_SCHEMES)
def test_mask_is_the_adjacency_and_non_edges_stay_zero_through_training(backend, init):
    adjacency = random_graph(1)
    net = BrainRNN(adjacency, n_inputs=4, n_outputs=2, transmitters=random_transmitters(30), init=init,
                   backend=backend)
    expected = torch.as_tensor(adjacency > 0, dtype=torch.float32)
    assert torch.equal(net.mask, expected)
    assert set(net.mask.unique().tolist()) == {0.0, 1.0}
    # only the edges are parameters: no dense n x n weight anywhere
    assert net.edge_weight.shape == (int((adjacency > 0).sum()),)
    assert all(t.numel() < 30 * 30 for t in net.state_dict().values())
    before = net.weight_matrix().detach().clone()
    train_steps(net)
    after = net.weight_matrix().detach()
    assert torch.equal(net.mask, expected)
    assert not torch.equal(before, after)
    assert (after[expected == 0] == 0).all()
    assert (after[expected == 1] != 0).all()


def reaches_output(adjacency: np.ndarray, outputs) -> np.ndarray:
    graph = nx.DiGraph()
    graph.add_nodes_from(range(adjacency.shape[0]))
    graph.add_edges_from(zip(*np.nonzero(adjacency)))
    reach = set(int(v) for v in outputs)
    for v in outputs:
        reach |= nx.ancestors(graph, int(v))
    return np.isin(np.arange(adjacency.shape[0]), sorted(reach))


def check_gradients_reach_every_parameter(net: BrainRNN, adjacency: np.ndarray, T: int) -> None:
    gen = torch.Generator().manual_seed(0)
    xs = torch.randn(T, 8, net.n_inputs, generator=gen)
    ys, _ = net.forward_sequence(xs, net.initial_state(8, gen))
    ys.sum().backward()
    useful = reaches_output(adjacency, net.output_nodes)  # nodes that can influence an action
    dst = net.edge_index[1].numpy()
    edge_grad = net.edge_weight.grad.numpy()
    assert (edge_grad[useful[dst]] != 0).all(), "forward, skip and recurrent edges all learn"
    assert (edge_grad[~useful[dst]] == 0).all()
    assert (net.bias.grad.numpy()[useful] != 0).all()
    assert (net.input_weight.grad.numpy()[:, useful[net.input_nodes]] != 0).all()
    assert (net.readout_weight.grad != 0).all() and (net.readout_bias.grad != 0).all()


@pytest.mark.parametrize("hidden_init", ["normal", "zeros"])
@pytest.mark.parametrize("backend", ["dense", "sparse"])
def test_every_edge_bias_and_input_weight_gets_a_gradient(backend, hidden_init):
    adjacency = random_graph(2, n=40, density=0.1)
    net = BrainRNN(adjacency, n_inputs=5, n_outputs=3, init="pytorch", hidden_init=hidden_init, p_in=0.5,
                   backend=backend)
    check_gradients_reach_every_parameter(net, adjacency, T=12)


def test_every_edge_of_the_real_excerpt_gets_a_gradient(real_excerpt):
    adjacency, is_motor, _ = real_excerpt
    net = BrainRNN(adjacency, n_inputs=24, n_outputs=4, is_motor=is_motor, init="pytorch")
    check_gradients_reach_every_parameter(net, adjacency, T=16)
    # forward and skip edges are most of the graph (the report's detach() bug zeroed exactly these)
    src, dst = net.edge_index.numpy()
    assert (net.layer_of[src] < net.layer_of[dst]).mean() > 0.5


@pytest.mark.parametrize("hidden_init", ["normal", "zeros"])
@pytest.mark.parametrize("init", INIT_SCHEMES)
def test_output_depends_on_input_and_nothing_is_nan(init, hidden_init):
    adjacency = random_graph(3)
    net = BrainRNN(adjacency, n_inputs=4, n_outputs=2, transmitters=random_transmitters(30, 3), init=init,
                   hidden_init=hidden_init, backend="dense")
    gen = torch.Generator().manual_seed(1)
    xs = 10 * torch.randn(40, 6, 4, generator=gen)  # large inputs: saturating, never NaN
    h0 = net.initial_state(6, gen)
    ys, h = net.forward_sequence(xs, h0)
    (ys.square().sum() + h.sum()).backward()
    assert torch.isfinite(ys).all() and torch.isfinite(h).all()
    assert all(torch.isfinite(p.grad).all() for p in net.parameters())
    with torch.no_grad():
        a, _ = net(torch.zeros(6, 4), h0)
        b, _ = net(torch.ones(6, 4), h0)
    assert (a - b).abs().max() > 1e-4


def test_connectome_init_follows_the_report_formula():
    adjacency = random_graph(4, n=60, density=0.2)
    net = BrainRNN(adjacency, n_inputs=1, n_outputs=1, init="connectome")
    src, dst = net.edge_index.numpy()
    counts = adjacency[src, dst]
    sigma = connectome_sigma(counts, counts.max()).float()
    w = net.edge_weight.detach()
    # w ~ U([s sigma - 1, s sigma + 1]) with a random sign s
    assert (((w - sigma).abs() <= 1 + 1e-6) | ((w + sigma).abs() <= 1 + 1e-6)).all()
    assert 0.35 < (w > 0).float().mean() < 0.65
    strongest = np.argmax(counts)
    assert abs(abs(w[strongest]) - 3.0) <= 1.0 + 1e-6


def test_pytorch_init_is_bounded_by_the_in_degree():
    adjacency = random_graph(5, n=60, density=0.2)
    net = BrainRNN(adjacency, n_inputs=3, n_outputs=2, init="pytorch")
    in_degree = (adjacency > 0).sum(0)[net.edge_index[1].numpy()]
    assert (net.edge_weight.detach().abs().numpy() <= 1 / np.sqrt(in_degree) + 1e-7).all()


def test_dale_signs_come_from_the_transmitter_and_survive_training():
    adjacency = random_graph(6)
    transmitters = random_transmitters(30, 6)
    transmitters[0] = None  # missing -> "unknown" -> +1
    net = BrainRNN(adjacency, n_inputs=2, n_outputs=2, transmitters=transmitters, init="dale")
    sign_of = {"acetylcholine": 1.0, "gaba": -1.0, "glutamate": -1.0, None: 1.0}
    expected = torch.tensor([sign_of[transmitters[i]] for i in net.edge_index[0].tolist()])
    assert torch.equal(torch.sign(net.edge_weights().detach()), expected)
    train_steps(net, steps=20, lr=0.5)  # large steps push many magnitudes through zero
    w = net.edge_weights().detach()
    assert ((torch.sign(w) == expected) | (w == 0)).all()
    custom = BrainRNN(adjacency, n_inputs=2, n_outputs=2, transmitters=transmitters, init="dale",
                      dale_signs={"acetylcholine": 1, "gaba": -1, "glutamate": 1, "unknown": -1})
    assert (torch.sign(custom.edge_weights().detach()) != expected).any()
    with pytest.raises(ValueError, match="transmitters"):
        BrainRNN(adjacency, n_inputs=2, n_outputs=2, init="dale")


def test_hidden_state_initialisation_and_reset():
    net = BrainRNN(random_graph(7), n_inputs=2, n_outputs=1, hidden_init="normal")
    h = net.initial_state(2000, torch.Generator().manual_seed(0))
    assert h.shape == (2000, 30)
    assert abs(h.mean()) < 0.02 and abs(h.std() - 1) < 0.02
    assert torch.equal(h, net.initial_state(2000, torch.Generator().manual_seed(0)))
    done = torch.tensor([True, False] * 1000)
    fresh = net.reset_state(h, done, torch.Generator().manual_seed(1))
    assert torch.equal(fresh[~done], h[~done]) and not torch.equal(fresh[done], h[done])
    zeros = BrainRNN(random_graph(7), n_inputs=2, n_outputs=1, hidden_init="zeros")
    assert (zeros.initial_state(3) == 0).all()
    assert (zeros.reset_state(torch.ones(3, 30), torch.tensor([True, False, True])).sum(1) == torch.tensor(
        [0.0, 30.0, 0.0])).all()


def test_input_and_output_node_choice():
    adjacency = random_graph(8, n=40)
    is_motor = np.zeros(40, dtype=bool)
    is_motor[-6:] = True
    net = BrainRNN(adjacency, n_inputs=3, n_outputs=2, is_motor=is_motor, p_in=0.25, seed=3)
    assert net.output_nodes.tolist() == list(range(34, 40))  # default readout: the motor neurons
    assert len(net.input_nodes) == round(0.25 * 34) and not set(net.input_nodes) & set(net.output_nodes)
    again = BrainRNN(adjacency, n_inputs=3, n_outputs=2, is_motor=is_motor, p_in=0.25, seed=3)
    other = BrainRNN(adjacency, n_inputs=3, n_outputs=2, is_motor=is_motor, p_in=0.25, seed=4)
    assert again.input_nodes.tolist() == net.input_nodes.tolist() != other.input_nodes.tolist()
    named = BrainRNN(adjacency, n_inputs=3, n_outputs=2, input_nodes=[5, 1], output_nodes=[7])
    assert named.input_nodes.tolist() == [5, 1] and named.output_nodes.tolist() == [7]
    plain = BrainRNN(adjacency, n_inputs=3, n_outputs=2)
    assert plain.output_nodes.tolist() == plain.layers[-1].tolist()  # no motor neurons: the last layer
    # a coordination net: no observation, no action, driven only from outside
    silent = BrainRNN(adjacency, n_inputs=0, n_outputs=0)
    y, h = silent(torch.zeros(4, 0), silent.initial_state(4), node_drive=torch.randn(4, 40))
    assert y.shape == (4, 0) and h.shape == (4, 40)
    with pytest.raises(ValueError):
        net(torch.zeros(4, 2), net.initial_state(4))


def test_wiring_rebuilds_the_same_network():
    adjacency = random_graph(9)
    net = BrainRNN(adjacency, n_inputs=3, n_outputs=2, transmitters=random_transmitters(30, 9), init="dale",
                   coloring="random_sequential", seed=5, name="joint0")
    train_steps(net, steps=2)
    wiring = json.loads(json.dumps(net.wiring()))  # JSON-serialisable, as a checkpoint stores it
    rebuilt = BrainRNN.from_wiring(wiring)
    rebuilt.load_state_dict(net.state_dict())
    assert [a.tolist() for a in rebuilt.layers] == [a.tolist() for a in net.layers]
    assert rebuilt.input_nodes.tolist() == net.input_nodes.tolist()
    x, h = torch.randn(5, 3), net.initial_state(5)
    with torch.no_grad():
        for a, b in zip(net(x, h), rebuilt(x, h)):
            torch.testing.assert_close(a, b, rtol=0, atol=0)
    union = BrainRNNUnion([net, BrainRNN(random_graph(10, n=8), n_inputs=0, n_outputs=0)], [(0, 1, 1, 2, 30.0)])
    again = BrainRNNUnion.from_wiring(json.loads(json.dumps(union.wiring())))
    again.load_state_dict(union.state_dict())
    h = union.initial_state(5)
    with torch.no_grad():
        torch.testing.assert_close(union([x, torch.zeros(5, 0)], h)[1], again([x, torch.zeros(5, 0)], h)[1])


def test_inference_cache_follows_parameter_updates():
    net = BrainRNN(random_graph(11), n_inputs=3, n_outputs=2)
    x, h = torch.randn(4, 3), net.initial_state(4)
    with torch.no_grad():
        before, _ = net(x, h)
    train_steps(net, steps=1)
    with torch.no_grad():
        after, _ = net(x, h)
    expected, _ = net(x, h)  # with autograd: no cache
    assert not torch.allclose(before, after)
    torch.testing.assert_close(after, expected.detach())
    state = {k: torch.zeros_like(v) for k, v in net.state_dict().items()}
    net.load_state_dict(state)
    with torch.no_grad():
        assert (net(x, h)[0] == 0).all()


@pytest.mark.parametrize("backend", ["dense", "sparse"])
def test_one_tick_exports_with_torch_jit_trace(backend):
    net = BrainRNN(random_graph(12), n_inputs=3, n_outputs=2, backend=backend)
    x, h = torch.randn(4, 3), net.initial_state(4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        traced = torch.jit.trace(net, (x, h))
        buffer = io.BytesIO()
        torch.jit.save(traced, buffer)
        buffer.seek(0)
        loaded = torch.jit.load(buffer)
    x2, h2 = torch.randn(7, 3), net.initial_state(7)  # another batch size
    with torch.no_grad():
        for got, want in zip(loaded(x2, h2), net(x2, h2)):
            torch.testing.assert_close(got, want)
    y, _ = traced(x2, h2)
    y.sum().backward()  # the trace records ordinary differentiable ops on the parameters
    assert net.edge_weight.grad is not None and net.edge_weight.grad.abs().sum() > 0


def test_real_excerpt_builds_with_every_init(real_excerpt):
    adjacency, is_motor, transmitters = real_excerpt
    for init in INIT_SCHEMES:
        net = BrainRNN(adjacency, n_inputs=24, n_outputs=4, is_motor=is_motor, transmitters=transmitters, init=init)
        assert (net.n_nodes, net.n_edges) == (143, 1624)
        assert net.output_nodes.tolist() == np.flatnonzero(is_motor).tolist()
        with torch.no_grad():
            y, h = net(torch.randn(16, 24), net.initial_state(16))
        assert y.shape == (16, 4) and torch.isfinite(h).all()


def test_kernels_are_compiled_and_equal_their_python_source(monkeypatch):
    """The TorchScript kernels (a silent fallback would cost speed) give what the plain Python gives."""
    for name in ("tick_into", "seq_forward", "seq_backward"):
        assert isinstance(kernels.scripted(name), torch.jit.ScriptFunction)
    net = BrainRNN(random_graph(13), n_inputs=3, n_outputs=2, init="pytorch")
    xs, h0 = torch.randn(5, 4, 3), net.initial_state(4)

    def run():
        net.zero_grad()
        ys, h = net.forward_sequence(xs, h0)
        (ys.square().sum() + h.sum()).backward()
        with torch.no_grad():
            y1, h1 = net(xs[0], h0)
        return [ys.detach(), h.detach(), y1, h1] + [p.grad.clone() for p in net.parameters()]

    compiled = run()
    monkeypatch.setattr(kernels, "_SCRIPTED", {"tick_into": kernels.tick_into, "seq_forward": kernels.seq_forward,
                                               "seq_backward": kernels.seq_backward})
    net.core.jit_inference = False
    for a, b in zip(run(), compiled):
        torch.testing.assert_close(a, b)
