"""The report's sanity task (3.2.1 / 4.1): an 8-node BrainRNN predicts sin((n+1) w dt) from sin(n w dt).

One value of sin(theta) does not say whether the sine is rising or falling, so any memoryless predictor (an
MLP of the current input) has a mean squared error of at least sin(w dt)^2 / 2 on this task (0.115 for
w dt = 0.5): its best guess is sin(theta) cos(w dt). A recurrent network can recall the previous input and
get far below that. The BrainRNN here has forward, skip and recurrent edges like the report's Fig. 2, and an
MLP with the same number of connections is trained beside it for comparison.
"""

from __future__ import annotations

import numpy as np
import torch

from decentral.brain import BrainRNN

DELTA = 0.5  # w dt
MEMORYLESS_FLOOR = np.sin(DELTA) ** 2 / 2
BRAIN_BOUND = 0.01  # the error bound the test asserts for the BrainRNN (test-set MSE)
WARM_UP = 5  # ticks excluded from the loss while the N(0, 1) initial state washes out

EDGES = [(0, 2), (1, 2), (1, 3), (2, 4), (3, 4), (3, 5), (4, 6), (5, 6), (5, 7), (6, 7),  # forward
         (0, 5), (2, 6),  # skip
         (6, 0), (7, 1), (4, 2), (7, 3)]  # recurrent


def sine_batch(generator: torch.Generator, batch: int, steps: int):
    """Inputs sin(theta + n delta) and targets sin(theta + (n + 1) delta), (T, B, 1), random phase theta."""
    theta = 2 * np.pi * torch.rand(batch, 1, generator=generator)
    s = torch.sin(theta + DELTA * torch.arange(steps + 1))
    return s[:, :-1].t().unsqueeze(-1), s[:, 1:].t().unsqueeze(-1)


def test_eight_node_brain_rnn_learns_the_next_sine_value_and_beats_a_same_size_mlp():
    torch.manual_seed(0)
    counts = np.random.default_rng(0).integers(5, 60, size=len(EDGES))
    adjacency = np.zeros((8, 8))
    for (i, j), c in zip(EDGES, counts):
        adjacency[i, j] = c
    brain = BrainRNN(adjacency, n_inputs=1, n_outputs=1, input_nodes=[0, 1], output_nodes=[6, 7],
                     init="pytorch", hidden_init="normal", seed=0)
    src, dst = brain.edge_index.numpy()
    kinds = np.sign(brain.layer_of[dst] - brain.layer_of[src])
    assert (kinds > 0).any() and (kinds < 0).any()  # current-tick and previous-tick edges both present
    n_connections = brain.n_edges + brain.input_weight.numel() + brain.readout_weight.numel()
    hidden = n_connections // 2  # 1 -> hidden -> 1 has 2 * hidden connections
    mlp = torch.nn.Sequential(torch.nn.Linear(1, hidden), torch.nn.Tanh(), torch.nn.Linear(hidden, 1))

    brain_opt = torch.optim.Adam(brain.parameters(), lr=0.02)
    mlp_opt = torch.optim.Adam(mlp.parameters(), lr=0.02)
    gen = torch.Generator().manual_seed(1)
    for _ in range(300):
        x, y = sine_batch(gen, 64, 40)
        prediction, _ = brain.forward_sequence(x, brain.initial_state(64, gen))
        loss = (prediction[WARM_UP:] - y[WARM_UP:]).square().mean()
        brain_opt.zero_grad()
        loss.backward()
        brain_opt.step()
        mlp_loss = (mlp(x) - y).square().mean()
        mlp_opt.zero_grad()
        mlp_loss.backward()
        mlp_opt.step()

    with torch.no_grad():
        test_gen = torch.Generator().manual_seed(99)
        x, y = sine_batch(test_gen, 256, 60)
        prediction, _ = brain.forward_sequence(x, brain.initial_state(256, test_gen))
        brain_mse = (prediction[WARM_UP:] - y[WARM_UP:]).square().mean().item()
        mlp_mse = (mlp(x) - y).square().mean().item()
    print(f"test MSE: BrainRNN {brain_mse:.5f}, MLP ({n_connections} connections) {mlp_mse:.4f}, "
          f"memoryless floor {MEMORYLESS_FLOOR:.4f}")
    assert brain_mse < BRAIN_BOUND
    assert mlp_mse > 0.9 * MEMORYLESS_FLOOR  # the MLP cannot beat the floor: the task needs memory
