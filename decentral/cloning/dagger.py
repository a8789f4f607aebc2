"""The DAgger loop and the checkpoint it writes.

Iteration k (k = 0 .. iterations - 1):
1. roll out the mixture (teacher with probability beta_k = beta * beta_decay**k, else the student) in `num_envs`
   real walkers for `rollout_steps` steps from fresh episodes, labelling every visited state with the teacher's
   action (`decentral.cloning.dataset.collect`);
2. add the episodes to the aggregate and feed their observations to the actor's normalisers;
3. fit the actor on the whole aggregate (`decentral.cloning.fit.fit`, `epochs` passes);
4. measure the action error on held-out teacher states: teacher-driven episodes on seeds no rollout uses
   (`HELDOUT_SEED` + j), the student's recurrent state run along them.
At the end the student alone drives held-out episodes too (beta 0, same seeds), labelled by the teacher: the
error where the student's own mistakes take it, which the teacher-state error cannot show.

Seeds: rollout k starts env j at `ROLLOUT_SEED + 1,024 k + j`, the held-out episodes at `HELDOUT_SEED + j`
(`decentral.config.seed_blocks`); no other block meets them (training's `run.seed + j`, its evaluation's 1,000,000 + i,
the robustness suite's 3,000,000 + i, the standard evaluation's 7,000,000 + i). `run.seed` seeds the controller's
initialisation and the beta draws; two seeds see the same terrains, and different states once their students
differ.

The checkpoint (`checkpoints/model_0.pt`, iteration 0) is a stripped decentral checkpoint (the actor only, like a
shipped controller): `decentral evaluate RUN_DIR` evaluates it, `decentral train --set run.init_checkpoint=...`
starts PPO from it (`decentral.cloning.warm_start`). Its `phase` is a schedule phase in which every agent learns,
so evaluation runs every cloned network (a phase with frozen agents would replace theirs by reference actions).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

# CloneSettings is re-exported: `decentral.cloning.dagger` is where the loop and its settings are used together.
from decentral.cloning.settings import HELDOUT_SEED, MAX_ENVS, ROLLOUT_SEED, CloneSettings  # noqa: F401
from decentral.config import Config
from decentral.errors import UserError


@dataclass
class CloneResult:
    """What `clone` wrote and measured: the checkpoint, the final figures and one row per DAgger iteration."""

    checkpoint: Path
    figures: dict
    history: list[dict] = field(default_factory=list)


def all_learning_phase(config: Config) -> int:
    """A schedule phase in which every agent learns (the last such), for the checkpoint's `phase`."""
    from decentral.assembly.schedule import RewardSchedule

    schedule = RewardSchedule.for_config(config)
    full = [i for i in range(len(config.schedule.phases)) if schedule.learning(i).all()]
    if not full:
        raise UserError("the config's schedule has no phase in which every agent learns, so an evaluation of the "
                        "cloned controller would replace some agents' actions by the reference's; add one (e.g. "
                        "learn: [all])")
    return full[-1]


def _with_workers_for(config: Config, num_envs: int) -> Config:
    """`config` with `env.workers` at most `num_envs`: the rollout and held-out batches (`--num-envs`,
    `--heldout-envs`) need not have as many walkers as training's `env.num_envs`, which the workers were set for
    (each worker process steps at least one walker)."""
    if config.env.workers <= num_envs:
        return config
    return dataclasses.replace(config, env=dataclasses.replace(config.env, workers=num_envs))


