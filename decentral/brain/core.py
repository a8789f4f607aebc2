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

Paths. Where `decentral.brain.fused` is available (a C++ compiler was found; not switched off with
DECENTRAL_FUSED=0 or `use_fused = False`) and the tensors are CPU float32/float64, every call below except
tracing and ``manual_backward=False`` runs the fused kernel instead (`_FusedSequence` with autograd, one
kernel call per tick or sequence without). The pure-PyTorch paths, the reference, are in
`decentral.brain.kernels`:
- Autograd on (training): `_LayeredSequence`, a custom autograd Function. Its forward runs the in-place,
  TorchScript-compiled kernel; its backward is a hand-written backward through time (two small ops per
  layer and tick, instead of about a dozen autograd nodes) and then computes the weight gradients of the
  whole sequence at once, the edge gradients as two sampled products (only on the edges). On either backend
  it holds each edge block (R, F_j) as CSR where that is cheaper at the update's batch sizes (`sequence_csr`:
  large and sparse blocks; a union's R is ~3% full) and dense elsewhere; the sparse backend uses CSR for all.
- Autograd off (rollouts): the same in-place kernel; on the dense backend a `torch.jit.trace` of it, which
  unrolls the layer loop and is the cheapest to call.
- While tracing (`torch.jit.trace` of a policy), or with `manual_backward=False`: the plain,
  autograd-safe `kernels.tick`, so a trace records ordinary differentiable ops.
