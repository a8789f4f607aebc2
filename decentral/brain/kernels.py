"""The layered tick as plain tensor functions: one autograd-safe version and in-place versions without autograd.

Shapes and conventions (see `decentral.brain.core`): states are (nodes, batch) in *internal order* (nodes
sorted by layer, layer k = rows offsets[k]:offsets[k+1]); h and the drive come in *state order* (B, n) and
are permuted with `order` (internal position -> state index) and `position` (state index -> internal
position). Weight operands:

- win (n, n_in), bias (n): bias + observation input;
- r (n, n): recurrent edges (source layer >= destination layer) and delayed edges, rows = internal
  destination, columns = state-order source; it multiplies the previous tick's state;
- fs[j] (remain_k, size_k) for the layers k with block_of[k] = j >= 0: the forward and skip edges leaving
  layer k, rows = destinations among the later layers; it multiplies the current tick's layer-k output;
- wout (n, n_out), bout (n_out): the readout.

`r` and `fs` may be dense or sparse CSR; every product is a `torch.addmm`/`mm`, which accepts both.

The in-place functions (`tick_into`, `seq_forward`, `seq_backward`) write into preallocated buffers and use
`out=` / in-place products, which would break autograd; they run only where autograd is off (inference, and
inside the custom autograd Function of `decentral.brain.core`). They are TorchScript-compiled on first use
(`scripted`), which removes most of Python's per-op cost; `tick` stays plain so that `torch.jit.trace` of
a module records ordinary differentiable ops.
"""

from __future__ import annotations

import warnings
from typing import List, Optional, Tuple

import torch

ACT_CODES = {"tanh": 0, "sigmoid": 1, "relu": 2, "identity": 3}


def act(a: torch.Tensor, code: int) -> torch.Tensor:
    if code == 0:
        return torch.tanh(a)
    if code == 1:
        return torch.sigmoid(a)
    if code == 2:
        return torch.relu(a)
    return a


def act_into(a: torch.Tensor, code: int, out: torch.Tensor) -> None:
    if code == 0:
        torch.tanh(a, out=out)
    elif code == 1:
        torch.sigmoid(a, out=out)
    elif code == 2:
        torch.clamp_min(a, 0.0, out=out)
    else:
        out.copy_(a)


def act_backward_into(grad: torch.Tensor, y: torch.Tensor, code: int, out: torch.Tensor) -> None:
    """out = d loss / d pre-activation, from d loss / d output `grad` and the output `y` itself."""
    if code == 0:
        torch.ops.aten.tanh_backward(grad, y, grad_input=out)
    elif code == 1:
        torch.ops.aten.sigmoid_backward(grad, y, grad_input=out)
    elif code == 2:
        torch.ops.aten.threshold_backward(grad, y, 0.0, grad_input=out)
    else:
        out.copy_(grad)


def tick(x: torch.Tensor, h: torch.Tensor, drive: Optional[torch.Tensor], win: torch.Tensor, bias: torch.Tensor,
         r: torch.Tensor, fs: List[torch.Tensor], wout: torch.Tensor, bout: torch.Tensor, order: torch.Tensor,
         position: torch.Tensor, sizes: List[int], remain: List[int], block_of: List[int], code: int
         ) -> Tuple[torch.Tensor, torch.Tensor]:
    """One tick, autograd-safe: x (B, n_in), h (B, n) -> y (B, n_out), h_new (B, n)."""
    acc = torch.addmm(bias.unsqueeze(1), win, x.t())  # bias + input, (n, B), internal order
    acc = torch.addmm(acc, r, h.t())  # recurrent and delayed edges read the previous tick
    if drive is not None:
        acc = acc + drive.t().index_select(0, order)
    outs: List[torch.Tensor] = []
    for k in range(len(sizes) - 1):
        parts = acc.split([sizes[k], remain[k]], 0)  # [layer k, all later layers]
        a = act(parts[0], code)
        outs.append(a)
        j = block_of[k]
        # the forward and skip edges leaving layer k feed the current tick of every later layer
        acc = torch.addmm(parts[1], fs[j], a) if j >= 0 else parts[1]
    outs.append(act(acc, code))
    s = torch.cat(outs, 0)
    return torch.addmm(bout, s.t(), wout), s.index_select(0, position).t()