def clone(config: Config, run_dir: Path, settings: CloneSettings, progress: bool = True,
          log=print) -> CloneResult:
    """Run DAgger for `config`'s controller and write `run_dir` (see the module docstring)."""
    from tqdm import tqdm

    from decentral.cloning.dataset import Dataset, collect
    from decentral.cloning.fit import action_error, fit, label_variance, update_normalizers
    from decentral.controller.registry import is_single_agent
    from decentral.assembly.parts import assemble
    from decentral.assembly.parts import controller_spec_for, make_vec_env

    settings.check()
    if is_single_agent(config.brain.controller):
        raise UserError(f"decentral clone teaches per-joint controllers; brain.controller "
                        f"`{config.brain.controller}` is the single-agent baseline")
    phase = all_learning_phase(config)
    torch.set_num_threads(config.run.torch_threads)
    torch.manual_seed(config.run.seed)
    rng = np.random.default_rng(config.run.seed)
    spec = controller_spec_for(config)
    actor = assemble(config, spec).build_actor()
    actor.eval()
    optimizer = torch.optim.Adam([p for p in actor.parameters() if p.requires_grad], lr=settings.learning_rate)
    with contextlib.redirect_stdout(io.StringIO()):
        env = make_vec_env(_with_workers_for(config, settings.num_envs), num_envs=settings.num_envs, seed=ROLLOUT_SEED)
        heldout_env = make_vec_env(_with_workers_for(config, settings.heldout_envs), num_envs=settings.heldout_envs,
                                   seed=HELDOUT_SEED)
    started = time.perf_counter()
    try:
        # Held-out teacher states: the teacher drives (beta 1), so the states are the teacher's own.
        heldout, _ = collect(actor, heldout_env, 1.0, settings.rollout_steps, HELDOUT_SEED, rng)
        scale = label_variance(heldout)
        log(f"held-out teacher states: {sum(len(e) for e in heldout):,} steps in {len(heldout)} episodes "
            f"(seeds {HELDOUT_SEED}+j); label variance {scale:.4f} (the error of the best constant action)")
        data = Dataset()
        history: list[dict] = []
        teacher_steps = 0
        bar = tqdm(total=settings.iterations, unit="it", disable=not progress, dynamic_ncols=True, desc="dagger")
        try:
            for k in range(settings.iterations):
                beta = settings.beta_at(k)
                seed = ROLLOUT_SEED + MAX_ENVS * k
                episodes, stats = collect(actor, env, beta, settings.rollout_steps, seed, rng)
                data.add(episodes)
                teacher_steps += stats.teacher_steps
                update_normalizers(actor, episodes)
                loss = fit(actor, data.episodes, epochs=settings.epochs, chunk=settings.chunk,
                           batch=settings.batch, optimizer=optimizer, rng=rng)
                error = action_error(actor, heldout)
                row = {"iteration": k, "beta": beta, "rollout_steps": stats.steps,
                       "rollout_teacher_steps": stats.teacher_steps, "rollout_falls": stats.falls,
                       "rollout_episodes_finished": stats.episodes_finished, "aggregate_steps": data.steps,
                       "fit_loss": loss, "heldout_teacher_mse": error["mse"],
                       "wall_s": round(time.perf_counter() - started, 1)}
                history.append(row)
                bar.update(1)
                bar.set_postfix(beta=f"{beta:.3g}", data=data.steps, mse=f"{error['mse']:.4f}")
                tqdm.write(f"[dagger {k + 1}/{settings.iterations}] beta {beta:.3g}: {stats.steps:,} steps "
                           f"({stats.teacher_steps:,} by the teacher, {stats.falls} falls), aggregate "
                           f"{data.steps:,}; fit loss {loss:.4f}; held-out teacher-state MSE {error['mse']:.4f}")
        finally:
            bar.close()
        final = action_error(actor, heldout)
        # The student alone on the held-out seeds, labelled by the teacher running alongside.
        on_policy, on_stats = collect(actor, heldout_env, 0.0, settings.rollout_steps, HELDOUT_SEED, rng)
        student = action_error(actor, on_policy)
    finally:
        env.close()
        heldout_env.close()
    figures = {
        "heldout_teacher_mse": final["mse"],
        **{f"heldout_teacher_{k}": v for k, v in final.items() if k.startswith("mse.")},
        "heldout_teacher_steps": final["steps"],
        "heldout_label_variance": scale,
        "heldout_student_mse": student["mse"],
        "heldout_student_steps": student["steps"],
        "heldout_student_falls": on_stats.falls,
        "teacher_steps": teacher_steps,
        "rollout_steps": sum(r["rollout_steps"] for r in history),
        "heldout_seed": HELDOUT_SEED,
        "wall_s": round(time.perf_counter() - started, 1),
    }
    checkpoint = write_clone(run_dir, config, spec, actor, phase, settings, figures, history)
    return CloneResult(checkpoint=checkpoint, figures=figures, history=history)


def write_clone(run_dir: Path, config: Config, spec, actor, phase: int, settings: CloneSettings, figures: dict,
                history: list[dict]) -> Path:
    """The run folder: config.yaml, run_id, checkpoints/model_0.pt, cloning.json; each file written atomically,
    the checkpoint before the figures that describe it."""
    from decentral.config import save_config
    from decentral.io import atomic_write_text
    from decentral.assembly.checkpoint import checkpoint_path, save_checkpoint
    from decentral.assembly.run_identity import new_run_id, write_run_id

    run_id = new_run_id()
    save_config(config, run_dir / "config.yaml")
    write_run_id(run_dir, run_id)
    payload = {
        "iteration": 0,
        "algorithm": {"actor_state_dict": {k: v.detach().clone() for k, v in actor.state_dict().items()}},
        "phase": phase,
        "env_steps": 0,
        "controller_kind": config.brain.controller,
        "controller_spec": spec.to_dict(),
        "config": dataclasses.asdict(config),
        "run_id": run_id,
        "cloning": {"settings": dataclasses.asdict(settings), **figures},
    }
    path = checkpoint_path(run_dir, 0)
    save_checkpoint(path, payload)
    from decentral import strict_json

    atomic_write_text(run_dir / "cloning.json", strict_json.dumps(
        {"settings": dataclasses.asdict(settings), "figures": figures, "history": history}, indent=2) + "\n")
    return path
