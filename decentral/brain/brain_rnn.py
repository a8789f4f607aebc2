"""`BrainRNN`: a recurrent network whose wiring is a connectome subgraph (report section 3.1)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from decentral.brain.core import ACTIVATIONS, LayeredCore, ValueLayout, materialise_cached
from decentral.brain.init import (
    DEFAULT_DALE_SIGNS,
    INIT_REGISTRY,
    edge_init,
    pytorch_weights,
    transmitter_signs,
)
from decentral.brain.layering import color_layers, validate_layers
from decentral.registries import registry

HIDDEN_INITS = ("normal", "zeros")
registry("brain.hidden_init").register_names(HIDDEN_INITS)  # the names `brain.hidden_init` accepts
WIRING_VERSION = 1


def _as_index_list(nodes, n: int, what: str) -> np.ndarray:
    arr = np.asarray(list(nodes), dtype=np.int64).reshape(-1)
    if arr.size and (arr.min() < 0 or arr.max() >= n):
        raise ValueError(f"{what} must lie in [0, {n}), got {arr.tolist()[:10]}")
    if np.unique(arr).size != arr.size:
        raise ValueError(f"{what} contains repeated nodes")
    return arr


class BrainRNN(nn.Module):
    """A connectome-constrained recurrent network: one node per neuron, one trainable weight per edge.

    Update rule (report 3.1.2). The nodes are split into layers that hold no edge (a greedy colouring of the
    undirected graph, motor neurons last). One call of `forward` is one tick t -> t+1, in which the layers
    update in order: node j of layer i becomes
    ``h_{t+1}[j] = act(b[j] + sum_k U[k, j] x_t[k] + d_t[j] + sum_{l(m) < i} W[m, j] h_{t+1}[m]
    + sum_{l(m) >= i} W[m, j] h_t[m])``, i.e. it reads the current-tick values of the layers before its own
    (forward and skip edges), the previous-tick values of the layers after it (recurrent edges; a self-loop
    also reads the previous tick), its bias b, the observation x through the input weights U (input nodes
    only) and an optional external drive d (`node_drive`, used by the coordination network). W is zero
    off the connectome edges and stays zero: only the edges are parameters. The action is a trainable linear
    readout of the output nodes' new states. Gradients flow through the whole tick and across ticks.

    Use `initial_state` for a fresh (B, n) state, `forward` once per environment step (with autograd off
    the weights are cached and the tick runs a compiled kernel), and `forward_sequence` to train on (T, B)
    sequences: it gives the same values and gradients as T `forward` calls, about three times faster.

    Args:
        adjacency: (n, n) synapse counts, rows = presynaptic; every nonzero entry is an edge.
        n_inputs: observation width (0 for a network driven only through `node_drive` / delayed edges).
        n_outputs: action width (0 allowed).
        is_motor: (n,) bools marking motor neurons: the default readout, and placed last with `motor_last`.
        transmitters: (n,) transmitter names, needed by the Dale schemes (``"dale"``, ``"dale_scaled"``).
        input_nodes: nodes receiving the observation; default: a fraction `p_in` of the non-output nodes
            (all nodes if every node is an output), drawn with `seed`.
        output_nodes: nodes read by the readout; default: the motor nodes, else every node of the last layer.
        init: edge-weight scheme, a name in `INIT_REGISTRY` (see `decentral.brain.init`).
        hidden_init: ``"normal"`` (N(0, 1), the report's choice) or ``"zeros"``, for `initial_state`.
        activation: ``"tanh"``, ``"sigmoid"``, ``"relu"`` or ``"identity"``.
        motor_last: layering option of `color_layers` (motor neurons in the last layers).
        coloring: layering option of `color_layers` (the networkx colouring strategy).
        dale_signs: transmitter -> sign map for ``init="dale"``; default `DEFAULT_DALE_SIGNS`.
        seed: seeds the input-node choice and the initial weights.
        name: a label (kept in the wiring).
        layers: explicit layers instead of colouring (used by `from_wiring`); validated.
        backend: ``"auto"``, ``"dense"`` or ``"sparse"`` (see `decentral.brain.core`).
    """

    def __init__(
        self,
        adjacency: np.ndarray,
        *,
        n_inputs: int,
        n_outputs: int,
        is_motor: np.ndarray | None = None,
        transmitters: list[str] | None = None,
        input_nodes: list[int] | None = None,
        p_in: float = 1.0,
        output_nodes: list[int] | None = None,
        init: str = "pytorch",
        hidden_init: str = "zeros",
        activation: str = "tanh",
        motor_last: bool = True,
        coloring: str = "largest_first",
        dale_signs: dict[str, float] | None = None,
        seed: int = 0,
        name: str = "",
        layers: list | None = None,
        backend: str = "auto",
    ) -> None:
        super().__init__()
        adjacency, is_motor, transmitters = _checked_arguments(adjacency, n_inputs, n_outputs, is_motor, transmitters,
                                                               init, hidden_init, activation)
        n = adjacency.shape[0]
        self.name = str(name)
        self.n_nodes, self.n_inputs, self.n_outputs = n, int(n_inputs), int(n_outputs)
        self.init, self.hidden_init, self.activation = init, hidden_init, activation
        self.motor_last, self.coloring, self.seed, self.p_in = bool(motor_last), coloring, int(seed), float(p_in)
        self.dale_signs = dict(DEFAULT_DALE_SIGNS if dale_signs is None else dale_signs)
        self.is_motor = is_motor
        self.transmitters = transmitters
        self._adjacency = adjacency
        self._set_layers(layers)
        self._set_io_nodes(input_nodes, output_nodes)
        self._init_parameters()
        self._build_core(backend)

    def _set_layers(self, layers: list | None) -> None:
        """Layering: every node in exactly one layer, no edge inside a layer (colouring unless given)."""
        if layers is None:
            layers = color_layers(self._adjacency, self.is_motor, motor_last=self.motor_last, strategy=self.coloring,
                                  seed=self.seed)
        self.layers = validate_layers(layers, self._adjacency)
        self.layer_of = np.empty(self.n_nodes, dtype=np.int64)
        for k, layer in enumerate(self.layers):
            self.layer_of[layer] = k

    def _set_io_nodes(self, input_nodes, output_nodes) -> None:
        """Readout and input nodes (the choice is recorded in `wiring()`)."""
        n, is_motor = self.n_nodes, self.is_motor
        if output_nodes is None:
            if is_motor is not None and is_motor.any():
                output_nodes = np.flatnonzero(is_motor)
            else:
                output_nodes = self.layers[-1]
        self.output_nodes = _as_index_list(output_nodes, n, "output_nodes")
        if input_nodes is None:
            input_nodes = self._draw_input_nodes()
        self.input_nodes = _as_index_list(input_nodes, n, "input_nodes")
        if self.n_inputs and self.input_nodes.size == 0:
            raise ValueError("n_inputs > 0 needs at least one input node")

    def _init_parameters(self) -> None:
        """One weight per edge (never a dense n x n matrix), biases, input weights, readout; drawn in this order."""
        adjacency, n, init = self._adjacency, self.n_nodes, self.init
        src, dst = np.nonzero(adjacency)
        self.register_buffer("edge_index", torch.as_tensor(np.stack([src, dst])), persistent=False)
        counts = adjacency[src, dst]
        gen = torch.Generator().manual_seed(self.seed)
        in_degree = np.bincount(dst, minlength=n)
        src_sign = None
        if INIT_REGISTRY[init].dale:
            if self.transmitters is None:
                raise ValueError(f"init={init!r} needs `transmitters` (one per node)")
            src_sign = transmitter_signs(self.transmitters, self.dale_signs)[src]
        weights, signs = edge_init(init, counts, counts.max(initial=1.0), in_degree[dst], src_sign, gen)
        dtype = torch.get_default_dtype()
        self.edge_weight = nn.Parameter(weights.to(dtype))
        # Fixed Dale signs (None unless a Dale scheme); derived from the wiring, so not in the state_dict.
        self.register_buffer("edge_sign", None if signs is None else signs.to(dtype), persistent=False)
        self.bias = nn.Parameter(pytorch_weights(in_degree, gen).to(dtype))
        n_in_nodes, n_out_nodes = self.input_nodes.size, self.output_nodes.size
        self.input_weight = nn.Parameter(
            pytorch_weights(np.full((self.n_inputs, n_in_nodes), self.n_inputs), gen).to(dtype))
        self.readout_weight = nn.Parameter(
            pytorch_weights(np.full((self.n_outputs, n_out_nodes), n_out_nodes), gen).to(dtype))
        self.readout_bias = nn.Parameter(pytorch_weights(np.full(self.n_outputs, n_out_nodes), gen).to(dtype))

    def _build_core(self, backend: str) -> None:
        """The compiled layered tick (`LayeredCore`) over this network's value layout."""
        layout = ValueLayout()
        self.append_layout(layout, 0, 0, 0)
        self.core = LayeredCore(self.layer_of, layout, self.n_inputs, self.n_outputs, self.activation, backend)
        self._cache_key: tuple | None = None
        self._cache: tuple | None = None
        # Tests switch this off to compare the hand-written backward with plain autograd.
        self.manual_backward = True

    # ----------------------------------------------------------------------------------------------------
    # Structure.
    def _draw_input_nodes(self) -> np.ndarray:
        if self.n_inputs == 0:
            return np.zeros(0, dtype=np.int64)
        candidates = np.setdiff1d(np.arange(self.n_nodes), self.output_nodes)
        if candidates.size == 0:
            candidates = np.arange(self.n_nodes)
        k = int(np.clip(round(self.p_in * candidates.size), 1, candidates.size))
        rng = np.random.default_rng(self.seed)
        return np.sort(rng.choice(candidates, size=k, replace=False))

    @property
    def n_edges(self) -> int:
        return int(self.edge_weight.shape[0])

    @property
    def n_layers(self) -> int:
        return len(self.layers)

    @property
    def adjacency(self) -> np.ndarray:
        return self._adjacency.copy()

    @property
    def mask(self) -> torch.Tensor:
        """(n, n) fixed 0/1 mask of the edges (rows = presynaptic), from the adjacency."""
        return torch.as_tensor(self._adjacency > 0, dtype=self.edge_weight.dtype)

    def edge_weights(self) -> torch.Tensor:
        """Effective weight of every edge, in `edge_index` order (sign * |magnitude| under Dale's law)."""
        if self.edge_sign is not None:
            return self.edge_sign * self.edge_weight.abs()
        return self.edge_weight

    def weight_matrix(self) -> torch.Tensor:
        """(n, n) effective weights, rows = presynaptic; exactly zero off the connectome edges."""
        w = self.edge_weights()
        src, dst = self.edge_index
        return w.new_zeros(self.n_nodes * self.n_nodes).index_put((src * self.n_nodes + dst,), w).view(
            self.n_nodes, self.n_nodes)

    def append_layout(self, layout: ValueLayout, node_offset: int, input_offset: int, output_offset: int) -> None:
        """Describe `values()` to a `ValueLayout`, shifted by the given offsets (used by the union too)."""
        src, dst = self.edge_index.numpy()
        layout.add_edges(src + node_offset, dst + node_offset)
        k, j = np.meshgrid(np.arange(self.n_inputs), np.arange(self.input_nodes.size), indexing="ij")
        layout.add_inputs(k.ravel() + input_offset, self.input_nodes[j.ravel()] + node_offset)
        layout.add_biases(np.arange(self.n_nodes) + node_offset)
        o, j = np.meshgrid(np.arange(self.n_outputs), np.arange(self.output_nodes.size), indexing="ij")
        layout.add_readout(self.output_nodes[j.ravel()] + node_offset, o.ravel() + output_offset)
        layout.add_readout_bias(np.arange(self.n_outputs) + output_offset)

    def values(self) -> torch.Tensor:
        """All effective parameter values as one flat vector, in `append_layout` order."""
        return torch.cat([self.edge_weights(), self.input_weight.reshape(-1), self.bias,
                          self.readout_weight.reshape(-1), self.readout_bias])

    _VALUE_PARAMETERS = ("edge_weight", "input_weight", "bias", "readout_weight", "readout_bias")

    def value_parameters(self) -> list[torch.Tensor]:
        # read from `_parameters` directly: called every rollout tick (the cache key), and Module.__getattr__
        # costs ~1 us per name
        params = self._parameters
        return [params[name] for name in self._VALUE_PARAMETERS]

    def wiring(self) -> dict[str, Any]:
        """Everything needed to rebuild the same wiring (JSON-serialisable); parameters live in the state_dict."""
        src, dst = self.edge_index.numpy()
        return {
            "version": WIRING_VERSION,
            "name": self.name,
            "n_nodes": self.n_nodes,
            "edges": [[int(i), int(j), float(self._adjacency[i, j])] for i, j in zip(src, dst)],
            "layers": [layer.tolist() for layer in self.layers],
            "input_nodes": self.input_nodes.tolist(),
            "output_nodes": self.output_nodes.tolist(),
            "is_motor": None if self.is_motor is None else self.is_motor.tolist(),
            "transmitters": self.transmitters,
            "n_inputs": self.n_inputs,
            "n_outputs": self.n_outputs,
            "init": self.init,
            "hidden_init": self.hidden_init,
            "activation": self.activation,
            "motor_last": self.motor_last,
            "coloring": self.coloring,
            "dale_signs": self.dale_signs,
            "p_in": self.p_in,
            "seed": self.seed,
            "backend": self.core.backend,
        }

    @classmethod
    def from_wiring(cls, wiring: dict[str, Any]) -> "BrainRNN":
        """Rebuild a network with exactly the recorded wiring (load the state_dict for the weights)."""
        if wiring.get("version") != WIRING_VERSION:
            raise ValueError(f"unsupported wiring version {wiring.get('version')!r}")
        n = int(wiring["n_nodes"])
        adjacency = np.zeros((n, n))
        for i, j, c in wiring["edges"]:
            adjacency[int(i), int(j)] = c
        is_motor = wiring.get("is_motor")
        return cls(
            adjacency, n_inputs=wiring["n_inputs"], n_outputs=wiring["n_outputs"],
            is_motor=None if is_motor is None else np.asarray(is_motor, dtype=bool),
            transmitters=wiring.get("transmitters"), input_nodes=wiring["input_nodes"],
            output_nodes=wiring["output_nodes"], init=wiring["init"], hidden_init=wiring["hidden_init"],
            activation=wiring["activation"], motor_last=wiring["motor_last"], coloring=wiring["coloring"],
            dale_signs=wiring.get("dale_signs"), seed=wiring["seed"], name=wiring.get("name", ""),
            p_in=wiring.get("p_in", 0.5), layers=wiring["layers"], backend=wiring.get("backend", "auto"),
        )

    def extra_repr(self) -> str:
        return (f"name={self.name!r}, nodes={self.n_nodes}, edges={self.n_edges}, layers={self.n_layers}, "
                f"inputs={self.n_inputs}->{self.input_nodes.size} nodes, "
                f"outputs={self.output_nodes.size} nodes->{self.n_outputs}, init={self.init}, "
                f"backend={self.core.backend}")

    # ----------------------------------------------------------------------------------------------------
    # Hidden state.
    def initial_state(self, batch_size: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """(B, n) initial hidden state: N(0, 1) per environment and node, or zeros (`hidden_init`)."""
        p = self.edge_weight
        if self.hidden_init == "zeros":
            return torch.zeros(batch_size, self.n_nodes, dtype=p.dtype, device=p.device)
        return torch.randn(batch_size, self.n_nodes, generator=generator, dtype=p.dtype, device=p.device)

    def reset_state(self, h: torch.Tensor, done: torch.Tensor,
                    generator: torch.Generator | None = None) -> torch.Tensor:
        """Replace the rows of `h` whose episode ended (`done`, (B,) bools) by fresh initial states."""
        fresh = self.initial_state(h.shape[0], generator)
        return torch.where(torch.as_tensor(done, device=h.device).reshape(-1, 1).bool(), fresh, h)

    # ----------------------------------------------------------------------------------------------------
    # Evaluation.
    def materialised(self) -> tuple[list[torch.Tensor], tuple]:
        """Weight blocks and their matrix form; cached while autograd is off and the parameters are unchanged.

        The cache key is every parameter's storage pointer and version counter, which any in-place update
        (optimiser step, `load_state_dict`, `.to()`) changes.
        """
        return materialise_cached(self)

    def forward(self, x: torch.Tensor, h: torch.Tensor, node_drive: torch.Tensor | None = None):
        """One tick: x (B, n_inputs), h (B, n_nodes), node_drive (B, n_nodes) -> (action (B, n_outputs), h_new)."""
        return self.core.step(self, x, h, node_drive, self.manual_backward)

    def forward_sequence(self, xs: torch.Tensor, h0: torch.Tensor, node_drive: torch.Tensor | None = None):
        """T ticks at once: xs (T, B, n_inputs), h0 (B, n) -> (actions (T, B, n_outputs), h_T (B, n)).

        Same result as calling `forward` T times; faster for training, since the weights are materialised
        once and the backward pass is one hand-written loop. No reset inside the sequence (PPO's recurrent
        storage splits trajectories at episode ends).
        """
        return self.core.run(self, xs, h0, node_drive, manual_backward=self.manual_backward)


def _checked_arguments(adjacency, n_inputs: int, n_outputs: int, is_motor, transmitters, init: str,
                       hidden_init: str, activation: str):
    """(adjacency as float64, is_motor as bools, transmitters with None for unknown), or a ValueError."""
    adjacency = np.asarray(adjacency, dtype=np.float64)
    if adjacency.ndim != 2 or adjacency.shape[0] != adjacency.shape[1] or adjacency.shape[0] == 0:
        raise ValueError(f"adjacency must be a non-empty square matrix, got shape {adjacency.shape}")
    if not np.isfinite(adjacency).all() or (adjacency < 0).any():
        raise ValueError("adjacency must hold finite, non-negative synapse counts")
    if init not in INIT_REGISTRY:
        raise ValueError(f"unknown init {init!r}; expected one of {tuple(INIT_REGISTRY)}")
    if hidden_init not in HIDDEN_INITS:
        raise ValueError(f"unknown hidden_init {hidden_init!r}; expected one of {HIDDEN_INITS}")
    if activation not in ACTIVATIONS:
        raise ValueError(f"unknown activation {activation!r}; expected one of {ACTIVATIONS}")
    if n_inputs < 0 or n_outputs < 0:
        raise ValueError("n_inputs and n_outputs must be >= 0")
    n = adjacency.shape[0]
    if is_motor is not None:
        is_motor = np.asarray(is_motor, dtype=bool).reshape(-1)
        if is_motor.shape != (n,):
            raise ValueError(f"is_motor must have {n} entries, got {is_motor.shape[0]}")
    if transmitters is not None:
        # pandas gives NaN for a missing transmitter: keep it as None ("unknown")
        transmitters = [None if t is None or (isinstance(t, float) and np.isnan(t)) else str(t)
                        for t in transmitters]
        if len(transmitters) != n:
            raise ValueError(f"transmitters must have {n} entries, got {len(transmitters)}")
    return adjacency, is_motor, transmitters
