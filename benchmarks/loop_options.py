"""Options for a faster training loop (issue 25), each timed against what the loop does now, in one run.

    python benchmarks/loop_options.py [--repeats 7] [--calls 400]

On the default config's controller (5 BrainRNNs + interface edges, one torch thread), prints microseconds per call
(median over `--repeats` interleaved rounds of `--calls` calls) of:

Rollout, one env step of 16 envs (autograd off):
- the union tick: the traced dense kernel (now) / the scripted kernel / the CSR recurrent block (the sparse
  backend's scripted kernel) / `torch.compile` of the plain tick (CPU inductor; compiled once, not timed);
- the observation normalisers' forward: four per-agent normalisers and a concatenation (now) / one normaliser over
  the concatenated observations (the same statistics: every agent's normaliser sees the same batches); and their
  statistics update, once per iteration over the rollout's rows.

Update, one mini-batch of the sequence pass (8 ticks x 64 sequences), forward + backward:
- the union's `forward_sequence` (now: input projection and readout inside each tick) / the same pass with the
  input projection of all ticks as one product before the loop and the readout of all ticks as one product
  after it (written here, as an option; checked equal to the current outputs before timing).

Ratios are printed beside each (option / now: below 1 is faster). The per-iteration cost of an option is its
per-call saving times 128 steps (rollout) or 20 mini-batches (update).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path
from typing import List, Optional

import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.brain import kernels  # noqa: E402
from decentral.brain.core import _LayeredSequence  # noqa: E402
from decentral.brain.union import BrainRNNUnion  # noqa: E402
from decentral.config import load_config  # noqa: E402
from decentral.runners.train_runner import DecentralRunner  # noqa: E402
from rsl_rl.modules import EmpiricalNormalization  # noqa: E402


def per_call_us(fn, calls: int) -> float:
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - start) / calls * 1e6


def interleaved(contenders: dict, repeats: int, calls: int) -> dict[str, float]:
    for fn in contenders.values():  # warm-up (and first-call compilation)
        fn()
    samples = {name: [] for name in contenders}
    for _ in range(repeats):
        for name, fn in contenders.items():
            samples[name].append(per_call_us(fn, calls))
    return {name: statistics.median(s) for name, s in samples.items()}


def report(title: str, medians: dict[str, float], per_iteration: int) -> None:
    print(title)
    base_name, base = next(iter(medians.items()))
    for name, us in medians.items():
        saving_ms = (base - us) * per_iteration / 1e3
        print(f"  {name:<58} {us:9.1f} us  {us / base:5.2f}x   saves {saving_ms:6.1f} ms/iteration")


# -- the update option: input projection and readout hoisted out of the tick loop --------------------------

def tick_core_into(acc: torch.Tensor, h: torch.Tensor, r: torch.Tensor, fs: List[torch.Tensor],
                   position: torch.Tensor, sizes: List[int], offsets: List[int], remain: List[int],
                   block_of: List[int], code: int, s: torch.Tensor) -> torch.Tensor:
    """`kernels.tick_into` from the point where the input projection is in `acc`, without the readout."""
    acc.addmm_(r, h.t())
    acc_k = acc.split(sizes, 0)
    s_k = s.split(sizes, 0)
    L = len(sizes)
    for k in range(L - 1):
        kernels.act_into(acc_k[k], code, s_k[k])
        j = block_of[k]
        if j >= 0:
            acc.narrow(0, offsets[k + 1], remain[k]).addmm_(fs[j], s_k[k])
    kernels.act_into(acc_k[L - 1], code, s_k[L - 1])
    return s.index_select(0, position).t()


def seq_forward_hoisted(xs: torch.Tensor, h0: torch.Tensor, drives: Optional[torch.Tensor], win: torch.Tensor,
                        bias: torch.Tensor, r: torch.Tensor, fs: List[torch.Tensor], wout: torch.Tensor,
                        bout: torch.Tensor, order: torch.Tensor, position: torch.Tensor, sizes: List[int],
                        offsets: List[int], remain: List[int], block_of: List[int], code: int):
    T = xs.shape[0]
    B = xs.shape[1]
    n = position.shape[0]
    S = xs.new_empty([n, T, B])
    # every tick's bias + input projection at once: (T, n, B)
    acc_all = torch.baddbmm(bias.view(1, n, 1).expand(T, n, B), win.expand(T, n, win.shape[1]), xs.transpose(1, 2))
    h = h0
    for t in range(T):
        h = tick_core_into(acc_all[t], h, r, fs, position, sizes, offsets, remain, block_of, code, S[:, t])
    ys = torch.addmm(bout, S.view(n, T * B).t(), wout).view(T, B, wout.shape[1])  # every tick's readout at once
    return ys, h, S


_HOISTED = {}


def hoisted_scripted():
    if "fn" not in _HOISTED:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            torch.jit.script(tick_core_into)  # compiled for the call inside the scripted sequence below
            _HOISTED["fn"] = torch.jit.script(seq_forward_hoisted)
    return _HOISTED["fn"]


class _HoistedSequence(_LayeredSequence):
    """The current autograd function with the hoisted forward (the backward reads the same saved tensors)."""

    @staticmethod
    def forward(ctx, core, xs, h0, drives, values):
        layout = tuple(core.sequence_csr)
        blocks = core.materialise_sequence(values, layout)
        win, bias, *_, wout, bout = blocks
        r, *fs = core.sequence_matrices(blocks, sequence_csr=layout)
        ys, h_T, S = hoisted_scripted()(xs, h0, drives, win, bias, r, fs, wout, bout, *core._structure())
        ctx.core, ctx.sequence_csr, ctx.has_drive = core, layout, drives is not None
        ctx.save_for_backward(xs, h0, S, *blocks)
        return ys, h_T


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--calls", type=int, default=400)
    args = parser.parse_args()
    torch.set_num_threads(1)
    runner = DecentralRunner(load_config(REPO / "configs" / "default.yaml", ["run.progress=false"]), None)
    actor = runner.alg.actor
    union: BrainRNNUnion = actor.union
    core = union.core
    core.use_fused = False  # the issue-25 options are variants of the pure-PyTorch tick (benchmarks/fused_tick.py: fused)
    num_envs, steps = runner.env.num_envs, runner.cfg["num_steps_per_env"]
    obs = runner.env.get_observations()
    print(f"default controller: {union.hidden_size} nodes in {len(union.nets)} networks, "
          f"{core.n_values} values; {num_envs} envs x {steps} steps/iteration, one torch thread")

    # -- rollout: the union tick --------------------------------------------------------------------------
    sparse = BrainRNNUnion([type(net).from_wiring({**net.wiring(), "backend": "sparse"}) for net in union.nets],
                           delayed_edges=union.delayed_edges, backend="sparse")
    sparse.load_state_dict(union.state_dict())
    with torch.inference_mode():
        xs = [x.contiguous() for x in actor._net_inputs(obs)]
        x = torch.cat(xs, 1)
        h = union.initial_state(num_envs)
        mats = union.materialised()[1]
        sparse_mats = sparse.materialised()[1]
        win, bias, r, fs, wout, bout = mats
        structure = core._structure()

        def scripted_tick():
            s = x.new_empty(core.n_nodes, num_envs)
            y = x.new_empty(num_envs, core.n_outputs)
            return kernels.scripted("tick_into")(x, h, None, win, bias, r, fs, wout, bout, *structure, s, y)

        def sparse_tick():
            return sparse.core.fast_tick(sparse_mats, x, h)

        plain = (core.order, core.position, core.sizes, core.remain, core.block_of, core.act_code)
        contenders = {
            "traced dense kernel (now)": lambda: core.fast_tick(mats, x, h),
            "scripted dense kernel": scripted_tick,
            "CSR recurrent block (sparse backend, scripted)": sparse_tick,
        }
        reference = core.fast_tick(mats, x, h)[1]
        try:
            compiled = torch.compile(lambda x_, h_: kernels.tick(x_, h_, None, win, bias, r, fs, wout, bout, *plain),
                                     dynamic=False)
            torch.testing.assert_close(compiled(x, h)[1], reference)
            contenders["torch.compile of the plain tick (inductor)"] = lambda: compiled(x, h)
        except Exception as error:  # noqa: BLE001 - report, do not fail the benchmark
            print(f"  torch.compile unavailable here: {type(error).__name__}: {str(error).splitlines()[0][:120]}")
        torch.testing.assert_close(sparse_tick()[1], reference)
        torch.testing.assert_close(scripted_tick(), reference)
        report(f"rollout: one union tick at batch {num_envs}", interleaved(contenders, args.repeats, args.calls),
               steps)

    # -- rollout: the observation normalisers ------------------------------------------------------------
    agent_obs = [obs[a] for a in actor.agents]
    dims = [o.shape[-1] for o in agent_obs]
    separate = [EmpiricalNormalization(d) for d in dims]
    joint = EmpiricalNormalization(sum(dims))
    for norm in (*separate, joint):
        norm.train()

    def per_agent():  # what `PerAgentActor.normalised` and the union's concatenation do every step
        return torch.cat([norm(o) for norm, o in zip(separate, agent_obs)], 1)

    def concatenated():
        return joint(torch.cat(agent_obs, 1))

    noise = torch.Generator().manual_seed(1)  # the update's once-per-iteration pass over the rollout's rows
    rows = [o.repeat(steps, 1) + torch.randn(steps * num_envs, o.shape[1], generator=noise) for o in agent_obs]

    def update_per_agent():
        for norm, o in zip(separate, rows):
            norm.update(o)

    def update_concatenated():
        joint.update(torch.cat(rows, 1))

    with torch.inference_mode():
        update_per_agent(), update_concatenated()
        torch.testing.assert_close(per_agent(), concatenated())  # same statistics, same outputs
        report(f"rollout: observation normalisers, forward, batch {num_envs}",
               interleaved({"four per-agent normalisers (now)": per_agent,
                            "one normaliser over the concatenation": concatenated}, args.repeats, args.calls), steps)
        report(f"update: observation normalisers' statistics, once per iteration over {num_envs * steps} rows",
               interleaved({"four per-agent normalisers (now)": update_per_agent,
                            "one normaliser over the concatenation": update_concatenated},
                           args.repeats, max(args.calls // 8, 20)), 1)

    # -- update: the sequence pass -------------------------------------------------------------------------
    T, B = 8, 64
    gen = torch.Generator().manual_seed(0)
    xs_seq = torch.randn(T, B, sum(union.n_inputs), generator=gen)
    h0 = union.initial_state(B, gen)
    values = union.values()

    def sequence(fn):
        def call():
            ys, h_T = fn.apply(core, xs_seq, h0, None, values)
            (ys.square().sum() + h_T.sum()).backward()
        return call

    ys_now, h_now = _LayeredSequence.apply(core, xs_seq, h0, None, values)
    ys_opt, h_opt = _HoistedSequence.apply(core, xs_seq, h0, None, values)
    torch.testing.assert_close(ys_opt, ys_now)
    torch.testing.assert_close(h_opt, h_now)
    mini_batches = runner.cfg["algorithm"]["num_mini_batches"] * runner.cfg["algorithm"]["num_learning_epochs"]
    report(f"update: sequence pass, {T} ticks x {B} sequences, forward + backward",
           interleaved({"projection and readout in each tick (now)": sequence(_LayeredSequence),
                        "projection and readout of all ticks as one product each": sequence(_HoistedSequence)},
                       args.repeats, max(args.calls // 8, 20)), mini_batches)


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/loop_options.py", lambda argv: main()))
