"""`BrainRNNUnion`: several BrainRNNs (one per joint, plus coordination) evaluated in one pass per tick.

The union is one layered network over the disjoint union of the member graphs: union layer k is the
concatenation of layer k of every member (a member with fewer layers is simply absent from the last ones).
Since no edge joins two members inside a tick, a node still reads exactly its own network's current-tick
layers before its layer and previous-tick layers after it, so the result equals evaluating the members one by
one (up to float summation order). Delayed edges between members always read the previous tick's state of
their source, so they are just more recurrent edges of the union.

The parameters stay owned by the member networks (freeze one with ``net.requires_grad_(False)``); the union
owns only the delayed-edge weights.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from decentral.brain.brain_rnn import BrainRNN
from decentral.brain.core import LayeredCore, ValueLayout, is_tracing, materialise_cached
from decentral.brain.init import INIT_REGISTRY, edge_init, transmitter_signs

DelayedEdge = tuple[int, int, int, int, float]


def own_copies(modules: nn.ModuleList) -> None:
    """Replace every repeat of a module in `modules` (the same object in a later slot) by a deep copy of it."""
    import copy

    seen: set[int] = set()
    for k, module in enumerate(list(modules)):
        if id(module) in seen:
            modules[k] = copy.deepcopy(module)
        seen.add(id(module))


class BrainRNNUnion(nn.Module):
    """One block-structured tick over several BrainRNNs, with optional one-tick-delayed edges between them.

    Args:
        nets: the member networks; the hidden state is their states concatenated in this order
            (`node_offsets`). All must use the same activation.
        delayed_edges: (src_net, src_node, dst_net, dst_node, synapse_count) tuples. Each gets a trainable
            weight that multiplies the source node's *previous-tick* state and adds to the destination node's
            pre-activation. Unique pairs, not duplicating an edge of the member network itself.
        init: scheme for the delayed-edge weights; default: the source network's scheme (with ``"dale"``
            the sign comes from the source neuron's transmitter). The connectome scheme's N_max is the
            largest synapse count over all members and delayed edges.
        seed: seeds the delayed-edge weights.
        backend: ``"auto"``, ``"dense"`` or ``"sparse"`` for the whole union.
        delayed_ties: per delayed edge, the index of the edge whose weight it uses (itself for an untied one; a
            representative must use its own). A bilateral controller ties each leg-1 edge to its leg-0 mirror,
            so both legs read one trained weight. Default: no ties.

    A member network may appear more than once in `nets` (the same module object): its slots then share every
    parameter, while each slot keeps its own state columns. `untie` gives every slot and edge its own copy.
    """

    def __init__(self, nets: list[BrainRNN], delayed_edges: list[DelayedEdge] | None = None, *,
                 init: str | None = None, seed: int = 0, backend: str = "auto",
                 delayed_ties: list[int] | None = None) -> None:
        super().__init__()
        nets = list(nets)
        if not nets:
            raise ValueError("a union needs at least one network")
        activations = {net.activation for net in nets}
        if len(activations) != 1:
            raise ValueError(f"all networks of a union must share one activation, got {sorted(activations)}")
        if init is not None and init not in INIT_REGISTRY:
            raise ValueError(f"unknown init {init!r}; expected one of {tuple(INIT_REGISTRY)}")
        self.nets = nn.ModuleList(nets)
        self.init, self.seed = init, int(seed)
        self.node_offsets = tuple(int(o) for o in np.cumsum([0] + [net.n_nodes for net in nets]))
        self.input_offsets = tuple(int(o) for o in np.cumsum([0] + [net.n_inputs for net in nets]))
        self.output_offsets = tuple(int(o) for o in np.cumsum([0] + [net.n_outputs for net in nets]))
        self.hidden_size = self.node_offsets[-1]
        self.n_inputs = [net.n_inputs for net in nets]
        self.n_outputs = [net.n_outputs for net in nets]

        edges = np.asarray(delayed_edges if delayed_edges else np.zeros((0, 5)), dtype=np.float64).reshape(-1, 5)
        self.delayed_edges: list[DelayedEdge] = [
            (int(a), int(i), int(b), int(j), float(c)) for a, i, b, j, c in edges]
        src_net, src_node, dst_net, dst_node = (edges[:, c].astype(np.int64) for c in range(4))
        counts = edges[:, 4]
        self._check_delayed(src_net, src_node, dst_net, dst_node, counts)
        offsets = np.asarray(self.node_offsets)
        g_src, g_dst = offsets[src_net] + src_node, offsets[dst_net] + dst_node

        self._set_ties(delayed_ties, len(counts))
        self._init_delayed_weights(src_net, src_node, g_dst, counts)
        self._build_core(g_src, g_dst, backend)
        self._cache_key: tuple | None = None
        self._cache: tuple | None = None
        self.manual_backward = True

    def _init_delayed_weights(self, src_net, src_node, g_dst, counts) -> None:
        """Delayed-edge weights, initialised per source network's scheme (or the union's `init`), scheme by scheme
        in registry order from one generator (so a seed gives the same weights)."""
        nets, init = list(self.nets), self.init
        n_max = max([counts.max(initial=0.0)] + [net._adjacency.max(initial=0.0) for net in nets] + [1.0])
        in_degree = np.concatenate([(net._adjacency > 0).sum(0) for net in nets])
        in_degree = in_degree + np.bincount(g_dst, minlength=self.hidden_size)
        gen = torch.Generator().manual_seed(self.seed)
        weight = torch.zeros(len(counts), dtype=torch.float64)
        sign = torch.zeros(len(counts), dtype=torch.float64)  # 0 = free sign, +-1 = Dale sign
        schemes = np.array([init or nets[a].init for a in src_net], dtype=object)
        for scheme in INIT_REGISTRY:
            sel = np.flatnonzero(schemes == scheme)
            if sel.size == 0:
                continue
            src_sign = None
            if INIT_REGISTRY[scheme].dale:
                src_sign = np.empty(sel.size)
                for t, e in enumerate(sel):
                    net = nets[src_net[e]]
                    if net.transmitters is None:
                        raise ValueError(f"Dale sign of delayed edge {e} needs transmitters of network {src_net[e]}")
                    src_sign[t] = transmitter_signs([net.transmitters[src_node[e]]], net.dale_signs)[0]
            w, s = edge_init(scheme, counts[sel], n_max, in_degree[g_dst[sel]], src_sign, gen)
            weight[sel] = w
            if s is not None:
                sign[sel] = s
        if self.tied:  # a tied edge starts at (and keeps) its representative's weight
            weight, sign = weight[self.delayed_tie], sign[self.delayed_tie]
        like = nets[0].edge_weight  # same dtype and device as the members
        self.delayed_weight = nn.Parameter(weight.to(like))
        self.register_buffer("delayed_sign", sign.to(like), persistent=False)
        self._any_dale = bool((sign != 0).any())

    def _set_ties(self, ties: list[int] | None, n_edges: int) -> None:
        tie = np.arange(n_edges) if ties is None or len(ties) == 0 else np.asarray(ties, dtype=np.int64).reshape(-1)
        if tie.shape != (n_edges,):
            raise ValueError(f"delayed_ties needs one entry per delayed edge ({n_edges}), got {tie.size}")
        if n_edges and (tie.min() < 0 or tie.max() >= n_edges or (tie[tie] != tie).any()):
            raise ValueError("delayed_ties must name, per edge, an edge in range that uses its own weight")
        self.register_buffer("delayed_tie", torch.as_tensor(tie), persistent=False)
        self.tied = bool((tie != np.arange(n_edges)).any())

    def _build_core(self, g_src, g_dst, backend: str) -> None:
        """One layered core over all members (union layer k = every member's layer k) plus the delayed edges."""
        nets = list(self.nets)
        layout = ValueLayout()
        for k, net in enumerate(nets):
            net.append_layout(layout, self.node_offsets[k], self.input_offsets[k], self.output_offsets[k])
        layout.add_edges(g_src, g_dst, delayed=True)
        layer_of = np.concatenate([net.layer_of for net in nets])
        self.core = LayeredCore(layer_of, layout, self.input_offsets[-1], self.output_offsets[-1],
                                nets[0].activation, backend)

    def _check_delayed(self, src_net, src_node, dst_net, dst_node, counts) -> None:
        K = len(self.nets)
        for what, net_idx, node_idx in (("source", src_net, src_node), ("destination", dst_net, dst_node)):
            if net_idx.size and (net_idx.min() < 0 or net_idx.max() >= K):
                raise ValueError(f"delayed-edge {what} network index out of range [0, {K})")
            sizes = np.array([net.n_nodes for net in self.nets])[net_idx]
            if (node_idx < 0).any() or (node_idx >= sizes).any():
                raise ValueError(f"delayed-edge {what} node index out of range of its network")
        if (counts <= 0).any() or not np.isfinite(counts).all():
            raise ValueError("delayed-edge synapse counts must be positive")
        pairs = set()
        for a, i, b, j in zip(src_net.tolist(), src_node.tolist(), dst_net.tolist(), dst_node.tolist()):
            if (a, i, b, j) in pairs:
                raise ValueError(f"delayed edge {(a, i, b, j)} is listed twice")
            if a == b and self.nets[a]._adjacency[i, j] > 0:
                raise ValueError(f"delayed edge {(a, i, b, j)} duplicates an edge of network {a}")
            pairs.add((a, i, b, j))

    # ----------------------------------------------------------------------------------------------------
    def delayed_weights(self) -> torch.Tensor:
        """Effective delayed-edge weights (Dale-signed ones are sign * |magnitude|; a tied edge reads its
        representative's)."""
        weight = self.delayed_weight[self.delayed_tie] if self.tied else self.delayed_weight
        if not self._any_dale:
            return weight
        return torch.where(self.delayed_sign != 0, self.delayed_sign * weight.abs(), weight)

    def untie(self) -> None:
        """Give every slot its own copy of its network and every delayed edge its own weight, with the values
        they have now: the same function, but a change to one slot (a lesion, silencing) no longer reaches its
        twin. Evaluation unties a bilateral controller for that reason."""
        own_copies(self.nets)
        if self.tied:
            with torch.no_grad():
                self.delayed_weight.copy_(self.delayed_weight[self.delayed_tie])
            self.delayed_tie = torch.arange(len(self.delayed_edges), device=self.delayed_tie.device)
            self.tied = False
        self._cache_key = self._cache = None

    def values(self) -> torch.Tensor:
        return torch.cat([net.values() for net in self.nets] + [self.delayed_weights()])

    def value_parameters(self) -> list[torch.Tensor]:
        nets = self.nets._modules.values()  # (not the ModuleList's iterator: this runs every rollout tick)
        return [p for net in nets for p in net.value_parameters()] + [self._parameters["delayed_weight"]]

    def materialised(self) -> tuple[list[torch.Tensor], tuple]:
        """Weight blocks and their matrix form; cached while autograd is off and the parameters are unchanged.

        The cache key is every parameter's storage pointer and version counter, which any in-place update
        (optimiser step, `load_state_dict`, `.to()`) changes.
        """
        return materialise_cached(self)

    def net_state(self, h: torch.Tensor, k: int) -> torch.Tensor:
        """The columns of the union state `h` that belong to network k."""
        return h[..., self.node_offsets[k]:self.node_offsets[k + 1]]

    def initial_state(self, batch_size: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """(B, hidden_size): every member's `initial_state`, concatenated."""
        return torch.cat([net.initial_state(batch_size, generator) for net in self.nets], 1)

    def reset_state(self, h: torch.Tensor, done: torch.Tensor,
                    generator: torch.Generator | None = None) -> torch.Tensor:
        fresh = self.initial_state(h.shape[0], generator)
        return torch.where(torch.as_tensor(done, device=h.device).reshape(-1, 1).bool(), fresh, h)

    def _cat_inputs(self, xs: list[torch.Tensor], dim: int) -> torch.Tensor:
        if len(xs) != len(self.nets):
            raise ValueError(f"expected {len(self.nets)} input tensors, got {len(xs)}")
        if not is_tracing():
            for k, (x, width) in enumerate(zip(xs, self.n_inputs)):
                if x.shape[-1] != width:
                    raise ValueError(f"input {k} must have {width} columns, got shape {tuple(x.shape)}")
        return torch.cat(list(xs), dim)

    def forward(self, xs: list[torch.Tensor], h: torch.Tensor, node_drive: torch.Tensor | None = None):
        """One tick: xs[k] (B, n_inputs_k), h (B, hidden_size) -> ([actions (B, n_outputs_k)], h_new)."""
        x = self._cat_inputs(xs, 1)
        y, h_new = self.core.step(self, x, h, node_drive, self.manual_backward)
        return list(y.split(self.n_outputs, 1)), h_new

    def forward_sequence(self, xs_seq: list[torch.Tensor], h0: torch.Tensor, node_drive: torch.Tensor | None = None):
        """T ticks: xs_seq[k] (T, B, n_inputs_k), h0 (B, H) -> ([actions (T, B, n_outputs_k)], h_T)."""
        ys, h = self.core.run(self, self._cat_inputs(xs_seq, 2), h0, node_drive,
                              manual_backward=self.manual_backward)
        return list(ys.split(self.n_outputs, 2)), h

    def wiring(self) -> dict[str, Any]:
        return {"nets": [net.wiring() for net in self.nets], "delayed_edges": [list(e) for e in self.delayed_edges],
                "init": self.init, "seed": self.seed, "backend": self.core.backend,
                "delayed_ties": self.delayed_tie.tolist() if self.tied else []}

    @classmethod
    def from_wiring(cls, wiring: dict[str, Any]) -> "BrainRNNUnion":
        nets = [BrainRNN.from_wiring(w) for w in wiring["nets"]]
        return cls(nets, [tuple(e) for e in wiring["delayed_edges"]], init=wiring.get("init"),
                   seed=wiring.get("seed", 0), backend=wiring.get("backend", "auto"),
                   delayed_ties=wiring.get("delayed_ties") or None)

    def extra_repr(self) -> str:
        return f"hidden_size={self.hidden_size}, delayed_edges={len(self.delayed_edges)}, backend={self.core.backend}"
