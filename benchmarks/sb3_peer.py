"""A peer trained here: Stable-Baselines3 PPO with rl-baselines3-zoo's BipedalWalker-v3 settings, in the standard evaluation.

    python benchmarks/sb3_peer.py train --budget 5000000 --seed 0 --out runs/sb3_peer/seed_0 [--n-envs 32] [--resume]
    python benchmarks/sb3_peer.py evaluate runs/sb3_peer/seed_0 [--checkpoint latest|STEPS|PATH] [--episodes 100]
        [--seed 7000000] [--out DIR] [--json]

`train` trains SB3's PPO on gymnasium's `BipedalWalker-v3` (`gym.make`, its 1600-step time limit) with the
hyper-parameters of rl-baselines3-zoo's `hyperparams/ppo.yml` entry for it (`ZOO_PPO` below: MlpPolicy, 32 envs,
n_steps 2048, batch 64, 10 epochs, gamma 0.999, GAE 0.95, lr 3e-4, clip 0.18, no entropy bonus, 5M steps) and
its `normalize: true`: a `VecNormalize` of observations and rewards with the zoo's gamma (0.999) and SB3's
defaults otherwise (clip 10). The zoo's own plumbing is kept too: `make_vec_env` (a `Monitor` per env, env j
seeded `seed + j` at its first reset), a `DummyVecEnv`, the model seeded with `seed`. SB3 stops at the first
whole rollout (n_envs x n_steps = 65,536 steps) at or past `--budget`, so 5,000,000 trains 5,046,272 steps.

A run folder holds `run.json` (settings, versions), `metrics.csv` (one row per PPO iteration: env steps, wall
minutes over all sessions, env steps/s of the iteration and of the run so far, the mean native return and
length of the last 100 training episodes (SB3's `Monitor`: the stochastic policy, the raw reward), SB3's
training statistics), `episodes.csv` (every training episode: env steps at its end, env, return, length) and
`checkpoints/`: about every `--checkpoint-every` env steps (at the first iteration past each multiple) and at the
end, `model_<STEPS>.zip` (SB3's save), `vecnormalize_<STEPS>.pkl` (the running statistics) and
`state_<STEPS>.json` (written last: a checkpoint is complete once it exists), each written atomically.
`--resume` continues from the newest complete checkpoint (to `--budget`, which may be raised); rows of the
CSVs past it are dropped, and the envs restart fresh episodes, seeded `seed + STEPS + j` (not the first
terrains again). Torch uses `--threads` threads (default 1: this machine's 2 cores run other trainings).

`evaluate` measures a checkpoint (default the newest) the way `decentral evaluate` measures a run: one
deterministic episode per terrain seed `seed + i` (default 100 episodes on the held-out 7,000,000 + i), each
in a fresh `gym.make("BipedalWalker-v3")` reset with that seed (the project's walkers are gymnasium's, reset
with the episode's seed, `envs.joint_walker.vector.WalkerBatch`: the same terrain and first observation, which
`tests/benchmarks/test_sb3_peer.py` checks), the SB3 policy's deterministic (mean) action on the observation
normalised with the checkpoint's frozen VecNormalize statistics (`training=False`, `norm_reward=False`), the
native return summed to the end (a fall, the finish, or 1600 steps), a fall = game over or the hull off the left
edge at the last step. The figures are `decentral.evaluation.rollout.summarise`'s (the standard evaluation's
t-interval, Wilson interval, share >= 300 and solved; distance, length, the gait measures); the imitation
score is null (the peer has no reference gait). Writes RUN/eval/summary.json (or --out DIR; strict JSON,
null for undefined values) and prints one line (`--json`: the summary).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.errors import UserError  # noqa: E402

PROG = "benchmarks/sb3_peer.py"
ENV_ID = "BipedalWalker-v3"
#: rl-baselines3-zoo, hyperparams/ppo.yml, BipedalWalker-v3 (read at commit 00128b5d46d497b772f3bd891ae9f520919e8971).
ZOO_SOURCE = "rl-baselines3-zoo hyperparams/ppo.yml, BipedalWalker-v3 (commit 00128b5d46d4)"
ZOO_N_ENVS = 32
ZOO_TIMESTEPS = 5_000_000
ZOO_PPO = {"policy": "MlpPolicy", "n_steps": 2048, "batch_size": 64, "gae_lambda": 0.95, "gamma": 0.999,
           "n_epochs": 10, "ent_coef": 0.0, "learning_rate": 3e-4, "clip_range": 0.18}
#: `normalize: true`: VecNormalize of observations and rewards; the zoo passes the algorithm's gamma.
ZOO_NORMALIZE = {"norm_obs": True, "norm_reward": True, "gamma": ZOO_PPO["gamma"]}
CHECKPOINT_EVERY = 100_000
INSTALL_HINT = "pip install -e '.[peers]'"
#: SB3's training statistics kept in metrics.csv (the logger's `train/` keys).
TRAIN_KEYS = ("approx_kl", "clip_fraction", "entropy_loss", "explained_variance", "loss", "policy_gradient_loss",
              "value_loss", "std", "learning_rate", "clip_range")
METRICS_COLUMNS = ("iteration", "env_steps", "wall_minutes", "steps_per_s", "mean_steps_per_s", "episodes",
                   "mean_return", "mean_length", *TRAIN_KEYS)
EPISODE_COLUMNS = ("env_steps", "env", "return", "length")


def require_sb3():
    """The `stable_baselines3` module, or a one-line error naming the extra to install."""
    try:
        import stable_baselines3
    except ImportError:
        raise UserError(f"stable-baselines3 is not installed (the SB3 peer needs it): {INSTALL_HINT}") from None
    return stable_baselines3


# ----- arguments ---------------------------------------------------------------------------------------------


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are `UserError`s: one line and exit 2 through `run_main`, like every benchmark."""

    def error(self, message):
        command = self.prog[len(PROG):].strip()  # the sub-command's parser: its name first
        raise UserError(f"{command}: {message}" if command else message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", metavar="train|evaluate")
    train = commands.add_parser("train", help="train SB3 PPO with the zoo's settings (resumable)")
    train.add_argument("--budget", type=int, default=ZOO_TIMESTEPS,
                       help=f"env steps (default {ZOO_TIMESTEPS:,}, the zoo's); whole rollouts, the last past it")
    train.add_argument("--seed", type=int, default=0, help="the model's seed; env j's first terrain seed + j")
    train.add_argument("--out", type=Path, required=True, metavar="RUN", help="the run folder")
    train.add_argument("--n-envs", type=int, default=ZOO_N_ENVS, help=f"parallel envs (default {ZOO_N_ENVS})")
    train.add_argument("--resume", action="store_true", help="continue the run in --out from its newest checkpoint")
    train.add_argument("--checkpoint-every", type=int, default=CHECKPOINT_EVERY, metavar="STEPS",
                       help=f"env steps between checkpoints (default {CHECKPOINT_EVERY:,}; also one at the end)")
    train.add_argument("--n-steps", type=int, default=ZOO_PPO["n_steps"],
                       help=f"rollout steps per env (default {ZOO_PPO['n_steps']}, the zoo's; smaller for smoke tests)")
    train.add_argument("--batch-size", type=int, default=ZOO_PPO["batch_size"],
                       help=f"minibatch size (default {ZOO_PPO['batch_size']}, the zoo's)")
    train.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    train.add_argument("--quiet", action="store_true", help="no status line per iteration")
    evaluate = commands.add_parser("evaluate", help="the standard evaluation of a checkpoint")
    evaluate.add_argument("run", type=Path, metavar="RUN", help="a run folder written by `train`")
    evaluate.add_argument("--checkpoint", default="latest", metavar="latest|STEPS|PATH",
                          help="latest (default: the newest complete checkpoint), its env steps, or a model_N.zip")
    evaluate.add_argument("--episodes", type=int, default=None, help="episodes (default 100, the standard evaluation)")
    evaluate.add_argument("--seed", type=int, default=None,
                          help="terrain seed of the first episode; episode i uses seed + i (default 7,000,000)")
    evaluate.add_argument("--out", type=Path, default=None, metavar="DIR", help="where summary.json goes (RUN/eval)")
    evaluate.add_argument("--json", action="store_true", help="print the summary as JSON instead of one line")
    evaluate.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        raise UserError("give a command: train or evaluate (--help for their options)")
    if not 1 <= args.threads <= 64:
        raise UserError(f"--threads must be in [1, 64], got {args.threads}")
    return train(args) if args.command == "train" else evaluate(args)


# ----- run folder --------------------------------------------------------------------------------------------


def _write_json(path: Path, data: dict) -> None:
    from decentral.io import atomic_write_text

    atomic_write_text(path, json.dumps(strict(data), indent=2, allow_nan=False) + "\n")


def strict(value):
    """`value` with every NaN / infinity as None and numpy scalars as Python numbers (strict JSON)."""
    import numpy as np

    if isinstance(value, dict):
        return {str(k): strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v) for v in value]
    if isinstance(value, np.ndarray):
        return strict(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def checkpoints(run: Path) -> dict[int, Path]:
    """`{env steps: model_<steps>.zip}` of the run's complete checkpoints (its state file written)."""
    found = {}
    for state in (run / "checkpoints").glob("state_*.json"):
        match = re.fullmatch(r"state_(\d+)\.json", state.name)
        steps = int(match.group(1)) if match else None
        if steps is not None and (run / "checkpoints" / f"model_{steps}.zip").is_file() \
                and (run / "checkpoints" / f"vecnormalize_{steps}.pkl").is_file():
            found[steps] = run / "checkpoints" / f"model_{steps}.zip"
    return dict(sorted(found.items()))


def resolve_checkpoint(run: Path, choice: str) -> tuple[Path, Path, int]:
    """(model zip, its VecNormalize pickle, env steps) for `--checkpoint` latest / STEPS / PATH."""
    if not (run / "run.json").is_file():
        raise UserError(f"{run} is not a run folder of {PROG} train (no run.json)")
    found = checkpoints(run)
    if choice == "latest":
        if not found:
            raise UserError(f"{run} has no complete checkpoint yet (checkpoints/state_N.json)")
        steps = max(found)
        model = found[steps]
    elif choice.isdigit():
        steps = int(choice)
        if steps not in found:
            raise UserError(f"{run} has no complete checkpoint at {steps} env steps; it has "
                            f"{', '.join(map(str, found)) or 'none'}")
        model = found[steps]
    else:
        model = Path(choice)
        match = re.fullmatch(r"model_(\d+)\.zip", model.name)
        if not model.is_file() or not match:
            raise UserError(f"--checkpoint {choice}: not latest, an env-step count or an existing model_N.zip")
        steps = int(match.group(1))
    stats = model.with_name(f"vecnormalize_{steps}.pkl")
    if not stats.is_file():
        raise UserError(f"{model} has no VecNormalize statistics beside it ({stats.name})")
    return model, stats, steps


def _read_rows(path: Path, up_to: int) -> list[dict]:
    """The rows of a CSV written by this script with env_steps <= up_to (a resume drops those past its checkpoint)."""
    import csv

    if not path.is_file():
        return []
    with path.open(newline="") as handle:
        return [row for row in csv.DictReader(handle) if int(row["env_steps"]) <= up_to]


def _write_rows(path: Path, columns, rows: list[dict]) -> None:
    import csv
    import io

    from decentral.io import atomic_write_text

    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buffer.getvalue())


