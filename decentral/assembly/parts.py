"""Config -> the parts of a run: the walker options and reference gait, the controller spec, rsl_rl's train config
(actor, critic, algorithm) and the reward schedule; the one place a run is assembled, for training and for anything
that rebuilds a run from a checkpoint (its stored config and controller spec: `parts_of_checkpoint`).

    parts = assemble(config)                      # a new run: the controller spec is built from the config
    parts = parts_of_checkpoint(payload, path)    # a trained run: the spec the checkpoint stores
    env, actor = parts.vec_env(), parts.build_actor()
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path

import torch
from rsl_rl.utils import resolve_class
from tensordict import TensorDict

from decentral.assembly.schedule import RewardSchedule
from decentral.config import Config, config_from_dict
from decentral.controller.spec import ControllerSpec, controller_spec_from_dict
from decentral.errors import UserError
from envs.joint_walker.body import BodyRanges
from envs.joint_walker import (
    AGENTS,
    WalkerOptions,
    JointWalkerVecEnv,
    RewardWeights,
    NAMED_GAITS,
    load_reference_gait,
)


def load_reference(config: Config):
    if config.env.reference in NAMED_GAITS:
        return NAMED_GAITS[config.env.reference]()
    path = Path(config.env.reference)
    if not path.is_file():
        raise UserError(f"reference gait {path} (env.reference) not found")
    what = f"reference gait {path} (env.reference)"
    expected = "expected a .npz written by `decentral reference record` or `decentral reference convert`"
    with path.open("rb") as f:
        magic = f.read(6)
    if magic == b"\x93NUMPY":
        raise UserError(f"{what} is a single .npy array, not a gait file; {expected} (convert builds one from "
                        f"states and actions .npy files)")
    if not magic.startswith(b"PK"):  # .npz files are zip archives
        raise UserError(f"{what} is not a .npz archive; {expected}")
    try:
        return load_reference_gait(path)
    except Exception as error:  # np.load and the gait's own checks raise many types for a foreign file
        reason = " ".join(str(error).split()).removeprefix(f"{path}: ") or type(error).__name__
        raise UserError(f"{what} cannot be used: {reason}; {expected}") from None


def walker_options(config: Config) -> WalkerOptions:
    """The walker a config describes: the one translation of `env.*` keys into environment options."""
    env = config.env
    body = BodyRanges.from_mapping(dataclasses.asdict(env.body))
    return WalkerOptions(hardcore=env.hardcore, max_cycles=env.max_cycles, neighbourhood_k=env.neighbourhood_k,
                         lidar=env.lidar, include_phase_in_state=env.include_phase_in_state,
                         include_phase_in_obs=env.include_phase_in_obs, leg_phase_offset=env.leg_phase_offset,
                         body=None if body.is_native else body)


def make_vec_env(config: Config, num_envs: int | None = None, seed: int | None = None) -> JointWalkerVecEnv:
    return JointWalkerVecEnv(
        num_envs=num_envs or config.env.num_envs,
        seed=config.run.seed if seed is None else seed,
        workers=config.env.workers,
        reward_weights=RewardWeights(**dataclasses.asdict(config.reward)),
        reference=load_reference(config),
        **walker_options(config).as_kwargs(),
    )


def controller_spec_for(config: Config) -> ControllerSpec | None:
    """The controller's spec, from the `brain.controller` registry (None for the `mlp` baseline)."""
    from decentral.controller.registry import CONTROLLERS

    spec = walker_options(config).spec()
    return CONTROLLERS[config.brain.controller].build(config, {agent: spec.obs_dim(agent) for agent in AGENTS})


@dataclass(frozen=True)
class RunParts:
    """What a run is built from, all derived from its config (and, for a trained run, its stored controller spec)."""

    config: Config
    walker: WalkerOptions
    """The environment options (`walker_options`)."""
    controller_spec: ControllerSpec | None
    """The controller's wiring and sizes (None: rsl_rl's single-agent MLP, the `mlp` baseline)."""
    train_cfg: dict
    """rsl_rl's train config: the actor, critic and algorithm classes and settings (`rsl_train_cfg`)."""
    schedule: RewardSchedule
    """Which agents learn, and with which reward weights, at each iteration."""

    @property
    def multi_agent(self) -> bool:
        """One agent per joint (a controller spec), not the single-agent baseline."""
        return self.controller_spec is not None

    @functools.cached_property
    def reference(self):
        """The reference gait (`env.reference`), read once."""
        return load_reference(self.config)

    def vec_env(self, num_envs: int | None = None, seed: int | None = None) -> JointWalkerVecEnv:
        """The batched training walker (`env.num_envs` copies unless `num_envs`; seed `run.seed` unless `seed`)."""
        return make_vec_env(self.config, num_envs=num_envs, seed=seed)

    def build_actor(self, source: str = "the controller spec") -> torch.nn.Module:
        """A fresh actor, as training builds it (its initial weights; a trained run then loads its state)."""
        env_spec = self.walker.spec()
        # The models only need the observation shapes to be built.
        shapes = {agent: torch.zeros(1, env_spec.obs_dim(agent)) for agent in AGENTS}
        shapes["state"] = torch.zeros(1, env_spec.state_dim)
        obs = TensorDict(shapes, batch_size=[1])
        actor_class, actor_cfg = resolve_class(self.train_cfg["actor"])
        try:
            return actor_class(obs, self.train_cfg["obs_groups"], "actor", len(AGENTS), **actor_cfg)
        except (KeyError, TypeError, ValueError, IndexError, RuntimeError) as error:  # a damaged spec
            raise UserError(f"{source} does not build a controller "
                            f"({type(error).__name__}: {' '.join(str(error).split())[:200]})") from None