"""

from __future__ import annotations

import warnings

import numpy as np
import torch
from torch import nn

from decentral.brain import fused, kernels
from decentral.brain.kernels import ACT_CODES
from decentral.registries import registry

ACTIVATIONS = ("tanh", "sigmoid", "relu", "identity")
registry("brain.activation").register_names(ACTIVATIONS)  # the names `brain.activation` accepts
BACKENDS = ("auto", "dense", "sparse")

# Node count from which "auto" uses the sparse backend. Measured on one CPU thread (benchmarks/brainrnn_speed.py
# and random graphs of 200-450 nodes): dense is faster on the 143-node excerpt (per-op overhead dominates),
# sparse on the 1,101-node graph and on a 632-node union of four joint nets (block-diagonal, so mostly zeros);
# between 200 and 450 nodes the two are within noise of each other.
_AUTO_SPARSE_MIN_NODES = 256

# Edge blocks of at least this many entries (rows x cols) and at most this density are held as CSR in the
# training sequence pass (`LayeredCore.sequence_csr`). Measured on one CPU thread at 64 sequences per tick
# (benchmarks/sequence_blocks.py, default union): the 234 x 234 block R at 3% density is ~8x cheaper as CSR,
# 176 x 58 ~3x, 105 x 30 ~1.5x, while below ~2,000 entries the dense product is as fast or faster.
_SEQUENCE_CSR_MIN_ENTRIES = 2048
_SEQUENCE_CSR_MAX_DENSITY = 0.1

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


def _csr_structure(rows: np.ndarray, cols: np.ndarray, n_rows: int):
    """CSR order (a permutation of the entries), crow indices and column indices of entries (rows, cols)."""
    order = np.lexsort((cols, rows))
    crow = np.zeros(n_rows + 1, dtype=np.int64)
    np.add.at(crow, rows + 1, 1)
    return order, np.cumsum(crow), cols[order]


def _index(values: np.ndarray, dtype=torch.int64) -> torch.Tensor:
    return torch.as_tensor(np.ascontiguousarray(values)).to(dtype)


def is_tracing() -> bool:
    """True while `torch.jit.trace`, `torch.export` or `torch.compile` records the code."""
    return torch.jit.is_tracing() or torch.compiler.is_compiling()


def materialise_cached(module) -> tuple[list[torch.Tensor], tuple]:
    """`module.core`'s weight blocks and matrices from `module.values()`, cached while autograd is off.

    Shared by `BrainRNN` and `BrainRNNUnion`. The cache key is every parameter's storage pointer and version
    counter (`module.value_parameters()`), which any in-place update (optimiser step, `load_state_dict`,
    `.to()`) changes; the module provides `_cache` and `_cache_key` attributes.
    """
    if torch.is_grad_enabled() or is_tracing():
        blocks = module.core.materialise(module.values())
        return blocks, module.core.matrices(blocks)
    key = tuple((p.data_ptr(), p._version) for p in module.value_parameters())
    if key != module._cache_key:
        blocks = module.core.materialise(module.values())
        module._cache = (blocks, module.core.matrices(blocks))
        module._cache_key = key
    return module._cache


def values_cached(module, params: list[torch.Tensor] | None = None) -> torch.Tensor:
    """`module.values()` for the fused tick while autograd is off, cached with the key of `materialise_cached`
    (`params`: `module.value_parameters()`, if the caller has them)."""
    params = module.value_parameters() if params is None else params
    key = tuple((p.data_ptr(), p._version) for p in params)
    cache = module.__dict__.get("_values_cache")
    if cache is None or cache[0] != key:
        cache = module.__dict__["_values_cache"] = (key, module.values().detach().contiguous())
    return cache[1]


def _silence_csr_beta_warning() -> None:
    """Torch warns once per process that CSR support is in beta: trigger that warning here, silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.sparse_csr_tensor(torch.zeros(2, dtype=torch.int32), torch.zeros(0, dtype=torch.int32),
                                torch.zeros(0), (1, 1), check_invariants=False)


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
        if backend == "auto":
            backend = "sparse" if layer_of.shape[0] >= _AUTO_SPARSE_MIN_NODES else "dense"
        self.backend = backend
        self.activation = activation
        self.act_code = ACT_CODES[activation]
        self._set_layer_structure(layer_of, n_inputs, n_outputs)
        kind, a, b, delayed = layout.arrays()
        self.n_values = int(kind.shape[0])
        r_block, blocks, fwd_block = self._split_edges(layer_of, kind, a, b, delayed)
        n, position = self.n_nodes, self.position.numpy()
        if np.bincount(a[kind == _BIAS], minlength=n).max(initial=0) > 1:
            raise ValueError("a node has two biases")
        self._build_dense_layout(kind, a, b, position, r_block, blocks)
        self._build_csr([(*r_block, (n, n))] + blocks, kind, a, b, position)
        self.sequence_csr = self._choose_sequence_csr()
        self._build_gradient_maps(kind, a, b, position, r_block, fwd_block)
        _silence_csr_beta_warning()
        # Inference runs a traced tick on the dense backend (see `fast_tick`); tests may switch it off.
        self.jit_inference = True
        self._traced: dict = {}
        # The fused C++ tick (`decentral.brain.fused`) where it is available; tests switch it off to compare.
        self.use_fused = True
        self._fused_arrays = fused.plan_arrays(kind, a, b, delayed, layer_of, position,
                                               (_EDGE, _INPUT, _BIAS, _OUT, _OUTBIAS), self.n_outputs)
        self._fused_plan: fused.Plan | None = None

    def _set_layer_structure(self, layer_of: np.ndarray, n_inputs: int, n_outputs: int) -> None:
        """Layer sizes and offsets, and the permutations between state order and internal (by layer) order."""
        n = int(layer_of.shape[0])
        if n == 0:
            raise ValueError("a network needs at least one node")
        sizes = np.bincount(layer_of)
        if (sizes == 0).any():
            raise ValueError("every layer index in [0, L) must hold a node")
        self.n_nodes, self.n_inputs, self.n_outputs = n, int(n_inputs), int(n_outputs)
        self.n_layers = L = len(sizes)
        self.sizes = [int(v) for v in sizes]
        off = np.concatenate([[0], np.cumsum(sizes)])
        self.offsets = [int(v) for v in off]
        self.remain = [n - int(off[k + 1]) for k in range(L)]
        order = np.argsort(layer_of, kind="stable")  # internal position -> state index
        position = np.empty(n, dtype=np.int64)  # state index -> internal position
        position[order] = np.arange(n)
        self.register_buffer("order", _index(order), persistent=False)
        self.register_buffer("position", _index(position), persistent=False)

    def _split_edges(self, layer_of, kind, a, b, delayed):
        """The edges as the recurrent block R and one forward block F_j per layer with forward edges leaving it.

        Returns (R's rows, cols, value ids), [(F_j's rows, cols, value ids, shape)], and the merged pattern of
        all forward edges (rows and columns in internal order, value ids) for the gradient maps.
        """
        n, L, off = self.n_nodes, self.n_layers, np.asarray(self.offsets)
        position = self.position.numpy()
        is_edge = kind == _EDGE
        edge_ids = np.flatnonzero(is_edge)
        src, dst = a[is_edge], b[is_edge]
        if src.size and (min(src.min(), dst.min()) < 0 or max(src.max(), dst.max()) >= n):
            raise ValueError("edge endpoints out of range")
        # An edge reads the previous tick unless its source layer comes strictly before its destination's.
        recurrent = delayed[is_edge] | (layer_of[src] >= layer_of[dst])
        self.n_edges = int(edge_ids.size)
        self.n_recurrent_edges = int(recurrent.sum())

        # Block R: rows = internal position of the destination, columns = state index of the source.
        r_rows, r_cols, r_ids = position[dst[recurrent]], src[recurrent], edge_ids[recurrent]
        # Blocks F_j: the forward edges leaving layer k; rows = destination among the later layers.
        fwd = ~recurrent
        f_layer = layer_of[src[fwd]]
        f_rows_all = position[dst[fwd]] - off[f_layer + 1]
        f_cols_all = position[src[fwd]] - off[f_layer]
        f_ids_all = edge_ids[fwd]
        self.block_of = [-1] * L  # layer -> index of its forward block; -1 when no forward edge leaves it
        blocks = []  # (rows, cols, value ids, shape)
        for k in range(L - 1):
            sel = f_layer == k
            if sel.any():
                self.block_of[k] = len(blocks)
                blocks.append((f_rows_all[sel], f_cols_all[sel], f_ids_all[sel], (self.remain[k], self.sizes[k])))
        self.n_blocks = len(blocks)
        self.block_shapes = [shape for *_, shape in blocks]
        for rows, cols, *_ in [(r_rows, r_cols)] + blocks:
            flat = rows * n + cols
            if np.unique(flat).size != flat.size:
                raise ValueError("two edges share the same (source, destination) pair")
        return (r_rows, r_cols, r_ids), blocks, (position[dst[fwd]], position[src[fwd]], f_ids_all)

    def _place_small_values(self, kind, a, b, position, base, junk: int) -> np.ndarray:
        """Destinations of the non-edge values in a buffer laid out [..., WinT, bias, ..., Wout, bout, ...].

        `base` gives the offsets of the WinT (n, n_in), bias (n), Wout (n, n_out) and bout (n_out) segments;
        edge values go to `junk`.
        """
        base_win, base_bias, base_wout, base_bout = base
        dest = np.full(self.n_values, junk, dtype=np.int64)
        sel = kind == _INPUT
        dest[sel] = base_win + position[b[sel]] * self.n_inputs + a[sel]
        sel = kind == _BIAS
        dest[sel] = base_bias + position[a[sel]]
        sel = kind == _OUT
        dest[sel] = base_wout + position[a[sel]] * self.n_outputs + b[sel]
        sel = kind == _OUTBIAS
        dest[sel] = base_bout + a[sel]
        return dest

    def _build_dense_layout(self, kind, a, b, position, r_block, blocks) -> None:
        """Dense buffer [WinT, bias, R, F_0.., Wout, bout] (the dense backend's, and any backend's in traces)."""
        n = self.n_nodes
        seg = ([n * self.n_inputs, n, n * n] + [rr * cc for rr, cc in self.block_shapes]
               + [n * self.n_outputs, self.n_outputs])
        base = np.concatenate([[0], np.cumsum(seg)])
        dest = self._place_small_values(kind, a, b, position, (base[0], base[1], base[-3], base[-2]), -1)
        r_rows, r_cols, r_ids = r_block
        dest[r_ids] = base[2] + r_rows * n + r_cols
        for j, (rows, cols, ids, (_, n_cols)) in enumerate(blocks):
            dest[ids] = base[3 + j] + rows * n_cols + cols
        if (dest < 0).any():
            raise ValueError("every value of the layout must have a destination")
        self.register_buffer("_dense_dest", _index(dest), persistent=False)
        self._dense_segments, self._dense_total = [int(v) for v in seg], int(base[-1])

    def _build_csr(self, blocks, kind, a, b, position) -> None:
        """A small dense buffer [WinT, bias, Wout, bout], and CSR structures of R and of every F_j and of their
        transposes (int32 indices, as MKL wants them; torch would convert on every call). Used by the sparse
        backend, and by the training sequence pass for the blocks in `sequence_csr`."""
        n = self.n_nodes
        seg = [n * self.n_inputs, n, n * self.n_outputs, self.n_outputs, 1]  # the last slot swallows edges
        base = np.concatenate([[0], np.cumsum(seg)])
        small_dest = self._place_small_values(kind, a, b, position, base[:4], int(base[4]))
        self.register_buffer("_small_dest", _index(small_dest), persistent=False)
        self._small_segments, self._small_total = [int(v) for v in seg], int(base[-1])
        csr_ids, nnz = [], []
        for j, (rows, cols, ids, (n_rows, n_cols)) in enumerate(blocks):
            order_j, crow, col = _csr_structure(rows, cols, n_rows)
            t_order, crow_t, col_t = _csr_structure(cols[order_j], rows[order_j], n_cols)
            csr_ids.append(ids[order_j])
            nnz.append(int(ids.size))
            for name, value in (("crow", crow), ("col", col), ("crowt", crow_t), ("colt", col_t)):
                self.register_buffer(f"_{name}{j}", _index(value, torch.int32), persistent=False)
            self.register_buffer(f"_torder{j}", _index(t_order), persistent=False)
        self.register_buffer("csr_ids", _index(np.concatenate(csr_ids)), persistent=False)
        self.nnz = nnz

    def _choose_sequence_csr(self) -> list[bool]:
        """Which edge blocks [R, F_0, ...] the training sequence pass holds as CSR (all of them on "sparse")."""
        shapes = [(self.n_nodes, self.n_nodes)] + list(self.block_shapes)
        if self.backend == "sparse":
            return [True] * len(shapes)
        return [rows * cols >= _SEQUENCE_CSR_MIN_ENTRIES and nnz <= _SEQUENCE_CSR_MAX_DENSITY * rows * cols
                for (rows, cols), nnz in zip(shapes, self.nnz)]

    def _build_gradient_maps(self, kind, a, b, position, r_block, f_block) -> None:
        """Patterns and index maps with which the backward pass returns d loss / d values directly.

        Edge gradients are computed only on edges, as two sampled products (all recurrent edges against the
        previous states, all forward edges against the current states), whatever the backend; the small
        dense parts come from ordinary products. `_grad_map` then picks each value's gradient out of
        [recurrent edges (CSR order), forward edges (CSR order), WinT, bias, Wout, bout].
        """
        n = self.n_nodes
        (r_rows, r_cols, r_ids), (f_rows, f_cols, f_ids) = r_block, f_block
        r_order, r_crow, r_col = _csr_structure(r_rows, r_cols, n)
        f_order, f_crow, f_col = _csr_structure(f_rows, f_cols, n)
        for name, value in (("_rcrow", r_crow), ("_rcol", r_col), ("_fcrow", f_crow), ("_fcol", f_col)):
            self.register_buffer(name, _index(value, torch.int32), persistent=False)
        n_edges = r_order.size + f_order.size
        base = n_edges + np.cumsum([0, n * self.n_inputs, n, n * self.n_outputs])
        grad_map = self._place_small_values(kind, a, b, position, base, -1)
        grad_map[r_ids[r_order]] = np.arange(r_order.size)
        grad_map[f_ids[f_order]] = r_order.size + np.arange(f_order.size)
        self.register_buffer("_grad_map", _index(grad_map), persistent=False)

    # ----------------------------------------------------------------------------------------------------
    # Materialisation: one scatter from the value vector to the blocks.
    def materialise(self, values: torch.Tensor, dense: bool | None = None) -> list[torch.Tensor]:
        """Blocks [WinT, bias, R, F_0.., Wout, bout] from the flat values, with one scatter.

        R and F_j are dense matrices (dense backend, or ``dense=True``) or CSR value vectors (sparse).
        """
        if not is_tracing() and values.shape != (self.n_values,):
            raise ValueError(f"expected {self.n_values} values, got shape {tuple(values.shape)}")
        n, n_in, n_out = self.n_nodes, self.n_inputs, self.n_outputs
        if dense or (dense is None and self.backend == "dense"):
            parts = values.new_zeros(self._dense_total).index_add(0, self._dense_dest, values).split(
                self._dense_segments)
            win, bias, r = parts[0].view(n, n_in), parts[1], parts[2].view(n, n)
            fs = [parts[3 + j].view(shape) for j, shape in enumerate(self.block_shapes)]
            return [win, bias, r, *fs, parts[-2].view(n, n_out), parts[-1]]
        small = values.new_zeros(self._small_total).index_add(0, self._small_dest, values)
        win, bias, wout, bout, _ = small.split(self._small_segments)
        edge_values = values.index_select(0, self.csr_ids).split(self.nnz)
        return [win.view(n, n_in), bias, *edge_values, wout.view(n, n_out), bout]

    def materialise_sequence(self, values: torch.Tensor,
                             sequence_csr: list[bool] | tuple[bool, ...] | None = None) -> list[torch.Tensor]:
        """Blocks for the training sequence pass: edge block j as CSR values where `sequence_csr[j]` (default: the
        current `self.sequence_csr`), else dense."""
        layout = self.sequence_csr if sequence_csr is None else sequence_csr
        if all(layout):
            return self.materialise(values, dense=False)
        dense = self.materialise(values, dense=True)
        if not any(layout):
            return dense
        csr_values = values.index_select(0, self.csr_ids).split(self.nnz)
        mid = [v if csr else d for d, v, csr in zip(dense[2:-2], csr_values, layout)]
        return [dense[0], dense[1], *mid, dense[-2], dense[-1]]

    def sequence_matrices(self, blocks: list[torch.Tensor], transposed: bool = False,
                          sequence_csr: list[bool] | tuple[bool, ...] | None = None) -> list[torch.Tensor]:
        """The edge blocks [R, F_0, ...] of `materialise_sequence` as operands (CSR or dense), or their transposes.

        `sequence_csr` says which blocks are CSR values (default: the current `self.sequence_csr`); the backward
        passes the choice its forward made, so a change in between cannot misread the saved blocks."""
        mid = blocks[2:-2]
        layout = self.sequence_csr if sequence_csr is None else sequence_csr
        return [self._csr(j, v, transposed) if csr else (v.t() if transposed else v)
                for j, (v, csr) in enumerate(zip(mid, layout))]

    def _csr(self, j: int, vals: torch.Tensor, transposed: bool = False) -> torch.Tensor:
        shape = (self.n_nodes, self.n_nodes) if j == 0 else self.block_shapes[j - 1]
        if transposed:
            return torch.sparse_csr_tensor(getattr(self, f"_crowt{j}"), getattr(self, f"_colt{j}"),
                                           vals.index_select(0, getattr(self, f"_torder{j}")), shape[::-1],
                                           check_invariants=False)
        return torch.sparse_csr_tensor(getattr(self, f"_crow{j}"), getattr(self, f"_col{j}"), vals, shape,
                                       check_invariants=False)

    def matrices(self, blocks: list[torch.Tensor], dense: bool | None = None):
        """(WinT, bias, R, [F_j], Wout, bout) as operands of `torch.addmm` (dense or CSR)."""
        win, bias, *mid, wout, bout = blocks
        if self.backend == "sparse" and not dense:
            mid = [self._csr(j, v) for j, v in enumerate(mid)]
        return win, bias, mid[0], list(mid[1:]), wout, bout

    # ----------------------------------------------------------------------------------------------------
    # Evaluation.
    def _structure(self):
        return self.order, self.position, self.sizes, self.offsets, self.remain, self.block_of, self.act_code

    def tick(self, mats, x: torch.Tensor, h: torch.Tensor, drive: torch.Tensor | None = None):
        """One tick in plain, differentiable and traceable tensor code: -> y (B, n_out), h_new (B, n)."""
        win, bias, r, fs, wout, bout = mats
        return kernels.tick(x, h, drive, win, bias, r, fs, wout, bout, self.order, self.position, self.sizes,
                            self.remain, self.block_of, self.act_code)

    def fast_tick(self, mats, x: torch.Tensor, h: torch.Tensor, drive: torch.Tensor | None = None):
        """One tick for inference (autograd off), with the in-place kernel.

        On the dense backend the kernel is traced once per device, dtype and drive/no-drive (the trace
        depends only on the structure and takes the weights as inputs; the batch size stays free), which
        unrolls the layer loop and makes it the cheapest to call. CSR operands cannot be trace inputs, so
        the sparse backend calls the scripted kernel.
        """
        win, bias, r, fs, wout, bout = mats
        if self.backend == "dense" and self.jit_inference:
            key = (x.device, x.dtype, drive is None)
            inputs = (x, h) + (() if drive is None else (drive,)) + (win, bias, r, *fs, wout, bout)
            traced = self._traced.get(key)
            if traced is None:
                traced = self._traced[key] = self._trace_tick(inputs, drive is not None, len(fs))
            if traced is not None:
                return traced(*inputs)
        s = x.new_empty(self.n_nodes, x.shape[0])
        y = x.new_empty(x.shape[0], self.n_outputs)
        h_new = kernels.scripted("tick_into")(x, h, drive, win, bias, r, fs, wout, bout, *self._structure(), s, y)
        return y, h_new

    def _trace_tick(self, inputs, has_drive: bool, n_blocks: int):
        structure = self._structure()
        n, n_out = self.n_nodes, self.n_outputs

        def infer(*args):
            x, h = args[0], args[1]
            drive = args[2] if has_drive else None
            win, bias, r, *rest = args[3:] if has_drive else args[2:]
            fs, wout, bout = rest[:n_blocks], rest[n_blocks], rest[n_blocks + 1]
            s = x.new_empty([n, x.shape[0]])
            y = x.new_empty([x.shape[0], n_out])
            h_new = kernels.tick_into(x, h, drive, win, bias, r, list(fs), wout, bout, *structure, s, y)
            return y, h_new

        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore", torch.jit.TracerWarning)
            warnings.simplefilter("ignore", DeprecationWarning)  # torch 2.13 deprecates torch.jit
            try:
                return torch.jit.trace(infer, inputs, check_trace=False)
            except Exception:  # pragma: no cover - tracing unavailable: use the scripted kernel
                self.jit_inference = False
                return None

    def __getstate__(self):
        state = dict(super().__getstate__())
        state["_traced"] = {}  # traced functions are rebuilt on demand, never pickled
        state["_fused_plan"] = None  # raw pointers into this process's arrays: rebuilt on demand
        return state

    # ----------------------------------------------------------------------------------------------------
    # The fused tick.
    def fused_plan(self) -> fused.Plan:
        if self._fused_plan is None:
            self._fused_plan = fused.make_plan(self._fused_arrays, self.n_nodes, self.n_inputs, self.n_outputs,
                                               self.act_code)
        return self._fused_plan

    def fused_ready(self, param: torch.Tensor, h: torch.Tensor, *tensors: torch.Tensor | None) -> bool:
        """Whether the fused kernel runs these tensors: switched on, built, and the state `h` (B, n), the other
        tensors and the owner's parameter `param` all on the CPU in one float dtype (float32 or float64), with
        B > 0; anything else takes the pure-PyTorch path."""
        if not self.use_fused or fused.library() is None:
            return False
        dtype = h.dtype
        if dtype not in (torch.float32, torch.float64) or h.shape[0] == 0:
            return False
        return all(t is None or (t.dtype == dtype and t.device.type == "cpu")
                   for t in (h, param, *tensors))

    def step(self, owner, x: torch.Tensor, h: torch.Tensor, drive: torch.Tensor | None = None,
             manual_backward: bool = True):
        """One tick with the fastest path for the current autograd mode: -> y (B, n_out), h_new (B, n).

        `owner` (a BrainRNN or a union) provides `values()` (differentiable) and `materialised()` (cached
        blocks and matrices for inference).
        """
        if is_tracing():  # plain differentiable ops on dense weights built from the parameters
            values = owner.values()
            return self.tick(self.matrices(self.materialise(values, dense=True), dense=True), x, h, drive)
        if x.dim() != 2 or x.shape[1] != self.n_inputs or h.shape != (x.shape[0], self.n_nodes):
            raise ValueError(f"expected x (B, {self.n_inputs}) and h (B, {self.n_nodes}), "
                             f"got {tuple(x.shape)} and {tuple(h.shape)}")
        if drive is not None and drive.shape != h.shape:
            raise ValueError(f"node_drive must have shape {tuple(h.shape)}, got {tuple(drive.shape)}")
        params = owner.value_parameters()  # once per tick: read by the checks and the cache key below
        needs_grad = self._needs_grad(params, x, h, drive)
        if (manual_backward or not needs_grad) and self.fused_ready(params[0], h, x, drive):
            d = None if drive is None else drive.unsqueeze(0)
            if needs_grad:
                ys, h_new = _FusedSequence.apply(self, x.unsqueeze(0), h, d, owner.values())
            else:
                ys, h_new, _ = fused.forward(self.fused_plan(), values_cached(owner, params),
                                             x.unsqueeze(0).contiguous(), h.contiguous(),
                                             None if d is None else d.contiguous())
            return ys[0], h_new
        if needs_grad:
            if not manual_backward:
                return self.tick(owner.materialised()[1], x, h, drive)
            ys, h_new = _LayeredSequence.apply(self, x.unsqueeze(0), h,
                                               None if drive is None else drive.unsqueeze(0), owner.values())
            return ys[0], h_new
        return self.fast_tick(owner.materialised()[1], x, h, drive)

    @staticmethod
    def _needs_grad(params, x, h, drive) -> bool:
        return torch.is_grad_enabled() and (
            any(p.requires_grad for p in params) or x.requires_grad or h.requires_grad
            or (drive is not None and drive.requires_grad))

    def run(self, owner, xs: torch.Tensor, h0: torch.Tensor, drives: torch.Tensor | None = None,
            manual_backward: bool = True):
        """T ticks: xs (T, B, n_in), h0 (B, n), drives (T, B, n) | None -> ys (T, B, n_out), h_T (B, n)."""
        if is_tracing():
            mats = self.matrices(self.materialise(owner.values(), dense=True), dense=True)
            ys, h = [], h0
            for t in range(xs.shape[0]):
                y, h = self.tick(mats, xs[t], h, None if drives is None else drives[t])
                ys.append(y)
            return torch.stack(ys), h
        if xs.dim() != 3 or xs.shape[2] != self.n_inputs:
            raise ValueError(f"inputs must have shape (T, B, {self.n_inputs}), got {tuple(xs.shape)}")
        if h0.shape != (xs.shape[1], self.n_nodes):
            raise ValueError(f"hidden state must have shape ({xs.shape[1]}, {self.n_nodes}), got {tuple(h0.shape)}")
        if drives is not None and drives.shape != (xs.shape[0], xs.shape[1], self.n_nodes):
            raise ValueError(f"node drive must have shape {(xs.shape[0], xs.shape[1], self.n_nodes)}")
        params = owner.value_parameters()
        needs_grad = self._needs_grad(params, xs, h0, drives)
        if (manual_backward or not needs_grad) and self.fused_ready(params[0], h0, xs, drives):
            if needs_grad:
                return _FusedSequence.apply(self, xs, h0, drives, owner.values())
            ys, h_T, _ = fused.forward(self.fused_plan(), values_cached(owner, params), xs.contiguous(),
                                       h0.contiguous(), None if drives is None else drives.contiguous())
            return ys, h_T
        if needs_grad and not manual_backward:
            mats = owner.materialised()[1]
            ys, h = [], h0
            for t in range(xs.shape[0]):
                y, h = self.tick(mats, xs[t], h, None if drives is None else drives[t])
                ys.append(y)
            return torch.stack(ys), h
        if needs_grad:
            return _LayeredSequence.apply(self, xs, h0, drives, owner.values())
        win, bias, r, fs, wout, bout = owner.materialised()[1]
        ys, h, _ = kernels.scripted("seq_forward")(xs, h0, drives, win, bias, r, fs, wout, bout, *self._structure())
        return ys, h


