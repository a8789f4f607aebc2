"""The layered tick shared by `BrainRNN` and `BrainRNNUnion`: structure compiled once, weights scattered per call.

A `LayeredCore` is built from the node layers and from a `ValueLayout`, which says where each entry of one
flat vector of parameter values goes (an edge weight, an observation-input weight, a bias, a readout weight
or a readout bias). Each call then:

1. *materialises* the flat value vector into a few blocks with one scatter (`materialise`);
2. runs the layered update with one matrix product per layer (`tick`, `run`).

Layout. Internally nodes are sorted by layer ("internal order") and states are kept transposed as
(nodes, batch), so every layer is a contiguous row range. Within a tick the pre-activation of all layers not
evaluated yet is one accumulator: it starts as bias + input + R @ h_prev (R holds every recurrent edge,
i.e. source layer >= destination layer, plus the delayed edges of a union), then for each layer k in order
the first rows are activated and F_k @ a_k (the forward and skip edges leaving layer k) is added to the rest.

Backends. ``"dense"`` stores R and F_k as dense blocks that are zero off the connectome edges (fast for the
small graphs of a per-joint controller, where per-op overhead dominates); ``"sparse"`` stores them as CSR
matrices whose values are the edge weights, so memory and work are proportional to the number of edges
(faster from a few hundred nodes on). ``"auto"`` picks by size.

Gradients. With autograd on, `run` goes through `_LayeredSequence`, a custom autograd Function with a
hand-written backward-through-time: it needs two small ops per layer and tick instead of the dozen autograd
nodes of the plain code, and it computes the weight gradients of a whole sequence with one matrix product
per block (or one sampled product for the sparse backend). The plain code path (`tick`) is used without
autograd, and while tracing with `torch.jit.trace` (it is ordinary, differentiable tensor code).
"""

from __future__ import annotations

import warnings

import numpy as np
import torch
from torch import nn

ACTIVATIONS = ("tanh", "sigmoid", "relu", "identity")
BACKENDS = ("auto", "dense", "sparse")

# Node count from which "auto" uses the sparse backend. Measured on one CPU thread (benchmarks/brainrnn_speed.py):
# dense is faster on the 143-node excerpt and unions of a few such nets, sparse on the 1,101-node graph.
_AUTO_SPARSE_MIN_NODES = 512

_EDGE, _INPUT, _BIAS, _OUT, _OUTBIAS = range(5)


class ValueLayout:
    """Where each entry of a flat parameter-value vector goes, in the order the segments are added."""

    def __init__(self) -> None:
        self._kind: list[np.ndarray] = []
        self._a: list[np.ndarray] = []
        self._b: list[np.ndarray] = []
        self._delayed: list[np.ndarray] = []

    def _add(self, kind: int, a, b=None, delayed: bool = False) -> None:
        a = np.asarray(a, dtype=np.int64).reshape(-1)
        b = np.zeros_like(a) if b is None else np.asarray(b, dtype=np.int64).reshape(-1)
        if a.shape != b.shape:
            raise ValueError("layout index arrays must have the same length")
        self._kind.append(np.full(a.shape, kind, dtype=np.int64))
        self._a.append(a)
        self._b.append(b)
        self._delayed.append(np.full(a.shape, delayed, dtype=bool))

    def add_edges(self, src, dst, delayed: bool = False) -> None:
        """Edge weights src -> dst (state indices). Delayed edges always read the previous tick."""
        self._add(_EDGE, src, dst, delayed)

    def add_inputs(self, input_index, node) -> None:
        """Observation-input weights from input entry `input_index` to `node`."""
        self._add(_INPUT, input_index, node)

    def add_biases(self, nodes) -> None:
        self._add(_BIAS, nodes)

    def add_readout(self, node, output_index) -> None:
        """Readout weights from `node`'s state to output `output_index`."""
        self._add(_OUT, node, output_index)

    def add_readout_bias(self, output_index) -> None:
        self._add(_OUTBIAS, output_index)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if not self._kind:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty, empty, np.zeros(0, dtype=bool)
        return (np.concatenate(self._kind), np.concatenate(self._a), np.concatenate(self._b),
                np.concatenate(self._delayed))


def _activation(name: str):
    return {"tanh": torch.tanh, "sigmoid": torch.sigmoid, "relu": torch.relu, "identity": lambda a: a}[name]


