"""Iteration 0 from one rollout: the PPO update's losses on the fused tick and on the pure-PyTorch one.

    python benchmarks/fused_update_equal.py

Per seed (0, 1) of the default config: one rollout of 16 envs x 128 steps on the fused tick, with the action
means of a pure-PyTorch twin on the same states beside it, then the update of iteration 0 (the schedule's first
phase) on both from the same storage. Prints the largest action-mean difference and each loss on both paths.
"""
import argparse
import copy
import sys
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.brain.core import LayeredCore  # noqa: E402
from decentral.config import load_config  # noqa: E402
from decentral.runners.train_runner import DecentralRunner  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)  # no options: --help, or a usage error
    torch.set_num_threads(1)
    for seed in (0, 1):
        runner = DecentralRunner(load_config(REPO / "configs" / "default.yaml",
                                             ["run.progress=false", f"run.seed={seed}"]), None)
        runner.alg.train_mode()
        runner.apply_phase(0)
        obs = runner.env.get_observations()
        twin = copy.deepcopy(runner.alg)
        for module in twin.actor.modules():
            if isinstance(module, LayeredCore):
                module.use_fused = False
        gaps = []
        with torch.inference_mode():
            for _ in range(runner.cfg["num_steps_per_env"]):
                state = runner.alg.actor.hidden_state
                twin.actor.hidden_state = None if state is None else state.clone()
                pure_mean = twin.actor(obs, stochastic_output=False).clone()
                actions = runner.alg.act(obs)
                gaps.append((runner.alg.actor.output_mean - pure_mean).abs().max().item())
                obs, rewards, dones, extras = runner.env.step(actions)
                runner.alg.process_env_step(obs, rewards, dones, extras)
            runner.alg.compute_returns(obs)
        twin.storage = copy.deepcopy(runner.alg.storage)
        fused_losses, pure_losses = runner.alg.update(), twin.update()
        print(f"seed {seed}: rollout action means, fused vs pure-PyTorch tick on the same states: "
              f"max |diff| {max(gaps):.2e}")
        for key in fused_losses:
            a, b = float(fused_losses[key]), float(pure_losses[key])
            print(f"  {key}: fused {a:.9g} pure {b:.9g} |diff| {abs(a - b):.2e} rel {abs(a - b) / max(abs(b), 1e-30):.2e}")


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/fused_update_equal.py", lambda argv: main(argv)))
