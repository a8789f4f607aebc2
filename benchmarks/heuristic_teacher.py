"""The cloning teacher on the standard evaluation: gymnasium's scripted walker (`BipedalWalkerHeuristics`, the
`procedural` reference and `decentral clone`'s teacher) on the held-out seeds 7,000,000 + i, measured the way
`decentral evaluate` measures a controller (return with its 95% t-interval, falls with their Wilson interval,
the gait of the steady part), so that a cloned controller can be compared with its teacher on the same episodes.

A fall is what the evaluation counts (game over, or the hull off the left edge); the gait measures read the
observation each action led to, as `decentral.evaluation.rollout` does.

    python benchmarks/heuristic_teacher.py [--episodes 100] [--seed 7000000] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing

from decentral.config.seed_blocks import STANDARD_EPISODES, STANDARD_SEED  # noqa: E402


def teacher_episode(seed: int) -> dict:
    import numpy as np
    from gymnasium.envs.box2d.bipedal_walker import BipedalWalker, BipedalWalkerHeuristics

    from envs.joint_walker.spec import JOINT_ANGLE, LEG_CONTACT

    env, teacher = BipedalWalker(), BipedalWalkerHeuristics()
    obs, _ = env.reset(seed=seed)
    total, angles, contacts, terminated, truncated, steps = 0.0, [], [], False, False, 0
    while not (terminated or truncated):
        obs, reward, terminated, _, _ = env.step(teacher.step_heuristic(obs).copy())
        steps += 1
        truncated = steps >= 1600  # BipedalWalker-v3's time limit, as the evaluation's max_cycles
        total += reward
        angles.append(obs[JOINT_ANGLE])
        contacts.append(obs[list(LEG_CONTACT)])
    fell = bool(env.game_over or env.hull.position.x < 0)
    env.close()
    return {"return": total, "fell": fell, "length": steps, "angles": np.array(angles), "contacts": np.array(contacts)}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=STANDARD_EPISODES)
    parser.add_argument("--seed", type=int, default=STANDARD_SEED)
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = parser.parse_args(argv)
    from decentral.evaluation.gait import episode_gait, flat_gait, summarise_gait
    from decentral.evaluation.standard import standard_figures, standard_line

    episodes = [teacher_episode(args.seed + i) for i in range(args.episodes)]
    returns = [e["return"] for e in episodes]
    falls = sum(e["fell"] for e in episodes)
    gait = summarise_gait([episode_gait(e["angles"], e["contacts"]) for e in episodes])
    summary = {"episodes": len(episodes), "seed": args.seed, "mean_return": sum(returns) / len(returns),
               "falls": falls, **standard_figures(returns, falls), "gait": flat_gait(gait),
               "alternating": gait["alternating"], "alternating_episodes": gait["alternating_episodes"]}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"teacher (BipedalWalkerHeuristics), {len(episodes)} episodes, seeds {args.seed}-"
              f"{args.seed + len(episodes) - 1}: return {summary['mean_return']:.1f}, {standard_line(summary)}")
        flat = summary["gait"]
        print(f"gait: hips pass {gait['hip_crossings_hz']:.2f} times/s, hip phase "
              f"{gait['hip_phase_difference'] if gait['hip_phase_difference'] is None else round(gait['hip_phase_difference'], 2)} rad, "
              f"mean hip_0 - hip_1 {gait['hip_offset']:+.2f} rad, alternating: {'yes' if gait['alternating'] else 'no'} "
              f"({gait['alternating_episodes']} of {len(episodes)} episodes); {json.dumps(flat)}")
    return summary


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/heuristic_teacher.py", lambda argv: (main(argv), 0)[1]))
