"""The training loop: a reward schedule, a run folder, checkpoints and resume around rsl_rl's algorithm.

One iteration, top to bottom (`train`, then `rollout_and_update`):
1. apply the schedule phase of this iteration (which agents learn, their reward weights);
2. roll out `num_steps_per_env` steps in every environment (`alg.act` -> `env.step` -> `alg.process_env_step`);
3. compute per-agent returns and advantages (`alg.compute_returns`) and update (`alg.update`);
4. every `eval_interval` iterations and at the end, evaluate the deterministic policy on seeds training never
   uses (the evaluator it is given: `decentral.evaluation.during_training`) and keep the best so far as `checkpoints/best.pt`;
5. log a row to `metrics.csv` / TensorBoard, advance the progress bar, checkpoint every `save_interval`.

The algorithm, storage, models and observation normalisation come from rsl_rl (plus the vector-reward
subclasses), built with rsl_rl's own construction function (`construct_algorithm`). The runner owns them
(composition, not rsl_rl's `OnPolicyRunner`): rsl_rl's `learn` loop has no notion of schedule phases or exact
resume, and its console logger would fight the progress bar.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import signal
import statistics
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from rsl_rl.utils import resolve_callable
from tqdm import tqdm

from decentral.adapters.rsl_vec_env import JointWalkerRslEnv
from decentral.algorithms.annealing import Annealing
from decentral.assembly.checkpoint import (
    best_evaluation,
    check_state_dict,
    checkpoint_path,
    latest_checkpoint,
    load_checkpoint,
    remove_stale_temp_files,
    rng_state,
    save_best_checkpoint,
    save_checkpoint,
    set_rng_state,
)
from decentral.assembly.parts import RunParts, assemble
from decentral.assembly.run_identity import check_checkpoint_identity, new_run_id, read_run_id, write_run_id
from decentral.assembly.training_evaluation import EVAL_COLUMNS, TrainingEvaluation, best_key
from decentral.cloning.teacher_term import teacher_weight
from decentral.config import Config, save_config
from decentral.controller.spec import ControllerSpec
from decentral.errors import UserError
from decentral.io import atomic_path
from decentral.runners import run_lock
from decentral.runners.metrics import MetricsLogger
from envs.joint_walker import AGENTS

#: What evaluates the policy during training (`decentral.evaluation.during_training.TrainingEvaluator`), built
#: from the run's parts: `due(iterations_done, total)` and `evaluate(actor, learning, iteration, env_steps)`.
#: The runner is handed one (`decentral.training.training_runner`) rather than importing the evaluation.
EvaluatorFactory = Callable[[RunParts], Any]


class DecentralRunner:
    """Builds the run from a `Config` (its parts: `decentral.assembly.parts.assemble`; environments, controller,
    algorithm) and trains it into `run_dir`.

    `controller_spec`: rebuild that controller (a spec or its `to_dict`) instead of one from the config's wiring.
    `evaluator`: builds the evaluation during training from the run's parts (`decentral.training.training_runner`
    passes `decentral.evaluation.during_training.TrainingEvaluator`); without one, `train` needs
    `run.eval_interval: 0`.
    """

    def __init__(self, config: Config, run_dir: Path | None, controller_spec: ControllerSpec | dict | None = None,
                 num_envs: int | None = None, evaluator: EvaluatorFactory | None = None) -> None:
        torch.set_num_threads(config.run.torch_threads)
        torch.manual_seed(config.run.seed)
        np.random.seed(config.run.seed)
        self.config = config
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.controller_kind = config.brain.controller
        self.parts = assemble(config, controller_spec, num_envs=num_envs)
        self.controller_spec = self.parts.controller_spec
        env = JointWalkerRslEnv(self.parts.vec_env(num_envs=num_envs), multi_agent=self.parts.multi_agent,
                                frozen_action=config.schedule.frozen_action, teacher=config.ppo.teacher_coef > 0,
                                fall_reward=config.ppo.train_fall_reward)
        env.reset(seed=config.run.seed)
        self.env = env
        self.cfg = self.parts.train_cfg
        alg_class = resolve_callable(self.cfg["algorithm"]["class_name"])
        with contextlib.redirect_stdout(io.StringIO()):  # rsl_rl prints every model it builds
            self.alg = alg_class.construct_algorithm(env.get_observations(), env, self.cfg, "cpu")
        self.annealing = Annealing.from_config(config.ppo)
        """Linear schedules of the learning rate, clip range and action std over `run.iterations`."""
        self.current_learning_iteration = 0
        self.schedule = self.parts.schedule  # phase starts in iterations, for this runner's env count
        self.phase: int | None = None
        self.env_steps = 0
        self.returns_window: deque[float] = deque(maxlen=100)
        self.evaluator = evaluator(self.parts) if evaluator is not None and config.run.eval_interval else None
        self.best: dict | None = None
        """The evaluation figures of `checkpoints/best.pt` (the best evaluation so far), None before the first."""
        self.run_id: str | None = None
        """This run's id (`decentral.assembly.run_identity`), stored in every checkpoint; None for an older run."""

    # -- schedule ---------------------------------------------------------------------------------

    def apply_phase(self, iteration: int, metrics: MetricsLogger | None = None) -> None:
        phase = self.schedule.phase_index(iteration)
        if phase == self.phase:
            return
        self.phase = phase
        if self.env.multi_agent:
            learning = self.schedule.learning(phase)
            self.env.set_learning(learning)
            self.env.set_reward_weights(self.schedule.reward_weights(phase))
            self.alg.learning = torch.as_tensor(learning)
        message = self.schedule.describe(phase) if self.env.multi_agent else "single-agent baseline: no schedule"
        tqdm.write(f"[iteration {iteration}] {message}")
        if metrics is not None:
            metrics.text("schedule", message, iteration)

    # -- checkpoints --------------------------------------------------------------------------------

    def checkpoint_payload(self) -> dict:
        return {
            "iteration": self.current_learning_iteration,
            "algorithm": self.alg.save(),
            "phase": self.phase,
            "rng": rng_state(),
            "env_steps": self.env_steps,
            "returns_window": list(self.returns_window),
            "controller_kind": self.controller_kind,
            "controller_spec": None if self.controller_spec is None else self.controller_spec.to_dict(),
            "config": dataclasses.asdict(self.config),
            **({} if self.run_id is None else {"run_id": self.run_id}),
        }

    def save_checkpoint(self) -> Path:
        assert self.run_dir is not None
        path = checkpoint_path(self.run_dir, self.current_learning_iteration)
        save_checkpoint(path, self.checkpoint_payload())
        return path

    def load_checkpoint(self, path: Path, restore_rng: bool = True) -> None:
        payload = load_checkpoint(path, expected_kind=self.controller_kind, training=True)
        if self.run_dir is not None:  # another run's checkpoint copied in is not continued as this run
            check_checkpoint_identity(self.run_dir, path, payload)
        check_state_dict(path, self.alg.actor, payload["algorithm"]["actor_state_dict"], "actor_state_dict")
        check_state_dict(path, self.alg.critic, payload["algorithm"]["critic_state_dict"], "critic_state_dict")
        try:
            self.alg.load(payload["algorithm"], load_cfg=None, strict=True)
        except (KeyError, ValueError, RuntimeError) as error:  # e.g. an optimiser state of other parameters
            reason = " ".join(str(error).split())[:200]
            raise UserError(f"checkpoint {path} cannot be loaded into this run: {type(error).__name__}: "
                            f"{reason}") from None
        self.current_learning_iteration = int(payload["iteration"])
        self.env_steps = int(payload.get("env_steps", 0))
        self.returns_window.extend(payload.get("returns_window", []))
        if restore_rng:
            set_rng_state(payload["rng"])
            # Box2D worlds cannot be saved: the environments start fresh episodes, seeded by the iteration.
            self.env.reset(seed=self.config.run.seed + 1_000_003 * self.current_learning_iteration)
            self.alg.actor.reset(hidden_state=None)
            self.alg.critic.reset(hidden_state=None)

    # -- training -----------------------------------------------------------------------------------

    def train(self, total_iterations: int, resume: bool = False, resume_from: Path | None = None) -> Path | None:
        """Train until `total_iterations` iterations are done (counting those of a resumed run).

        `resume` continues from the latest checkpoint, `resume_from` from that one (`decentral.runners.resume`
        checks a resume before this is called). Holds the run folder's lock throughout (`run_lock`; re-entrant,
        so a caller that took it already keeps it).
        """
        assert self.run_dir is not None
        with run_lock.locked(self.run_dir):
            return self._train_locked(total_iterations, resume, resume_from)

    def _train_locked(self, total_iterations: int, resume: bool, resume_from: Path | None) -> Path | None:
        if self.config.run.eval_interval and self.evaluator is None:
            raise ValueError(f"run.eval_interval is {self.config.run.eval_interval} but this runner has no evaluator: "
                             f"build it with decentral.training.training_runner (or set run.eval_interval: 0)")
        # Only under the lock: another writer's temporary files are not stale.
        remove_stale_temp_files(self.run_dir)  # left by a process killed mid-write (kill -9)
        if resume_from is None and resume:
            resume_from = latest_checkpoint(self.run_dir)
        # A fresh run gets a new id (uuid4: no RNG of training is touched); a resumed one keeps its own, or none.
        self.run_id = read_run_id(self.run_dir) if resume_from is not None else new_run_id()
        if resume_from is not None:
            self.load_checkpoint(resume_from)
            tqdm.write(f"resuming {self.run_dir} from {resume_from.name} "
                       f"(iteration {self.current_learning_iteration})")
        elif self.config.run.init_checkpoint:  # a fresh run from another checkpoint's actor (e.g. a clone)
            from decentral.cloning.warm_start import load_initial_actor

            tqdm.write(load_initial_actor(self.alg.actor, self.config, self.controller_spec))
        self.best = best_evaluation(self.run_dir) if resume_from is not None else None  # resume keeps the best
        # Only now: a resume whose checkpoint fails to load must leave the run's config.yaml as it was.
        save_config(self.config, self.run_dir / "config.yaml")
        if resume_from is None:
            write_run_id(self.run_dir, self.run_id)
        metrics = MetricsLogger(self.run_dir)
        metrics.truncate_after(self.current_learning_iteration - 1)
        stop = _StopRequest()
        bar = tqdm(total=total_iterations, initial=self.current_learning_iteration, unit="it",
                   disable=not self.config.run.progress, dynamic_ncols=True)
        last_saved = None
        try:
            obs = self.env.get_observations()
            self.alg.train_mode()
            while self.current_learning_iteration < total_iterations:
                iteration = self.current_learning_iteration
                self.apply_phase(iteration, metrics)
                if self.annealing.any:  # over the run's budget, so a longer `--resume` target keeps the line
                    self.annealing.apply(self.alg, iteration, self.config.run.iterations)
                if self.env.teacher is not None:  # the cloning term, decaying with the env steps done
                    self.alg.teacher_weight = teacher_weight(self.config.ppo.teacher_coef,
                                                             self.config.ppo.teacher_decay_steps, self.env_steps)
                obs, losses, collect_time, iteration_time = self.rollout_and_update(obs, between_steps=stop.check)
                self._check_finite(iteration, losses)
                batch = self.env.num_envs * self.cfg["num_steps_per_env"]
                row = self._metrics_row(iteration, self.env_steps + batch, losses, collect_time, iteration_time)
                evaluation = None
                if self.evaluator is not None and self.evaluator.due(iteration + 1, total_iterations):
                    evaluation = self.evaluate(iteration + 1, self.env_steps + batch)
                    row.update(evaluation.columns())
                    metrics.text("evaluation", evaluation.line(), iteration)
                metrics.log(row)
                # Counted as done only once logged: an interrupt before this line redoes the iteration.
                self.env_steps, self.current_learning_iteration = self.env_steps + batch, iteration + 1
                if evaluation is not None:
                    self.keep_if_best(evaluation)
                bar.update(1)
                bar.set_postfix(steps=self.env_steps, sps=f"{row['steps_per_s']:.0f}",
                                ret=f"{row['mean_return']:.1f}", phase=self.phase)
                if self.current_learning_iteration % self.config.run.save_interval == 0:
                    last_saved = self.save_checkpoint()
                stop.check()
        except KeyboardInterrupt:
            bar.close()
            path = self.save_checkpoint()
            tqdm.write(f"interrupted: saved {path} (iteration {self.current_learning_iteration}); "
                       f"continue with --resume")
            raise
        finally:
            bar.close()
            metrics.close()
            stop.restore()
        if last_saved is None or last_saved != checkpoint_path(self.run_dir, self.current_learning_iteration):
            last_saved = self.save_checkpoint()
        if self.config.run.export:
            tqdm.write(f"exporting policy.pt and policy.onnx into {self.run_dir / 'exported'} ...")
            self.export_policy(self.run_dir / "exported")
        return last_saved

    def evaluate(self, iterations_done: int, env_steps: int) -> TrainingEvaluation:
        """Deterministic episodes of the policy after `iterations_done` iterations (training's RNG untouched)."""
        learning = self.schedule.learning(self.phase) if self.env.multi_agent else np.ones(len(AGENTS), bool)
        return self.evaluator.evaluate(self.alg.get_policy(), learning, iterations_done, env_steps)

    def keep_if_best(self, evaluation: TrainingEvaluation) -> None:
        """Write `best.pt` when `evaluation` beats the best so far by `run.best_by` (ties keep the earlier one)."""
        by, figures = self.config.run.best_by, evaluation.as_dict()
        improved = self.best is None or best_key(figures, by) > best_key(self.best, by)
        if improved:
            save_best_checkpoint(self.run_dir, self.checkpoint_payload(), figures)
            self.best = figures
        best = self.best
        tqdm.write(f"[after {evaluation.iteration} iteration{'' if evaluation.iteration == 1 else 's'}] "
                   f"{evaluation.line()}; "
                   + ("new best (checkpoints/best.pt)" if improved else
                      f"best so far {best['mean_return']:.1f} at iteration {best['iteration']}"))

    def rollout_and_update(self, obs, between_steps=lambda: None):
        """One PPO iteration: roll out `num_steps_per_env` steps, compute returns, update.

        Returns (next observations, losses, collection seconds, iteration seconds).
        """
        start = time.perf_counter()
        with torch.inference_mode():
            for _ in range(self.cfg["num_steps_per_env"]):
                actions = self.alg.act(obs)
                obs, rewards, dones, extras = self.env.step(actions)
                self.alg.process_env_step(obs, rewards, dones, extras)
                between_steps()
            collect_time = time.perf_counter() - start
            self.alg.compute_returns(obs)
        losses = self.alg.update()
        return obs, losses, collect_time, time.perf_counter() - start

    def _metrics_row(self, iteration: int, env_steps: int, losses: dict, collect_time: float,
                     iteration_time: float) -> dict:
        stats = self.env.pop_episode_stats()
        self.returns_window.extend(stats["returns"])
        steps = self.env.num_envs * self.cfg["num_steps_per_env"]
        row = {
            "iteration": iteration,
            "env_steps": env_steps,
            "phase": self.phase,
            "steps_per_s": steps / iteration_time,
            "collect_s": collect_time,
            "learn_s": iteration_time - collect_time,
            "mean_return": statistics.fmean(self.returns_window) if self.returns_window else float("nan"),
            "native_reward_per_step": stats["native_reward_per_step"],
            "episodes": len(stats["returns"]),
            "episode_length": statistics.fmean(stats["lengths"]) if stats["lengths"] else float("nan"),
            "learning_rate": self.alg.learning_rate,
            "action_std": float(_std_parameter(self.alg.get_policy().distribution).detach().mean()),
            "clip_param": self.alg.clip_param,
        }
        if getattr(self.alg, "return_normalizer", None) is not None:
            row["return_std"] = float(self.alg.return_normalizer.std.mean())
        shaped = np.array(stats["shaped_returns"]) if stats["shaped_returns"] else None
        for k, agent in enumerate(AGENTS):
            row[f"shaped_return.{agent}"] = float(shaped[:, k].mean()) if shaped is not None else float("nan")
        row.update({f"loss.{key}": value for key, value in losses.items()})
        if self.env.teacher is not None:
            row["teacher_weight"] = self.alg.teacher_weight
        row.update({column: "" for column in EVAL_COLUMNS})  # filled on the iterations that evaluate
        return row

    # -- export ---------------------------------------------------------------------------------------

    def export_policy(self, folder: Path) -> Path:
        """TorchScript export of the deterministic policy (rsl_rl's path for the MLP; traced for BrainRNNs).

        Also writes `policy.onnx` beside it (`decentral.export.onnx_policy`).
        """
        folder.mkdir(parents=True, exist_ok=True)
        policy = self.alg.get_policy()
        from decentral.export.onnx_policy import export_policy_onnx, observation_layout

        layout = observation_layout(self.parts.walker.spec(), self.parts.reference.cycle_length)
        export_policy_onnx(policy, self.controller_kind, self.controller_spec, folder / "policy.onnx", layout)
        target = folder / "policy.pt"
        module = policy.as_jit().to("cpu").eval()
        if self.controller_spec is None:  # rsl_rl's MLP policy is scriptable
            exported = torch.jit.script(module)
        else:
            with torch.no_grad():
                exported = torch.jit.trace(module, module.get_dummy_inputs(), check_trace=False)
        with atomic_path(target) as tmp:
            exported.save(str(tmp))
        return target

    # -- checks -----------------------------------------------------------------------------------------

    def _check_finite(self, iteration: int, losses: dict[str, float]) -> None:
        """A non-finite loss or parameter stops training; the checkpoints written so far stay as they are."""
        if not self.cfg.get("check_for_nan", True):
            return
        bad = [f"loss `{key}`" for key, value in losses.items() if not np.isfinite(value)]
        for model_name, model in (("actor", self.alg.actor), ("critic", self.alg.critic)):
            bad += [f"{model_name} parameter `{name}`" for name, p in model.named_parameters()
                    if not torch.isfinite(p).all()]
        if bad:
            last = latest_checkpoint(self.run_dir) if self.run_dir is not None else None
            kept = f"the last good checkpoint is {last}" if last is not None else "no checkpoint was written yet"
            raise UserError(f"training diverged at iteration {iteration}: non-finite {', '.join(bad[:3])}"
                            f"{' and more' if len(bad) > 3 else ''}; {kept}")


def _std_parameter(distribution) -> torch.Tensor:
    """The action std per action dimension (rsl_rl's Gaussian keeps it as std or as log std)."""
    return distribution.std_param if distribution.std_type == "scalar" else distribution.log_std_param.exp()


class _StopRequest:
    """Ctrl-C / SIGTERM set a flag that the loop checks between environment steps.

    Raising from the signal handler itself could land inside a Box2D contact callback, whose SWIG wrapper
    swallows the exception (training then simply carried on); a flag is checked where it is safe. A second
    signal stops at once.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested = False
        self.previous = {}
        if threading.current_thread() is threading.main_thread():
            self.previous = {sig: signal.signal(sig, self._handle) for sig in self.SIGNALS}

    def _handle(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def check(self) -> None:
        if self.requested:
            raise KeyboardInterrupt

    def restore(self) -> None:
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