def tick_into(x: torch.Tensor, h: torch.Tensor, drive: Optional[torch.Tensor], win: torch.Tensor,
              bias: torch.Tensor, r: torch.Tensor, fs: List[torch.Tensor], wout: torch.Tensor, bout: torch.Tensor,
              order: torch.Tensor, position: torch.Tensor, sizes: List[int], offsets: List[int],
              remain: List[int], block_of: List[int], code: int, s: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """`tick` without autograd, writing the new internal state into `s` (n, B) and the readout into `y`.

    The accumulator of the later layers is updated in place and each layer's output is written straight
    into `s`, so a tick allocates almost nothing. Returns h_new (B, n) in state order.
    """
    acc = torch.addmm(bias.unsqueeze(1), win, x.t())
    acc.addmm_(r, h.t())
    if drive is not None:
        acc.add_(drive.t().index_select(0, order))
    # (not unsafe_split: its outputs are not annotated as aliases, and TorchScript would then reorder
    # the in-place writes below)
    acc_k = acc.split(sizes, 0)
    s_k = s.split(sizes, 0)
    L = len(sizes)
    for k in range(L - 1):
        act_into(acc_k[k], code, s_k[k])
        j = block_of[k]
        if j >= 0:
            acc.narrow(0, offsets[k + 1], remain[k]).addmm_(fs[j], s_k[k])
    act_into(acc_k[L - 1], code, s_k[L - 1])
    torch.addmm(bout, s.t(), wout, out=y)
    return s.index_select(0, position).t()


def seq_forward(xs: torch.Tensor, h0: torch.Tensor, drives: Optional[torch.Tensor], win: torch.Tensor,
                bias: torch.Tensor, r: torch.Tensor, fs: List[torch.Tensor], wout: torch.Tensor, bout: torch.Tensor,
                order: torch.Tensor, position: torch.Tensor, sizes: List[int], offsets: List[int],
                remain: List[int], block_of: List[int], code: int
                ) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """T ticks without autograd -> ys (T, B, n_out), h_T (B, n), internal states S (n, T, B).

    S is laid out (n, T, B) so that the weight gradients can use it as one (n, T*B) matrix without a copy.
    """
    T = xs.shape[0]
    B = xs.shape[1]
    S = xs.new_empty([position.shape[0], T, B])
    ys = xs.new_empty([T, B, wout.shape[1]])
    h = h0
    for t in range(T):
        d: Optional[torch.Tensor] = None
        if drives is not None:
            d = drives[t]
        h = tick_into(xs[t], h, d, win, bias, r, fs, wout, bout, order, position, sizes, offsets, remain,
                      block_of, code, S[:, t], ys[t])
    return ys, h, S


def seq_backward(gys: torch.Tensor, gh: torch.Tensor, S: torch.Tensor, wout: torch.Tensor, r_t: torch.Tensor,
                 f_t: List[torch.Tensor], order: torch.Tensor, sizes: List[int], offsets: List[int],
                 remain: List[int], block_of: List[int], code: int) -> Tuple[torch.Tensor, torch.Tensor]:
    """Backward through time -> d loss / d pre-activations G (n, T, B) and d loss / d h_0 (n, B), state order.

    `r_t` and `f_t[j]` are the transposes of `r` and `fs[j]`. Inside a tick the layers are visited in
    reverse: the gradient reaching layer k's output is its direct gradient (readout and next tick) plus
    f_t applied to the pre-activation gradients of the later layers, which are already known.
    """
    T = S.shape[1]
    B = S.shape[2]
    L = len(sizes)
    G_all = torch.empty_like(S)
    # the readout's share of d loss / d outputs, for all ticks at once: (n, T, B)
    GY = torch.mm(wout, gys.view(T * B, wout.shape[1]).t()).view(S.shape)
    g_state = gh.t()
    for i in range(T):
        t = T - 1 - i
        G = G_all[:, t]
        gs = GY[:, t] + g_state.index_select(0, order)  # d loss / d outputs of tick t
        gs_k = gs.split(sizes, 0)
        s_k = S[:, t].split(sizes, 0)
        G_k = G.split(sizes, 0)
        act_backward_into(gs_k[L - 1], s_k[L - 1], code, G_k[L - 1])
        for q in range(L - 1):
            k = L - 2 - q
            j = block_of[k]
            if j >= 0:
                gs_k[k].addmm_(f_t[j], G.narrow(0, offsets[k + 1], remain[k]))
            act_backward_into(gs_k[k], s_k[k], code, G_k[k])
        g_state = torch.mm(r_t, G)  # to the previous tick's state through the recurrent and delayed edges
    return G_all, g_state


_SCRIPTED: dict = {}


def scripted(name: str):
    """The TorchScript-compiled version of `tick_into`, `seq_forward` or `seq_backward` (compiled once).

    Falls back to the plain Python function if this torch build cannot script it.
    """
    fn = _SCRIPTED.get(name)
    if fn is None:
        plain = {"tick_into": tick_into, "seq_forward": seq_forward, "seq_backward": seq_backward}[name]
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)  # torch 2.13 deprecates torch.jit
                fn = torch.jit.script(plain)
        except Exception:  # pragma: no cover - TorchScript unavailable in this build
            fn = plain
        _SCRIPTED[name] = fn
    return fn