# ----- training ----------------------------------------------------------------------------------------------


def make_training_env(n_envs: int, seed: int):
    """The zoo's training env: `make_vec_env` (Monitor per env, env j seeded seed + j), DummyVecEnv."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    return make_vec_env(ENV_ID, n_envs=n_envs, seed=seed, vec_env_cls=DummyVecEnv)


def _check_train_args(args) -> None:
    from decentral.config.seed_blocks import STANDARD_SEED

    if not 1 <= args.n_envs <= 1024:
        raise UserError(f"--n-envs must be in [1, 1024], got {args.n_envs}")
    if args.n_steps < 2 or args.batch_size < 2:
        raise UserError(f"--n-steps and --batch-size must be >= 2, got {args.n_steps} and {args.batch_size}")
    if args.batch_size > args.n_envs * args.n_steps:
        raise UserError(f"--batch-size {args.batch_size} exceeds a rollout (--n-envs x --n-steps = "
                        f"{args.n_envs * args.n_steps})")
    if args.budget < 1 or args.checkpoint_every < 1:
        raise UserError(f"--budget and --checkpoint-every must be >= 1, got {args.budget} and {args.checkpoint_every}")
    # Training terrains (seed + j, after a resume seed + steps + j) stay below the held-out block.
    if not 0 <= args.seed or args.seed + args.budget + args.n_envs * (args.n_steps + 1) >= STANDARD_SEED:
        raise UserError(f"--seed must be >= 0 and --seed + --budget below the standard evaluation's seeds "
                        f"({STANDARD_SEED:,}), got --seed {args.seed}, --budget {args.budget}")


def run_settings(args) -> dict:
    import gymnasium
    import stable_baselines3
    import torch

    ppo = {**ZOO_PPO, "n_steps": args.n_steps, "batch_size": args.batch_size}
    return {"kind": "sb3_peer", "env_id": ENV_ID, "seed": args.seed, "n_envs": args.n_envs, "ppo": ppo,
            "vec_normalize": ZOO_NORMALIZE, "zoo": ZOO_SOURCE,
            "zoo_settings": ppo == ZOO_PPO and args.n_envs == ZOO_N_ENVS,
            "versions": {"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__,
                         "gymnasium": gymnasium.__version__}}


def train(args) -> int:
    _check_train_args(args)
    require_sb3()
    import torch

    from decentral.io import prepare_output_folder
    from decentral.runners import run_lock

    run = args.out
    if (run / "run.json").is_file() and not args.resume:
        raise UserError(f"{run} already holds a run: pass --resume to continue it, or another --out")
    if args.resume and not (run / "run.json").is_file():
        raise UserError(f"--resume: {run} holds no run to continue (no run.json)")
    prepare_output_folder(run, "run folder")
    torch.set_num_threads(args.threads)
    with run_lock.locked(run, "wait for it to finish (or stop it), then try again"):
        return _train(args, run)


def _train(args, run: Path) -> int:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    settings = run_settings(args)
    if args.resume:
        stored = json.loads((run / "run.json").read_text())
        for key in ("seed", "n_envs", "ppo", "vec_normalize"):
            if stored.get(key) != settings[key]:
                raise UserError(f"--resume: {run}/run.json has {key} {stored.get(key)}, the command line "
                                f"{settings[key]} (resume with the run's own settings)")
    else:
        _write_json(run / "run.json", settings)
    found = checkpoints(run)
    done = max(found) if args.resume and found else 0
    state = json.loads((run / "checkpoints" / f"state_{done}.json").read_text()) if done else {"wall_minutes": 0.0}
    if done >= args.budget:
        print(f"{run}: already trained to {done:,} env steps (--budget {args.budget:,})", flush=True)
        return 0
    venv = make_training_env(args.n_envs, args.seed + done)
    if done:
        venv = VecNormalize.load(str(run / "checkpoints" / f"vecnormalize_{done}.pkl"), venv)
        venv.training, venv.norm_reward = True, ZOO_NORMALIZE["norm_reward"]
        model = PPO.load(found[done], env=venv, device="cpu")
    else:
        venv = VecNormalize(venv, **ZOO_NORMALIZE)
        model = PPO(env=venv, seed=args.seed, device="cpu", verbose=0, **settings["ppo"])
    metrics = _read_rows(run / "metrics.csv", done)
    episodes = _read_rows(run / "episodes.csv", done)
    recorder = _recorder(run, args, venv, metrics, episodes, done, float(state["wall_minutes"]))
    try:
        model.learn(total_timesteps=args.budget - done, callback=recorder, log_interval=None,
                    reset_num_timesteps=not done)
    finally:
        venv.close()
    minutes = recorder.wall_minutes()
    print(f"{run}: trained to {model.num_timesteps:,} env steps in {minutes:.1f} min over all sessions "
          f"({model.num_timesteps / max(minutes * 60, 1e-9):,.0f} env steps/s); evaluate it: "
          f"python {PROG} evaluate {run}", flush=True)
    return 0


def _recorder(run, args, venv, metrics, episodes, done, wall_before):
    """The training callback (its class is made here: SB3 is imported only once a run trains)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Recorder(BaseCallback):
        """Records every finished training episode, one metrics row per PPO iteration (after its update), a
        status line, and a checkpoint about every `--checkpoint-every` env steps and at the end."""

        def __init__(self, run, args, venv, metrics, episodes, done, wall_before):
            super().__init__(verbose=0)
            self.run, self.args, self.venv = run, args, venv
            self.metrics, self.episodes = metrics, episodes
            self.logged = self.saved = done
            self.wall_before = wall_before
            self.rollout = args.n_envs * args.n_steps

        def wall_minutes(self) -> float:
            return self.wall_before + (time.perf_counter() - self.start) / 60

        def _on_training_start(self) -> None:
            self.start = self.last_time = time.perf_counter()

        def _on_step(self) -> bool:
            for j, info in enumerate(self.locals["infos"]):
                episode = info.get("episode")
                if episode is not None:  # Monitor's record: the raw (native) return and length
                    self.episodes.append({"env_steps": self.num_timesteps, "env": j,
                                          "return": round(float(episode["r"]), 4), "length": int(episode["l"])})
            return True

        def _on_rollout_start(self) -> None:  # after the previous iteration's update
            self._iteration_done(final=False)

        def _on_training_end(self) -> None:
            self._iteration_done(final=True)

        def _iteration_done(self, final: bool) -> None:
            steps = self.num_timesteps
            if steps > self.logged:
                self._log(steps)
            if steps > self.saved and (final or steps // self.args.checkpoint_every
                                       > self.saved // self.args.checkpoint_every):
                self._save(steps)

        def _log(self, steps: int) -> None:
            import numpy as np

            now = time.perf_counter()
            minutes = self.wall_minutes()
            last = self.episodes[-100:]
            values = self.model.logger.name_to_value
            row = {"iteration": steps // self.rollout, "env_steps": steps, "wall_minutes": round(minutes, 4),
                   "steps_per_s": round((steps - self.logged) / max(now - self.last_time, 1e-9), 1),
                   "mean_steps_per_s": round(steps / max(minutes * 60, 1e-9), 1), "episodes": len(self.episodes),
                   "mean_return": float(np.mean([float(e["return"]) for e in last])) if last else math.nan,
                   "mean_length": float(np.mean([float(e["length"]) for e in last])) if last else math.nan,
                   **{key: values.get(f"train/{key}", math.nan) for key in TRAIN_KEYS}}
            self.metrics.append(row)
            self.logged, self.last_time = steps, now
            _write_rows(self.run / "metrics.csv", METRICS_COLUMNS, self.metrics)
            _write_rows(self.run / "episodes.csv", EPISODE_COLUMNS, self.episodes)
            if not self.args.quiet:
                left = (self.args.budget - steps) / max(row["steps_per_s"], 1e-9) / 60
                recent = f"mean return (last {len(last)} episodes) {row['mean_return']:.1f}" if last else "no episode yet"
                print(f"{self.run}: {steps:,}/{self.args.budget:,} env steps ({100 * steps / self.args.budget:.0f}%), "
                      f"{row['steps_per_s']:,.0f} env steps/s, {minutes:.1f} min, {recent}, about {max(left, 0):.0f} "
                      f"min left", flush=True)

        def _save(self, steps: int) -> None:
            from decentral.io import atomic_path

            folder = self.run / "checkpoints"
            folder.mkdir(exist_ok=True)
            with atomic_path(folder / f"vecnormalize_{steps}.pkl") as tmp:
                self.venv.save(str(tmp))
            with atomic_path(folder / f"model_{steps}.zip") as tmp:
                self.model.save(tmp)  # the temporary name has a suffix: SB3 writes to it as it is
            _write_json(folder / f"state_{steps}.json", {"env_steps": steps, "wall_minutes": self.wall_minutes(),
                                                         "episodes": len(self.episodes)})
            self.saved = steps

    return Recorder(run, args, venv, metrics, episodes, done, wall_before)


# ----- evaluation --------------------------------------------------------------------------------------------


def load_peer(model_path: Path, stats_path: Path):
    """(the PPO model, its VecNormalize frozen: training=False, norm_reward=False)."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    stats = VecNormalize.load(str(stats_path), DummyVecEnv([lambda: gym.make(ENV_ID)]))
    stats.training, stats.norm_reward = False, False
    return PPO.load(model_path, device="cpu"), stats


def peer_first_observation(seed: int):
    """The first observation of the gym env the peer acts in, reset with `seed` (what evaluation episode i sees
    for seed + i)."""
    import gymnasium as gym

    env = gym.make(ENV_ID)
    try:
        return env.reset(seed=seed)[0]
    finally:
        env.close()


def run_peer_episodes(model, stats, seeds: list[int]) -> list:
    """Deterministic episodes of the peer, episode i in a fresh `gym.make(ENV_ID)` reset with `seeds[i]`, all at
    once (one batched policy call per tick); as `decentral.evaluation.rollout.EpisodeTrace`s (the imitation terms
    NaN: the peer has no reference gait)."""
    import gymnasium as gym
    import numpy as np

    from decentral.evaluation.rollout import EpisodeTrace
    from envs.joint_walker.spec import JOINT_ANGLE, JOINT_SPEED, LEG_CONTACT

    n = len(seeds)
    envs = [gym.make(ENV_ID) for _ in seeds]
    try:
        obs = np.stack([env.reset(seed=int(seed))[0] for env, seed in zip(envs, seeds)])
        walkers = [env.unwrapped for env in envs]
        hull_x = [[w.hull.position.x] for w in walkers]
        stepped = [[] for _ in range(n)]
        actions = [[] for _ in range(n)]
        returns, fell = [0.0] * n, [False] * n
        running = np.ones(n, dtype=bool)
        while running.any():
            live = np.flatnonzero(running)
            action, _ = model.predict(stats.normalize_obs(obs[live]), deterministic=True)  # clipped to [-1, 1]
            for k, j in enumerate(live):
                o, reward, terminated, truncated, _ = envs[j].step(action[k])
                obs[j] = o
                walker = walkers[j]
                x = walker.hull.position.x
                stepped[j].append(o)
                actions[j].append(action[k])
                hull_x[j].append(x)
                returns[j] += float(reward)
                fell[j] = bool(walker.game_over or x < 0)
                if terminated or truncated:  # gym's TimeLimit: 1600 steps, the project's max_cycles
                    running[j] = False
    finally:
        for env in envs:
            env.close()
    traces = []
    for j in range(n):
        raw = np.array(stepped[j], dtype=np.float32)
        steps = len(raw)
        traces.append(EpisodeTrace(
            joint_angles=raw[:, JOINT_ANGLE], joint_speeds=raw[:, JOINT_SPEED], actions=np.array(actions[j]),
            hull_velocity=raw[:, 2:4], hull_x=np.array(hull_x[j]), native_return=returns[j], length=steps,
            fell=fell[j], pose_rewards=np.full((steps, 4), np.nan), velocity_rewards=np.full((steps, 4), np.nan),
            contacts=raw[:, list(LEG_CONTACT)]))
    return traces


def evaluate(args) -> int:
    from decentral.commands.common import check_episode_options
    from decentral.config.seed_blocks import STANDARD_EPISODES, STANDARD_SEED
    from decentral.io import check_writable_folder

    args.episodes = STANDARD_EPISODES if args.episodes is None else args.episodes
    args.seed = STANDARD_SEED if args.seed is None else args.seed
    check_episode_options(args.episodes, args.seed)
    model_path, stats_path, steps = resolve_checkpoint(args.run, args.checkpoint)
    out = args.out or args.run / "eval"
    check_writable_folder(out, "evaluation folder", "" if args.out else "pass --out DIR to write elsewhere")
    require_sb3()
    import torch

    from decentral.evaluation.rollout import summarise
    from decentral.evaluation.standard import standard_line

    torch.set_num_threads(args.threads)
    model, stats = load_peer(model_path, stats_path)
    seeds = [args.seed + i for i in range(args.episodes)]
    start = time.perf_counter()
    summary = summarise(run_peer_episodes(model, stats, seeds))
    settings = json.loads((args.run / "run.json").read_text())
    standard = (args.episodes, args.seed) == (STANDARD_EPISODES, STANDARD_SEED)
    summary.update({
        "imitation": None, "imitation_per_episode": None,
        "imitation_kind": "not measured: the SB3 peer imitates no reference gait",
        "run_dir": str(args.run), "checkpoint": str(model_path), "iteration": steps // (settings["n_envs"] *
                                                                                        settings["ppo"]["n_steps"]),
        "env_steps": steps, "checkpoint_choice": args.checkpoint, "seed": args.seed, "checkpoint_notes": [],
        "controller": f"stable-baselines3 PPO {settings['ppo']['policy']}, {ZOO_SOURCE}"
                      + ("" if settings.get("zoo_settings") else " (changed: see run.json)"),
        "vec_normalize": "the checkpoint's statistics, frozen (training=False, norm_reward=False)",
        "env": f"gymnasium {ENV_ID} (gym.make), episode i reset with seed + i",
        "standard_evaluation": standard, "evaluation_seconds": round(time.perf_counter() - start, 1), "files": [],
    })
    out.mkdir(parents=True, exist_ok=True)
    _write_json(out / "summary.json", summary)
    if args.json:
        print(json.dumps(strict(summary), indent=2, allow_nan=False))
    else:
        which = "the standard evaluation" if standard else "not the standard evaluation (--episodes/--seed changed)"
        print(f"{args.run} ({model_path.name}, {steps:,} env steps): {args.episodes} deterministic episodes, seeds "
              f"{seeds[0]}-{seeds[-1]} ({which}): {standard_line(summary)}; wrote {out}/summary.json")
    return 0


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main(PROG, main))