class _LayeredSequence(torch.autograd.Function):
    """T layered ticks from the flat value vector, with a hand-written backward through time.

    Inputs (core, xs (T, B, n_in), h0 (B, n), drives (T, B, n) | None, values (n_values,)); outputs
    ys (T, B, n_out) and h_T (B, n). The weights are materialised inside, without autograd, and the
    backward returns d loss / d values directly (see `LayeredCore._build_gradient_maps`).
    """

    @staticmethod
    def forward(ctx, core: LayeredCore, xs, h0, drives, values):
        layout = tuple(core.sequence_csr)  # which saved blocks are CSR values; the backward reads them the same way
        blocks = core.materialise_sequence(values, layout)
        win, bias, *_, wout, bout = blocks
        r, *fs = core.sequence_matrices(blocks, sequence_csr=layout)
        ys, h_T, S = kernels.scripted("seq_forward")(xs, h0, drives, win, bias, r, fs, wout, bout,
                                                      *core._structure())
        ctx.core = core
        ctx.sequence_csr = layout
        ctx.has_drive = drives is not None
        ctx.save_for_backward(xs, h0, S, *blocks)
        return ys, h_T

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, gys, gh):
        core: LayeredCore = ctx.core
        xs, h0, S, *blocks = ctx.saved_tensors
        T, B, n = xs.shape[0], xs.shape[1], core.n_nodes
        win, *_, wout, bout = blocks
        r_t, *f_t = core.sequence_matrices(blocks, transposed=True, sequence_csr=ctx.sequence_csr)
        gys = S.new_zeros(T, B, core.n_outputs) if gys is None else gys.contiguous()
        gh = S.new_zeros(B, n) if gh is None else gh
        G_all, g_state = kernels.scripted("seq_backward")(gys, gh, S, wout, r_t, f_t, core.order, core.sizes,
                                                          core.offsets, core.remain, core.block_of, core.act_code)
        need = ctx.needs_input_grad  # (core, xs, h0, drives, values)
        g_values = None
        if need[4]:
            # Time and batch form one axis of length T*B, so each gradient is one product for the sequence.
            Gp, Sp = G_all.view(n, T * B), S.view(n, T * B)
            # Recurrent edges multiply the previous tick's state (state order).
            Hp = torch.cat([h0.t().unsqueeze(1), S[:, :-1].index_select(0, core.position)], 1).view(n, T * B)
            gy = gys.view(T * B, core.n_outputs)
            g_values = torch.cat([
                _sampled(core._rcrow, core._rcol, Gp, Hp),
                _sampled(core._fcrow, core._fcol, Gp, Sp),
                (Gp @ xs.reshape(T * B, core.n_inputs)).view(-1),
                Gp.sum(1),
                (Sp @ gy).view(-1),
                gy.sum(0),
            ]).index_select(0, core._grad_map)
        g_xs = (G_all.view(n, T * B).t() @ win).view(T, B, core.n_inputs) if need[1] else None
        g_h0 = g_state.t() if need[2] else None
        g_drives = (G_all.view(n, T * B).index_select(0, core.position).t().reshape(T, B, n)
                    if ctx.has_drive and need[3] else None)
        return None, g_xs, g_h0, g_drives, g_values