def _activation_backward(name: str, grad: torch.Tensor, out: torch.Tensor) -> torch.Tensor:
    """d loss / d pre-activation from d loss / d output and the output itself (all four allow this)."""
    if name == "tanh":
        return torch.ops.aten.tanh_backward(grad, out)
    if name == "sigmoid":
        return torch.ops.aten.sigmoid_backward(grad, out)
    if name == "relu":
        return torch.ops.aten.threshold_backward(grad, out, 0)
    return grad


def _csr_structure(rows: np.ndarray, cols: np.ndarray, n_rows: int):
    """CSR order (a permutation of the entries), crow indices and column indices for entries (rows, cols)."""
    order = np.lexsort((cols, rows))
    crow = np.zeros(n_rows + 1, dtype=np.int64)
    np.add.at(crow, rows + 1, 1)
    return order, np.cumsum(crow), cols[order]


class LayeredCore(nn.Module):
    """Compiled structure of a layered network and its two evaluation backends (see the module docstring).

    Args:
        layer_of: (n,) layer index of every node (state order). Every layer index in [0, L) must be used.
        layout: where each entry of the value vector goes (edges, inputs, biases, readout).
        n_inputs, n_outputs: widths of the observation input and of the readout.
        activation: one of `ACTIVATIONS`.
        backend: one of `BACKENDS`.
    """

    def __init__(self, layer_of: np.ndarray, layout: ValueLayout, n_inputs: int, n_outputs: int,
                 activation: str = "tanh", backend: str = "auto") -> None:
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(f"unknown activation {activation!r}; expected one of {ACTIVATIONS}")
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; expected one of {BACKENDS}")
        layer_of = np.asarray(layer_of, dtype=np.int64)
        n = int(layer_of.shape[0])
        if n == 0:
            raise ValueError("a network needs at least one node")
        sizes = np.bincount(layer_of)
        if (sizes == 0).any():
            raise ValueError("every layer index in [0, L) must hold a node")
        if backend == "auto":
            backend = "sparse" if n >= _AUTO_SPARSE_MIN_NODES else "dense"
        self.backend = backend
        self.activation = activation
        self._act = _activation(activation)
        self.n_nodes, self.n_inputs, self.n_outputs = n, int(n_inputs), int(n_outputs)
        self.n_layers = L = len(sizes)
        self.sizes = [int(s) for s in sizes]
        off = np.concatenate([[0], np.cumsum(sizes)])
        self.offsets = [int(o) for o in off]
        self.remain = [n - int(off[k + 1]) for k in range(L)]
        order = np.argsort(layer_of, kind="stable")  # internal position -> state index
        position = np.empty(n, dtype=np.int64)  # state index -> internal position
        position[order] = np.arange(n)
        self.register_buffer("order", torch.as_tensor(order), persistent=False)
        self.register_buffer("position", torch.as_tensor(position), persistent=False)

        kind, a, b, delayed = layout.arrays()
        self.n_values = int(kind.shape[0])
        is_edge = kind == _EDGE
        edge_ids = np.flatnonzero(is_edge)
        src, dst = a[is_edge], b[is_edge]
        if src.size and (min(src.min(), dst.min()) < 0 or max(src.max(), dst.max()) >= n):
            raise ValueError("edge endpoints out of range")
        recurrent = delayed[is_edge] | (layer_of[src] >= layer_of[dst])
        self.n_edges = int(edge_ids.size)
        self.n_recurrent_edges = int(recurrent.sum())

        # Block "R": rows = internal position of the destination, cols = state index of the source.
        r_rows, r_cols, r_ids = position[dst[recurrent]], src[recurrent], edge_ids[recurrent]
        # Blocks "F_k": edges leaving layer k forward; rows = destination among the later layers.
        fwd = ~recurrent
        f_layer = layer_of[src[fwd]]
        f_rows_all = position[dst[fwd]] - off[f_layer + 1]
        f_cols_all = position[src[fwd]] - off[f_layer]
        f_ids_all = edge_ids[fwd]
        self.block_of = [-1] * L  # layer -> index of its forward block, -1 when no forward edge leaves it
        blocks = []  # (rows, cols, value ids, shape)
        for k in range(L - 1):
            sel = f_layer == k
            if sel.any():
                self.block_of[k] = len(blocks)
                blocks.append((f_rows_all[sel], f_cols_all[sel], f_ids_all[sel], (self.remain[k], self.sizes[k])))
        self.n_blocks = len(blocks)
        self.block_shapes = [shape for *_, shape in blocks]
        for rows, cols, _, _ in [(r_rows, r_cols, None, None)] + blocks:
            flat = rows * n + cols
            if np.unique(flat).size != flat.size:
                raise ValueError("two edges share the same (source, destination) pair")

        # Dense small parts, present in both backends: WinT (n, n_in), bias (n), Wout (n, n_out), bout (n_out).
        in_sel, bias_sel, out_sel, ob_sel = (kind == _INPUT), (kind == _BIAS), (kind == _OUT), (kind == _OUTBIAS)
        if np.bincount(a[bias_sel], minlength=n).max(initial=0) > 1:
            raise ValueError("a node has two biases")

        def small_dest(base_win, base_bias, base_wout, base_bout, junk):
            dest = np.full(self.n_values, junk, dtype=np.int64)
            dest[in_sel] = base_win + position[b[in_sel]] * self.n_inputs + a[in_sel]
            dest[bias_sel] = base_bias + position[a[bias_sel]]
            dest[out_sel] = base_wout + position[a[out_sel]] * self.n_outputs + b[out_sel]
            dest[ob_sel] = base_bout + a[ob_sel]
            return dest

        n_win, n_wout = n * self.n_inputs, n * self.n_outputs
        if backend == "dense":
            seg = [n_win, n, n * n] + [r * c for r, c in self.block_shapes] + [n_wout, self.n_outputs]
            base = np.concatenate([[0], np.cumsum(seg)])
            dest = small_dest(base[0], base[1], base[-3], base[-2], -1)
            dest[r_ids] = base[2] + r_rows * n + r_cols
            for j, (rows, cols, ids, (_, c)) in enumerate(blocks):
                dest[ids] = base[3 + j] + rows * c + cols
            self.segments = [int(s) for s in seg]
        else:
            seg = [n_win, n, n_wout, self.n_outputs, 1]  # the last slot swallows the edge values
            base = np.concatenate([[0], np.cumsum(seg)])
            dest = small_dest(base[0], base[1], base[2], base[3], base[4])
            self.segments = [int(s) for s in seg]
            csr_ids, nnz = [], []
            for j, (rows, cols, ids, (n_rows, n_cols)) in enumerate([(r_rows, r_cols, r_ids, (n, n))] + blocks):
                order_j, crow, col = _csr_structure(rows, cols, n_rows)
                t_order, crow_t, col_t = _csr_structure(cols[order_j], rows[order_j], n_cols)
                csr_ids.append(ids[order_j])
                nnz.append(int(ids.size))
                for name, value in (("crow", crow), ("col", col), ("torder", t_order), ("crowt", crow_t),
                                    ("colt", col_t)):
                    self.register_buffer(f"_{name}{j}", torch.as_tensor(value), persistent=False)
            self.register_buffer("csr_ids", torch.as_tensor(np.concatenate(csr_ids)), persistent=False)
            self.nnz = nnz
            with warnings.catch_warnings():  # the "CSR support is in beta" warning fires once per process
                warnings.simplefilter("ignore")
                torch.sparse_csr_tensor(torch.zeros(2, dtype=torch.int64), torch.zeros(0, dtype=torch.int64),
                                        torch.zeros(0), (1, 1), check_invariants=False)
        if (dest < 0).any():
            raise ValueError("every value of the layout must have a destination")
        self.register_buffer("dest", torch.as_tensor(dest), persistent=False)
        self.total = int(base[-1])
        # `split` sizes for the per-layer loop: [this layer, all later layers].
        self._splits = [[self.sizes[k], self.remain[k]] for k in range(L)]

    # ----------------------------------------------------------------------------------------------------
    # Materialisation: one scatter from the value vector to the blocks.
    def materialise(self, values: torch.Tensor) -> list[torch.Tensor]:
        """Blocks [WinT, bias, R, F_0.., Wout, bout]; R and F_j are dense (dense) or CSR value vectors (sparse)."""
        if values.shape != (self.n_values,):
            raise ValueError(f"expected {self.n_values} values, got shape {tuple(values.shape)}")
        n, n_in, n_out = self.n_nodes, self.n_inputs, self.n_outputs
        buf = values.new_zeros(self.total).index_add(0, self.dest, values)
        if self.backend == "dense":
            parts = buf.split(self.segments)
            win, bias, r = parts[0].view(n, n_in), parts[1], parts[2].view(n, n)
            fs = [parts[3 + j].view(shape) for j, shape in enumerate(self.block_shapes)]
            return [win, bias, r, *fs, parts[-2].view(n, n_out), parts[-1]]
        win, bias, wout, bout, _ = buf.split(self.segments)
        edge_values = values.index_select(0, self.csr_ids).split(self.nnz)
        return [win.view(n, n_in), bias, *edge_values, wout.view(n, n_out), bout]

    def _csr(self, j: int, vals: torch.Tensor, transposed: bool = False) -> torch.Tensor:
        shape = (self.n_nodes, self.n_nodes) if j == 0 else self.block_shapes[j - 1]
        if transposed:
            return torch.sparse_csr_tensor(getattr(self, f"_crowt{j}"), getattr(self, f"_colt{j}"),
                                           vals.index_select(0, getattr(self, f"_torder{j}")), shape[::-1],
                                           check_invariants=False)
        return torch.sparse_csr_tensor(getattr(self, f"_crow{j}"), getattr(self, f"_col{j}"), vals, shape,
                                       check_invariants=False)

    def matrices(self, blocks: list[torch.Tensor]):
        """(WinT, bias, R, [F_j], Wout, bout) as operands of `torch.addmm` (dense or CSR)."""
        win, bias, *mid, wout, bout = blocks
        if self.backend == "sparse":
            mid = [self._csr(j, v) for j, v in enumerate(mid)]
        return win, bias, mid[0], mid[1:], wout, bout

    # ----------------------------------------------------------------------------------------------------
    # Evaluation.
    def tick(self, mats, x: torch.Tensor, h: torch.Tensor, drive: torch.Tensor | None = None):
        """One tick without custom autograd. x (B, n_in), h (B, n) -> y (B, n_out), h_new (B, n), s (n, B)."""
        win, bias, r, fs, wout, bout = mats
        acc = torch.addmm(bias.unsqueeze(1), win, x.t())
        acc = torch.addmm(acc, r, h.t())
        if drive is not None:
            acc = acc + drive.t().index_select(0, self.order)
        outs = []
        for k in range(self.n_layers - 1):
            a, acc = acc.split(self._splits[k], 0)
            a = self._act(a)
            outs.append(a)
            j = self.block_of[k]
            if j >= 0:
                acc = torch.addmm(acc, fs[j], a)
        outs.append(self._act(acc))
        s = torch.cat(outs, 0)
        return torch.addmm(bout, s.t(), wout), s.index_select(0, self.position).t(), s

    def run(self, blocks: list[torch.Tensor], xs: torch.Tensor, h0: torch.Tensor,
            drives: torch.Tensor | None = None, manual_backward: bool = True):
        """T ticks: xs (T, B, n_in), h0 (B, n), drives (T, B, n) | None -> ys (T, B, n_out), h_T (B, n)."""
        if xs.dim() != 3 or xs.shape[2] != self.n_inputs:
            raise ValueError(f"inputs must have shape (T, B, {self.n_inputs}), got {tuple(xs.shape)}")
        if h0.shape != (xs.shape[1], self.n_nodes):
            raise ValueError(f"hidden state must have shape ({xs.shape[1]}, {self.n_nodes}), got {tuple(h0.shape)}")
        if drives is not None and drives.shape != (xs.shape[0], xs.shape[1], self.n_nodes):
            raise ValueError(f"node drive must have shape {(xs.shape[0], xs.shape[1], self.n_nodes)}")
        needs_grad = torch.is_grad_enabled() and (
            any(t.requires_grad for t in blocks) or xs.requires_grad or h0.requires_grad
            or (drives is not None and drives.requires_grad))
        if needs_grad and manual_backward and not torch.jit.is_tracing():
            return _LayeredSequence.apply(self, xs, h0, drives, *blocks)
        mats = self.matrices(blocks)
        ys, h = [], h0
        for t in range(xs.shape[0]):
            y, h, _ = self.tick(mats, xs[t], h, None if drives is None else drives[t])
            ys.append(y)
        return torch.stack(ys), h


