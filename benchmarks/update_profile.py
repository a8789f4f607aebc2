"""Where one PPO update's time goes: seconds per phase, summed over the update's mini-batches.

    python benchmarks/update_profile.py [--chunks 0,8] [--repeats 3]

Collects one rollout of the default decentral config (and of the MLP baseline), then times the update's
phases per iteration (5 epochs x 4 mini-batches): the mini-batch generator, the actor's forward (the BrainRNN
union's sequence pass, the Gaussian's log-probability), the critic's forward, the loss, the backward pass
(the BrainRNN's hand-written backward through time included), gradient clipping and the Adam step; then
prints the top functions of one update by cProfile's own time. Runs on one torch thread.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import time
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.config import load_config  # noqa: E402
from decentral.runners.train_runner import DecentralRunner  # noqa: E402
from decentral.storage import ChunkBatch  # noqa: E402


def collected(config: Path, chunk: int) -> DecentralRunner:
    runner = DecentralRunner(load_config(config, ["run.progress=false", f"ppo.bptt_chunk_length={chunk}"]), None)
    runner.alg.train_mode()
    runner.apply_phase(10**9)
    obs = runner.env.get_observations()
    with torch.inference_mode():
        for _ in range(runner.cfg["num_steps_per_env"]):
            actions = runner.alg.act(obs)
            obs, rewards, dones, extras = runner.env.step(actions)
            runner.alg.process_env_step(obs, rewards, dones, extras)
        runner.alg.compute_returns(obs)
    return runner


def phases(runner: DecentralRunner, repeats: int) -> dict[str, float]:
    alg = runner.alg
    totals: dict[str, float] = {}

    def timed(name: str, start: float) -> None:
        totals[name] = totals.get(name, 0.0) + (time.perf_counter() - start) / repeats

    for _ in range(repeats):
        start = time.perf_counter()
        generator = (alg.storage.recurrent_mini_batch_generator if alg.actor.is_recurrent
                     else alg.storage.mini_batch_generator)
        batches = list(generator(alg.num_mini_batches, alg.num_learning_epochs))
        timed("mini-batch generator", start)
        for b in batches:
            start = time.perf_counter()
            alg.actor(b.observations, masks=b.masks, hidden_state=b.hidden_states[0], stochastic_output=True)
            log_prob = (alg.per_agent_log_prob(b.actions) if hasattr(alg, "per_agent_log_prob")
                        else alg.actor.get_output_log_prob(b.actions))
            timed("actor forward", start)
            start = time.perf_counter()
            if isinstance(b, ChunkBatch) and not alg.critic.is_recurrent:  # as VectorPPO.update does
                values = alg.critic(b.step_observations)
            else:
                values = alg.critic(b.observations, masks=b.masks, hidden_state=b.hidden_states[1])
            timed("critic forward", start)
            start = time.perf_counter()
            loss = (log_prob.exp() * (-(-b.advantages))).mean() + (values - b.returns).pow(2).mean()
            timed("loss", start)
            start = time.perf_counter()
            alg.optimizer.zero_grad()
            loss.backward()
            timed("backward", start)
            start = time.perf_counter()
            torch.nn.utils.clip_grad_norm_(alg.actor.parameters(), 1.0)
            torch.nn.utils.clip_grad_norm_(alg.critic.parameters(), 1.0)
            timed("gradient clipping", start)
            start = time.perf_counter()
            alg.optimizer.step()
            timed("Adam step", start)
    return totals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--chunks", default="0,8")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    setups = {f"decentral chunk={c}": (REPO / "configs" / "default.yaml", int(c)) for c in args.chunks.split(",")}
    setups["mlp_baseline"] = (REPO / "configs" / "mlp_baseline.yaml", 0)
    results, profiles = {}, {}
    for name, (config, chunk) in setups.items():
        runner = collected(config, chunk)
        results[name] = phases(runner, args.repeats)
        profiler = cProfile.Profile()
        profiler.enable()
        runner.alg.update()
        profiler.disable()
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(6)
        profiles[name] = text.getvalue()
    names = list(results)
    print("seconds per update (20 mini-batches), by phase")
    print(f"{'phase':>22} " + " ".join(f"{n:>20}" for n in names))
    for phase in results[names[0]]:
        print(f"{phase:>22} " + " ".join(f"{results[n][phase]:20.3f}" for n in names))
    print(f"{'total':>22} " + " ".join(f"{sum(results[n].values()):20.3f}" for n in names))
    for name, text in profiles.items():
        print(f"\n--- top functions of one update (own time), {name}")
        print("\n".join(line for line in text.splitlines() if line.strip())[-1200:])


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/update_profile.py", lambda argv: main()))
