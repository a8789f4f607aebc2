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
from typing import List, Optional, Tuple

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


_ACT_CODES = {"tanh": 0, "sigmoid": 1, "relu": 2, "identity": 3}


def _act_fwd(a: torch.Tensor, act: int) -> torch.Tensor:
    if act == 0:
        return torch.tanh(a)
    if act == 1:
        return torch.sigmoid(a)
    if act == 2:
        return torch.relu(a)
    return a


def _act_bwd(grad: torch.Tensor, out: torch.Tensor, act: int) -> torch.Tensor:
    """d loss / d pre-activation from d loss / d output and the output itself (all four allow this)."""
    if act == 0:
        return torch.ops.aten.tanh_backward(grad, out)
    if act == 1:
        return torch.ops.aten.sigmoid_backward(grad, out)
    if act == 2:
        return torch.ops.aten.threshold_backward(grad, out, 0)
    return grad


def _tick(x: torch.Tensor, h: torch.Tensor, drive: Optional[torch.Tensor], win: torch.Tensor, bias: torch.Tensor,
          r: torch.Tensor, fs: List[torch.Tensor], wout: torch.Tensor, bout: torch.Tensor, order: torch.Tensor,
          position: torch.Tensor, sizes: List[int], remain: List[int], block_of: List[int], act: int
          ) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One layered tick. x (B, n_in), h (B, n) state order -> y (B, n_out), h_new (B, n), s (n, B) internal."""
    acc = torch.addmm(bias.unsqueeze(1), win, x.t())  # bias + input, (n, B) in internal order
    acc = torch.addmm(acc, r, h.t())  # recurrent (and delayed) edges read the previous tick
    if drive is not None:
        acc = acc + drive.t().index_select(0, order)
    outs: List[torch.Tensor] = []
    for k in range(len(sizes) - 1):
        parts = acc.split([sizes[k], remain[k]], 0)  # [layer k, all later layers]
        a = _act_fwd(parts[0], act)
        outs.append(a)
        j = block_of[k]
        # forward and skip edges leaving layer k feed the current tick of every later layer
        acc = torch.addmm(parts[1], fs[j], a) if j >= 0 else parts[1]
    outs.append(_act_fwd(acc, act))
    s = torch.cat(outs, 0)
    return torch.addmm(bout, s.t(), wout), s.index_select(0, position).t(), s


def _seq_forward(xs: torch.Tensor, h0: torch.Tensor, drives: Optional[torch.Tensor], win: torch.Tensor,
                 bias: torch.Tensor, r: torch.Tensor, fs: List[torch.Tensor], wout: torch.Tensor, bout: torch.Tensor,
                 order: torch.Tensor, position: torch.Tensor, sizes: List[int], remain: List[int],
                 block_of: List[int], act: int) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """T ticks -> ys (T, B, n_out), h_T (B, n), internal states S (T, n, B) (kept for the backward pass)."""
    ys: List[torch.Tensor] = []
    states: List[torch.Tensor] = []
    h = h0
    for t in range(xs.shape[0]):
        d: Optional[torch.Tensor] = None
        if drives is not None:
            d = drives[t]
        y, h, s = _tick(xs[t], h, d, win, bias, r, fs, wout, bout, order, position, sizes, remain, block_of, act)
        ys.append(y)
        states.append(s)
    return torch.stack(ys), h, torch.stack(states)


def _seq_backward(gys: torch.Tensor, gh: torch.Tensor, S: torch.Tensor, wout: torch.Tensor, r_t: torch.Tensor,
                  f_t: List[torch.Tensor], order: torch.Tensor, offsets: List[int], block_of: List[int], act: int
                  ) -> Tuple[torch.Tensor, torch.Tensor]:
    """Backward through time: d loss / d pre-activations G (T, n, B) and d loss / d h_0 (n, B, state order).

    Within a tick the layers are visited in reverse: the gradient reaching layer k's outputs is its direct
    gradient (readout and next tick) plus F_k^T applied to the pre-activation gradient of the later layers.
    """
    T = S.shape[0]
    L = len(offsets) - 1
    G_all = torch.empty_like(S)
    g_state = gh.t()
    for i in range(T):
        t = T - 1 - i
        s = S[t]
        G = G_all[t]
        gs = torch.addmm(g_state.index_select(0, order), wout, gys[t].t())
        lo = offsets[L - 1]
        G[lo:].copy_(_act_bwd(gs[lo:], s[lo:], act))
        for q in range(L - 1):
            k = L - 2 - q
            lo = offsets[k]
            hi = offsets[k + 1]
            ga = gs[lo:hi]
            j = block_of[k]
            if j >= 0:
                ga = torch.addmm(ga, f_t[j], G[hi:])
            G[lo:hi].copy_(_act_bwd(ga, s[lo:hi], act))
        g_state = torch.mm(r_t, G)  # to the previous tick's state through the recurrent and delayed edges
    return G_all, g_state


_SCRIPTED: dict[str, object] = {}


def _scripted(name: str):
    """TorchScript versions of the loops (compiled on first use): they remove most of Python's per-op cost.

    Falls back to the plain Python function if scripting is unavailable.
    """
    if name not in _SCRIPTED:
        fn = {"seq_forward": _seq_forward, "seq_backward": _seq_backward}[name]
        try:
            _SCRIPTED[name] = torch.jit.script(fn)
        except Exception:  # pragma: no cover - TorchScript missing or broken in this torch build
            _SCRIPTED[name] = fn
    return _SCRIPTED[name]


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
        self.act_code = _ACT_CODES[activation]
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
        # Inference runs a traced tick on the dense backend (see `fast_tick`); tests may switch it off.
        self.jit_inference = True
        self._traced: dict = {}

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
    def _loop_args(self):
        return self.order, self.position, self.sizes, self.remain, self.block_of, self.act_code

    def tick(self, mats, x: torch.Tensor, h: torch.Tensor, drive: torch.Tensor | None = None):
        """One tick in plain (differentiable, traceable) tensor code: -> y (B, n_out), h_new (B, n), s (n, B)."""
        win, bias, r, fs, wout, bout = mats
        return _tick(x, h, drive, win, bias, r, fs, wout, bout, *self._loop_args())

    def fast_tick(self, mats, x: torch.Tensor, h: torch.Tensor, drive: torch.Tensor | None = None):
        """`tick` for inference (autograd off): the dense backend runs a traced copy of the tick.

        Tracing unrolls the layer loop into one TorchScript graph, which roughly halves the per-op
        overhead at batch 1-64; the trace depends only on the structure, so it is kept per device, dtype
        and drive/no-drive and takes the weights as inputs. The sparse backend is compute-bound and stays
        eager (its CSR operands cannot be trace inputs).
        """
        if self.backend != "dense" or not self.jit_inference or torch.jit.is_tracing():
            return self.tick(mats, x, h, drive)[:2]
        key = (x.device, x.dtype, drive is None)
        traced = self._traced.get(key)
        win, bias, r, fs, wout, bout = mats
        inputs = (x, h) + (() if drive is None else (drive,)) + (win, bias, r, *fs, wout, bout)
        if traced is None:
            nf = len(fs)

            def plain(*args):
                if drive is None:
                    x_, h_, d_, rest = args[0], args[1], None, args[2:]
                else:
                    x_, h_, d_, rest = args[0], args[1], args[2], args[3:]
                y, h_new, _ = _tick(x_, h_, d_, rest[0], rest[1], rest[2], list(rest[3:3 + nf]), rest[3 + nf],
                                    rest[4 + nf], *self._loop_args())
                return y, h_new

            with torch.no_grad():
                traced = torch.jit.trace(plain, inputs, check_trace=False)
            self._traced[key] = traced
        return traced(*inputs)

    def __getstate__(self):
        state = super().__getstate__() if hasattr(super(), "__getstate__") else self.__dict__.copy()
        state = dict(state)
        state["_traced"] = {}  # traced functions are rebuilt on demand, not pickled
        return state

    def step(self, blocks: list[torch.Tensor], mats, x: torch.Tensor, h: torch.Tensor,
             drive: torch.Tensor | None = None, manual_backward: bool = True):
        """One tick with the fastest path for the current autograd mode: -> y (B, n_out), h_new (B, n)."""
        if x.dim() != 2 or x.shape[1] != self.n_inputs or h.shape != (x.shape[0], self.n_nodes):
            raise ValueError(f"expected x (B, {self.n_inputs}) and h (B, {self.n_nodes}), "
                             f"got {tuple(x.shape)} and {tuple(h.shape)}")
        if torch.jit.is_tracing():
            return self.tick(mats, x, h, drive)[:2]
        if torch.is_grad_enabled() and (any(b.requires_grad for b in blocks) or x.requires_grad or h.requires_grad
                                        or (drive is not None and drive.requires_grad)):
            if not manual_backward:
                return self.tick(mats, x, h, drive)[:2]
            ys, h_new = _LayeredSequence.apply(self, x.unsqueeze(0), h, None if drive is None else drive.unsqueeze(0),
                                               *blocks)
            return ys[0], h_new
        return self.fast_tick(mats, x, h, drive)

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
            d = None if drives is None else drives[t]
            y, h = self.fast_tick(mats, xs[t], h, d) if not needs_grad else self.tick(mats, xs[t], h, d)[:2]
            ys.append(y)
        return torch.stack(ys), h


class _LayeredSequence(torch.autograd.Function):
    """T layered ticks with a hand-written backward through time (see the module docstring)."""

    @staticmethod
    def forward(ctx, core: LayeredCore, xs, h0, drives, *blocks):
        win, bias, r, fs, wout, bout = core.matrices(blocks)
        ys, h_T, S = _scripted("seq_forward")(xs, h0, drives, win, bias, r, fs, wout, bout, *core._loop_args())
        ctx.core = core
        ctx.has_drive = drives is not None
        ctx.save_for_backward(xs, h0, S, *blocks)
        return ys, h_T

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, gys, gh):
        core: LayeredCore = ctx.core
        xs, h0, S, *blocks = ctx.saved_tensors
        T, B, n, L, off = xs.shape[0], xs.shape[1], core.n_nodes, core.n_layers, core.offsets
        win, bias, r_blk, *f_blks, wout, bout = blocks
        sparse = core.backend == "sparse"
        if sparse:
            r_t = core._csr(0, r_blk, transposed=True)
            f_t = [core._csr(j + 1, v, transposed=True) for j, v in enumerate(f_blks)]
        else:
            r_t, f_t = r_blk.t(), [f.t() for f in f_blks]
        if gys is None:
            gys = S.new_zeros(T, B, core.n_outputs)
        if gh is None:
            gh = S.new_zeros(B, n)
        G_all, g_state = _scripted("seq_backward")(gys, gh, S, wout, r_t, f_t, core.order, core.offsets,
                                                   core.block_of, core.act_code)

        # Weight gradients of the whole sequence at once: time and batch form one axis of length T*B.
        need = ctx.needs_input_grad  # (core, xs, h0, drives, win, bias, R, F_0.., wout, bout)
        Gp = G_all.permute(1, 0, 2).reshape(n, T * B)
        Sp = S.permute(1, 0, 2).reshape(n, T * B)
        grads: list[torch.Tensor | None] = [None] * len(blocks)
        if need[4]:
            grads[0] = Gp @ xs.permute(2, 0, 1).reshape(core.n_inputs, T * B).t()
        if need[5]:
            grads[1] = Gp.sum(1)
        if any(need[6:7 + core.n_blocks]):
            h_prev = torch.cat([h0.t().unsqueeze(0), S[:-1].index_select(1, core.position)], 0)
            Hp = h_prev.permute(1, 0, 2).reshape(n, T * B)
            if sparse:  # only the entries on edges: a sampled product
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