def assemble(config: Config, controller_spec: ControllerSpec | dict | None = None,
             num_envs: int | None = None) -> RunParts:
    """The parts of the run `config` describes. `controller_spec` (a spec or its `to_dict`): rebuild that
    controller instead of building one from the config's wiring (None: built from `brain.controller`).
    `num_envs`: the environments the schedule's phase starts are resolved for (default `env.num_envs`)."""
    if isinstance(controller_spec, dict):
        controller_spec = controller_spec_from_dict(controller_spec)
    if controller_spec is None:
        controller_spec = controller_spec_for(config)
    return RunParts(config=config, walker=walker_options(config), controller_spec=controller_spec,
                    train_cfg=rsl_train_cfg(config, controller_spec),
                    schedule=RewardSchedule.for_config(config, num_envs=num_envs))


def parts_of_checkpoint(payload: dict, path: Path) -> RunParts:
    """The parts of the run a checkpoint (`payload`, read from `path` by `checkpoint.load_checkpoint`) was trained
    as: its stored config and controller spec, each checked, with one-line errors naming the file."""
    from decentral.controller.registry import is_single_agent

    config = config_from_dict(payload["config"], source=f"{path} (stored config)")
    try:
        spec = controller_spec_from_dict(payload["controller_spec"])
    except (KeyError, TypeError, ValueError) as error:
        raise UserError(f"checkpoint {path}: `controller_spec` cannot be read ({type(error).__name__}: "
                        f"{' '.join(str(error).split())[:200]})") from None
    if (spec is None) != is_single_agent(config.brain.controller):
        raise UserError(f"checkpoint {path}: `controller_spec` does not fit its `{config.brain.controller}` "
                        f"controller")
    return RunParts(config=config, walker=walker_options(config), controller_spec=spec,
                    train_cfg=rsl_train_cfg(config, spec), schedule=RewardSchedule.for_config(config))


def rsl_train_cfg(config: Config, controller_spec: ControllerSpec | None) -> dict:
    """rsl_rl's train config: model and algorithm classes by `class_name`, obs groups, PPO settings."""
    ppo, brain = config.ppo, config.brain
    algorithm = {
        # rsl_rl knows `fixed` and `adaptive`; a linear schedule is set by the runner each iteration (`Annealing`).
        "learning_rate": ppo.learning_rate, "schedule": "fixed" if ppo.schedule == "linear" else ppo.schedule,
        "desired_kl": ppo.desired_kl,
        "num_learning_epochs": ppo.num_learning_epochs, "num_mini_batches": ppo.num_mini_batches,
        "clip_param": ppo.clip_param, "gamma": ppo.gamma, "lam": ppo.lam,
        "value_loss_coef": ppo.value_loss_coef, "use_clipped_value_loss": ppo.use_clipped_value_loss,
        "entropy_coef": ppo.entropy_coef, "max_grad_norm": ppo.max_grad_norm,
    }
    if ppo.return_normalization:  # only when on: the train config of every earlier run stays as it was
        algorithm.update(return_normalization=True, return_clip=ppo.return_clip)
    distribution = {"class_name": "GaussianDistribution", "init_std": ppo.init_noise_std}
    if ppo.noise_std_type != "scalar":
        distribution["std_type"] = ppo.noise_std_type
    if ppo.min_noise_std > 0:
        distribution["std_range"] = (ppo.min_noise_std, 1e6)
    if ppo.noise_std_schedule == "linear":  # set each iteration by the runner, not learned
        distribution["learn_std"] = False
    critic = {"class_name": "MLPModel", "hidden_dims": list(brain.critic_hidden_dims), "activation": "elu",
              "obs_normalization": ppo.obs_normalization}
    if controller_spec is None:  # rsl_rl's single-agent PPO (time-outs bootstrapped like VectorPPO) + MLP
        actor = {"class_name": "MLPModel", "hidden_dims": list(brain.mlp_hidden_dims), "activation": "elu",
                 "obs_normalization": ppo.obs_normalization, "distribution_cfg": distribution}
        algorithm["class_name"] = "decentral.algorithms.baseline_ppo:BaselinePPO"
        obs_groups = {"actor": ["state"], "critic": ["state"]}
        if ppo.symmetry != "none":  # rsl_rl's Symmetry extension with the walker's leg swap
            algorithm["symmetry_cfg"] = {
                "data_augmentation_func": "decentral.algorithms.symmetry:mirror_walker",
                "use_data_augmentation": ppo.symmetry == "augmentation",
                "use_mirror_loss": ppo.symmetry == "mirror_loss", "mirror_loss_coeff": ppo.mirror_loss_coef}
    else:
        actor = {"class_name": controller_spec.actor_class,
                 "controller": controller_spec, "obs_normalization": ppo.obs_normalization,
                 "distribution_cfg": distribution}
        algorithm["class_name"] = "decentral.algorithms.vector_ppo:VectorPPO"
        obs_groups = {"actor": list(AGENTS), "critic": ["state"]}
    return {
        "num_steps_per_env": ppo.num_steps_per_env,
        "bptt_chunk_length": ppo.bptt_chunk_length,
        "save_interval": config.run.save_interval,
        "obs_groups": obs_groups,
        "algorithm": algorithm,
        "actor": actor,
        "critic": critic,
        "check_for_nan": True,
        # Single process: rsl_rl's multi-GPU gradient all-reduce is not wired into VectorPPO.update, and no
        # config key asks for it (rsl_rl's construction functions read this key).
        "multi_gpu": None,
    }