class _FusedSequence(torch.autograd.Function):
    """T layered ticks on the fused kernel (`decentral.brain.fused`), with its hand-written backward through time.

    Same inputs and outputs as `_LayeredSequence`; the kernel reads the weights from `values` directly.
    """

    @staticmethod
    def forward(ctx, core: LayeredCore, xs, h0, drives, values):
        values, xs = values.contiguous(), xs.contiguous()
        ys, h_T, S = fused.forward(core.fused_plan(), values, xs, h0.contiguous(),
                                   None if drives is None else drives.contiguous())
        ctx.core = core
        ctx.has_drive = drives is not None
        ctx.save_for_backward(values, xs, S)
        return ys, h_T

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, gys, gh):
        core: LayeredCore = ctx.core
        values, xs, S = ctx.saved_tensors
        need = ctx.needs_input_grad  # (core, xs, h0, drives, values)
        g_values, g_xs, g_h0, g_drives = fused.backward(
            core.fused_plan(), values, xs, S, None if gys is None else gys.contiguous(),
            None if gh is None else gh.contiguous(), need[4], need[1], need[2], ctx.has_drive and need[3])
        return None, g_xs, g_h0, g_drives, g_values


def _sampled(crow: torch.Tensor, col: torch.Tensor, G: torch.Tensor, X: torch.Tensor) -> torch.Tensor:
    """(G @ X^T)[i, j] for the entries (i, j) of a CSR pattern only, in CSR order."""
    if col.shape[0] == 0:
        return G.new_zeros(0)
    pattern = torch.sparse_csr_tensor(crow, col, G.new_zeros(col.shape[0]), (G.shape[0], X.shape[0]),
                                      check_invariants=False)
    return torch.sparse.sampled_addmm(pattern, G, X.t(), beta=0.0).values()