class _LayeredSequence(torch.autograd.Function):
    """T layered ticks with a hand-written backward through time (see the module docstring)."""

    @staticmethod
    def forward(ctx, core: LayeredCore, xs, h0, drives, *blocks):
        mats = core.matrices(blocks)
        T = xs.shape[0]
        ys, states, h = [], [], h0
        for t in range(T):
            y, h, s = core.tick(mats, xs[t], h, None if drives is None else drives[t])
            ys.append(y)
            states.append(s)
        ctx.core = core
        ctx.has_drive = drives is not None
        ctx.save_for_backward(xs, h0, torch.stack(states), *blocks)
        return torch.stack(ys), h

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, gys, gh):
        core: LayeredCore = ctx.core
        xs, h0, S, *blocks = ctx.saved_tensors
        T, B = xs.shape[0], xs.shape[1]
        n, L, off = core.n_nodes, core.n_layers, core.offsets
        act = core.activation
        win, bias, r_blk, *f_blks, wout, bout = blocks
        f_blks = f_blks[: core.n_blocks]
        sparse = core.backend == "sparse"
        if sparse:
            r_t = core._csr(0, r_blk, transposed=True)
            f_t = [core._csr(j + 1, v, transposed=True) for j, v in enumerate(f_blks)]
        else:
            r_t = r_blk.t()
            f_t = [f.t() for f in f_blks]

        G_all = S.new_empty(T, n, B)  # d loss / d pre-activation, internal order
        g_state = gh.t() if gh is not None else None  # d loss / d h_t in state order, (n, B)
        for t in range(T - 1, -1, -1):
            s, G = S[t], G_all[t]
            gs = (g_state.index_select(0, core.order) if g_state is not None
                  else S.new_zeros(n, B))
            if gys is not None and core.n_outputs:
                gs = torch.addmm(gs, wout, gys[t].t())
            k = L - 1
            G[off[k]:].copy_(_activation_backward(act, gs[off[k]:], s[off[k]:]))
            for k in range(L - 2, -1, -1):
                ga = gs[off[k]:off[k + 1]]
                j = core.block_of[k]
                if j >= 0:
                    ga = torch.addmm(ga, f_t[j], G[off[k + 1]:])
                G[off[k]:off[k + 1]].copy_(_activation_backward(act, ga, s[off[k]:off[k + 1]]))
            g_state = r_t @ G  # to the previous tick's state (recurrent and delayed edges)

        # Weight gradients of the whole sequence at once: time and batch are one axis of length T*B.
        need = ctx.needs_input_grad
        Gp = G_all.permute(1, 0, 2).reshape(n, T * B)
        Sp = S.permute(1, 0, 2).reshape(n, T * B)
        grads = [None] * len(blocks)
        if need[4]:
            xp = xs.permute(2, 0, 1).reshape(core.n_inputs, T * B)
            grads[0] = Gp @ xp.t()
        if need[5]:
            grads[1] = Gp.sum(1)
        if any(need[6:6 + 1 + core.n_blocks]):
            h_prev = torch.cat([h0.t().unsqueeze(0), S[:-1].index_select(1, core.position)], 0)
            Hp = h_prev.permute(1, 0, 2).reshape(n, T * B)
            if sparse:
                grads[2] = torch.sparse.sampled_addmm(core._csr(0, r_blk), Gp, Hp.t(), beta=0.0).values()
            else:
                grads[2] = Gp @ Hp.t()
            for k in range(L - 1):
                j = core.block_of[k]
                if j < 0:
                    continue
                g_rest, a = Gp[off[k + 1]:], Sp[off[k]:off[k + 1]]
                if sparse:
                    grads[3 + j] = torch.sparse.sampled_addmm(core._csr(j + 1, f_blks[j]), g_rest, a.t(),
                                                              beta=0.0).values()
                else:
                    grads[3 + j] = g_rest @ a.t()
        if gys is not None:
            gy = gys.reshape(T * B, core.n_outputs)
            if need[-2]:
                grads[-2] = Sp @ gy
            if need[-1]:
                grads[-1] = gy.sum(0)
        g_xs = (win.t() @ Gp).reshape(core.n_inputs, T, B).permute(1, 2, 0) if need[1] else None
        g_h0 = g_state.t() if need[2] else None
        g_drives = (Gp.index_select(0, core.position).reshape(n, T, B).permute(1, 2, 0)
                    if ctx.has_drive and need[3] else None)
        return (None, g_xs, g_h0, g_drives, *grads)
