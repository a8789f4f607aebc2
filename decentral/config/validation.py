"""Checks beyond the types: value ranges and upper limits, registered names, and checks across fields.

What the type check alone lets through (a negative learning rate, gamma 1.5, `activation: elu`, a schedule
whose phases do not increase) would otherwise fail deep inside torch or train silently on nonsense. Registered
names are read through `decentral.registries`, so this module imports nothing above the config layer.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import typing
from typing import Any

from decentral.config.conversion import quote
from decentral.config.schema import Config, RewardConfig, ScheduleConfig
from decentral.config.seed_blocks import RESERVED, STANDARD_SEED
from decentral.errors import UserError
from decentral.registries import registered_entry, registered_names
from decentral.schedule_phases import resolve_phase_starts
from envs.declarations import BODY_PARAMETERS, REWARD_TERMS


def validate(config: Config, source: str) -> None:
    """Every check beyond the types (those are checked while converting, `decentral.config.conversion`)."""
    check_folder_name(config.run.name, f"`run.name` in {source}")
    phases = config.schedule.phases
    if len(phases) > MAX_PHASES:
        raise UserError(f"`schedule.phases` in {source} has {len(phases):,} phases, above the limit of {MAX_PHASES}")
    groups = {"hip", "knee", "all", "hip_0", "knee_0", "hip_1", "knee_1"}
    weight_keys = {f.name for f in dataclasses.fields(RewardConfig)}
    for i, phase in enumerate(phases):
        if not phase.learn:
            raise UserError(f"`schedule.phases[{i}].learn` in {source} is empty: no agent would learn in that phase; "
                            f"name the agents or groups that learn (e.g. [hip])")
        for name in phase.learn:
            if name not in groups:
                raise UserError(f"`schedule.phases[{i}].learn` in {source}: unknown agent or group {name!r}; "
                                f"expected one of {sorted(groups)}")
        for name, weights in phase.weights.items():
            if name not in groups:
                raise UserError(f"`schedule.phases[{i}].weights.{name}` in {source}: unknown agent or group; "
                                f"expected one of {sorted(groups)}")
            for wkey in weights:
                if wkey not in weight_keys:
                    close = difflib.get_close_matches(wkey, sorted(weight_keys), n=1)
                    hint = f"; did you mean `{close[0]}`?" if close else ""
                    raise UserError(f"unknown key `schedule.phases[{i}].weights.{name}.{wkey}` in {source}{hint}")
    positive = {
        "env.num_envs": config.env.num_envs, "env.workers": config.env.workers,
        "ppo.num_steps_per_env": config.ppo.num_steps_per_env, "run.save_interval": config.run.save_interval,
        "ppo.num_mini_batches": config.ppo.num_mini_batches, "run.torch_threads": config.run.torch_threads,
    }
    for key, value in positive.items():
        if value < 1:
            raise UserError(f"`{key}` in {source} must be >= 1, got {value}")
    if config.env.workers > config.env.num_envs:
        raise UserError(f"`env.workers` ({config.env.workers}) in {source} must be at most `env.num_envs` "
                        f"({config.env.num_envs}): each worker process steps at least one environment")
    if config.env.num_envs % config.ppo.num_mini_batches:
        raise UserError(f"`env.num_envs` ({config.env.num_envs}) in {source} must be divisible by "
                        f"`ppo.num_mini_batches` ({config.ppo.num_mini_batches}) for recurrent mini-batches")
    chunk = config.ppo.bptt_chunk_length
    if chunk < 0 or (chunk and config.ppo.num_steps_per_env % chunk):
        raise UserError(f"`ppo.bptt_chunk_length` in {source} must be 0 (whole trajectories) or divide "
                        f"`ppo.num_steps_per_env` ({config.ppo.num_steps_per_env}), got {chunk}")
    check_keys_the_controller_reads(config, source)
    variants = registered_names("brain.coordination")
    if config.brain.coordination not in variants:
        raise UserError(f"`brain.coordination` in {source} expects one of {', '.join(variants)}, "
                        f"got {config.brain.coordination!r}")
    if not 0.0 < config.brain.p_in <= 1.0:
        raise UserError(f"`brain.p_in` in {source} must be in (0, 1], got {config.brain.p_in}")
    check_ranges(config, source)
    if config.run.init_checkpoint and config.run.init_checkpoint != config.run.init_checkpoint.strip():
        raise UserError(f"`run.init_checkpoint` in {source} has leading or trailing spaces: "
                        f"{quote(config.run.init_checkpoint)}")
    check_leg_neuropils(config, source)
    check_body(config, source)
    resolve_phase_starts(phases, config.env.num_envs * config.ppo.num_steps_per_env, config.run.iterations, source)
    check_registered_names(config, source)
    check_schedule_fits_controller(config, source)
    check_bilateral(config, source)
    check_symmetry(config, source)
    check_annealing(config, source)
    if config.ppo.teacher_coef > 0 and registered_entry("brain.controller", config.brain.controller).single_agent:
        raise UserError(f"`ppo.teacher_coef` in {source} needs a per-joint controller (the cloning term is part of "
                        f"the shared-critic PPO update), got `brain.controller: {config.brain.controller}`")


def check_keys_the_controller_reads(config: Config, source: str) -> None:
    """An `env.*` key the controller does not read (its registry entry's `ignored_env_keys`) must keep its default:
    a value it would ignore is refused, not written into config.yaml as if it applied."""
    from decentral.config.schema import EnvConfig

    if config.brain.controller not in registered_names("brain.controller"):
        return  # reported by check_registered_names
    entry = registered_entry("brain.controller", config.brain.controller)
    default = EnvConfig()
    for key in getattr(entry, "ignored_env_keys", ()):
        value = getattr(config.env, key)
        if value != getattr(default, key):
            raise UserError(f"`env.{key}` in {source} is {quote(value)}, but the `{config.brain.controller}` "
                            f"controller does not read it (it sees the whole walker observation), so it would be "
                            f"ignored; remove it (default {quote(getattr(default, key))}) or use a per-joint "
                            f"controller")


def check_annealing(config: Config, source: str) -> None:
    """A linear schedule runs from its start to its end; a floor under the std sits below where it starts."""
    ppo = config.ppo
    if ppo.clip_schedule == "linear" and ppo.clip_param_final > ppo.clip_param:
        raise UserError(f"`ppo.clip_param_final` in {source} ({quote(ppo.clip_param_final)}) is above `ppo.clip_param` "
                        f"({quote(ppo.clip_param)}): `clip_schedule: linear` anneals the clip range down")
    if ppo.schedule == "linear" and ppo.learning_rate_final > ppo.learning_rate:
        raise UserError(f"`ppo.learning_rate_final` in {source} ({quote(ppo.learning_rate_final)}) is above "
                        f"`ppo.learning_rate` ({quote(ppo.learning_rate)}): `schedule: linear` anneals it down")
    if ppo.min_noise_std >= ppo.init_noise_std:
        raise UserError(f"`ppo.min_noise_std` in {source} ({quote(ppo.min_noise_std)}) must be below "
                        f"`ppo.init_noise_std` ({quote(ppo.init_noise_std)})")
    if ppo.noise_std_schedule == "linear" and ppo.min_noise_std:
        raise UserError(f"`ppo.min_noise_std` in {source} floors a learned std, but `ppo.noise_std_schedule: linear` "
                        f"sets the std itself (its end is `ppo.noise_std_final`); use one or the other")


def check_symmetry(config: Config, source: str) -> None:
    """`ppo.symmetry` is rsl_rl's extension for feed-forward policies on the whole walker observation."""
    if config.ppo.symmetry == "none":
        return
    if config.brain.controller != "mlp":
        raise UserError(f"`ppo.symmetry: {config.ppo.symmetry}` in {source} needs the single-agent MLP "
                        f"(`brain.controller: mlp`; rsl_rl's Symmetry refuses recurrent policies), got "
                        f"{config.brain.controller!r}; for a BrainRNN controller use `brain.bilateral: true`")
    if phase_on := config.env.phase_inputs():
        raise UserError(f"`ppo.symmetry` in {source} needs `env.{phase_on[0]}: false` (the reference gait's phase "
                        f"has no leg-swap image)")


def _leg_swapped(name: str) -> str:
    joint, _, leg = name.rpartition("_")
    return f"{joint}_{1 - int(leg)}" if leg in ("0", "1") else name


def check_bilateral(config: Config, source: str) -> None:
    """`brain.bilateral` shares one network between the legs: it needs BrainRNN joint networks, and a schedule
    that freezes, learns and weights both legs alike (a shared network cannot learn for one leg only)."""
    if not config.brain.bilateral:
        return
    if config.brain.controller != "decentral":
        raise UserError(f"`brain.bilateral: true` in {source} shares BrainRNN joint networks between the legs; it "
                        f"needs `brain.controller: decentral`, got {config.brain.controller!r}")
    for i, phase in enumerate(config.schedule.phases):
        for name in phase.learn:
            if _leg_swapped(name) not in phase.learn:
                raise UserError(f"`schedule.phases[{i}].learn` in {source} names {name} without "
                                f"{_leg_swapped(name)}: with `brain.bilateral: true` both legs share one network, "
                                f"so they learn together")
        for name, weights in phase.weights.items():
            if phase.weights.get(_leg_swapped(name)) != weights:
                raise UserError(f"`schedule.phases[{i}].weights.{name}` in {source} differs from "
                                f"{_leg_swapped(name)}'s: with `brain.bilateral: true` both legs share one network, "
                                f"so they get the same reward weights")


def check_schedule_fits_controller(config: Config, source: str) -> None:
    """A single-agent controller (`mlp`) has no joints to schedule: only the default schedule (ignored) or one
    phase from 0 in which everything learns is accepted; anything else would be silently ignored."""
    if not registered_entry("brain.controller", config.brain.controller).single_agent or config.schedule == ScheduleConfig():
        return
    phases = config.schedule.phases
    whole = (len(phases) == 1 and not phases[0].weights and set(phases[0].learn) == {"all"}
             and phases[0].start_iteration in (0, None) and not phases[0].start_step and not phases[0].start_fraction)
    if not whole:
        raise UserError(f"`schedule` in {source}: the `{config.brain.controller}` controller is one agent, so a "
                        f"per-joint schedule cannot apply to it; remove `schedule` or give one phase "
                        f"{{start_iteration: 0, learn: [all]}}")


_SEED_MAX = 2**32 - 1  # numpy's legacy seeding (np.random.seed) accepts [0, 2**32 - 1]

# key -> (predicate, what is expected); NaN fails every predicate, so `.nan` is caught as well.
RANGES: dict[str, tuple[typing.Callable[[float], bool], str]] = {
    "run.iterations": (lambda v: v >= 1, ">= 1"),
    "env.leg_phase_offset": (lambda v: 0 <= v < 1, "a fraction of a cycle in [0, 1)"),
    "run.seed": (lambda v: 0 <= v <= _SEED_MAX, "in [0, 2**32 - 1]"),
    "run.eval_interval": (lambda v: v >= 0, ">= 0 (0: no evaluation during training)"),
    "run.eval_episodes": (lambda v: 1 <= v <= 1000, "in [1, 1000]"),
    "run.eval_seed": (lambda v: 0 <= v <= _SEED_MAX - 1000, "in [0, 2**32 - 1001]"),
    "brain.seed": (lambda v: 0 <= v <= _SEED_MAX, "in [0, 2**32 - 1]"),
    "connectome.synthetic_seed": (lambda v: 0 <= v <= _SEED_MAX, "in [0, 2**32 - 1]"),
    "connectome.min_weight": (lambda v: v >= 1, "a synapse count >= 1"),
    "connectome.k_hops": (lambda v: v >= 0, ">= 0"),
    "env.max_cycles": (lambda v: v >= 1, ">= 1"),
    "env.neighbourhood_k": (lambda v: v >= 0, ">= 0"),
    "ppo.num_learning_epochs": (lambda v: v >= 1, ">= 1"),
    "ppo.learning_rate": (lambda v: 0 < v < math.inf, "a finite number > 0"),
    "ppo.desired_kl": (lambda v: 0 < v < math.inf, "a finite number > 0"),
    "ppo.clip_param": (lambda v: 0 < v < math.inf, "a finite number > 0"),
    "ppo.gamma": (lambda v: 0 < v <= 1, "in (0, 1]"),
    "ppo.lam": (lambda v: 0 <= v <= 1, "in [0, 1]"),
    "ppo.value_loss_coef": (lambda v: 0 <= v < math.inf, "a finite number >= 0"),
    "ppo.entropy_coef": (lambda v: 0 <= v < math.inf, "a finite number >= 0"),
    "ppo.max_grad_norm": (lambda v: 0 < v < math.inf, "a finite number > 0"),
    "ppo.init_noise_std": (lambda v: 0 < v < math.inf, "a finite number > 0"),
    "ppo.learning_rate_final": (lambda v: 0 <= v < math.inf, "a finite number >= 0"),
    "ppo.clip_param_final": (lambda v: 0 <= v < math.inf, "a finite number >= 0"),
    "ppo.min_noise_std": (lambda v: 0 <= v < math.inf, "a finite number >= 0"),
    "ppo.noise_std_final": (lambda v: 0 < v < math.inf, "a finite number > 0"),
    "ppo.return_clip": (lambda v: 0 < v < math.inf, "a finite number > 0"),
    "ppo.train_fall_reward": (lambda v: -MAX_WEIGHT <= v <= MAX_WEIGHT, "a finite number of magnitude at most 1e6"),
    "ppo.mirror_loss_coef": (lambda v: 0 <= v < math.inf, "a finite number >= 0"),
    "ppo.teacher_coef": (lambda v: 0 <= v < math.inf, "a finite number >= 0"),
    "ppo.teacher_decay_steps": (lambda v: v >= 1, ">= 1"),
    # The gait terms' weights (`envs.declarations.REWARD_TERMS`); the base terms take any finite weight.
    **{f"reward.{term.name}": term.valid_range for term in REWARD_TERMS if term.valid_range is not None},
}


# Upper limits, checked before anything is allocated: a typo like `num_envs: 1e8` would otherwise end in a
# std::bad_alloc or an hour of swapping. Far above any run of this project, far below what breaks a machine.
UPPER_LIMITS: dict[str, int] = {
    "env.num_envs": 4096,
    "env.workers": 256,
    "env.max_cycles": 1_000_000,
    "env.neighbourhood_k": 16,
    "ppo.num_steps_per_env": 100_000,
    "ppo.num_learning_epochs": 1000,
    "ppo.num_mini_batches": 4096,
    "run.iterations": 100_000_000,
    "run.save_interval": 100_000_000,
    "run.torch_threads": 1024,
    "connectome.k_hops": 100,
}
MAX_BATCH = 10_000_000  # transitions per iteration (num_envs x num_steps_per_env): the rollout storage's size
MAX_LAYERS, MAX_LAYER_SIZE = 32, 16384  # per hidden-size list (brain.mlp_hidden_dims, brain.critic_hidden_dims)
MAX_PHASES = 1000
MAX_WEIGHT = 1e6  # reward and sign weights: far above any useful one, far below where float sums overflow


def check_folder_name(name: Any, what: str) -> None:
    """A run or variant name becomes one folder: not empty, not `.`/`..`, no path separator."""
    if (not isinstance(name, str) or name.strip() in ("", ".", "..") or "/" in name or "\\" in name
            or "\0" in name or len(name) > 255):
        raise UserError(f"{what} must be a plain folder name (not empty, not . or .., no / or \\, at most 255 "
                        f"characters), got {quote(name)}")


def _value_at(config: Config, key: str) -> Any:
    value: Any = config
    for part in key.split("."):
        value = getattr(value, part)
    return value


def check_ranges(config: Config, source: str) -> None:
    """Every number in its valid range, every hidden-size list non-empty and positive, every weight finite."""
    for key, (ok, expected) in RANGES.items():
        value = _value_at(config, key)
        if not ok(value):
            raise UserError(f"`{key}` in {source} must be {expected}, got {quote(value)}")
    for key, limit in UPPER_LIMITS.items():
        value = _value_at(config, key)
        if value > limit:
            raise UserError(f"`{key}` in {source} is {value:,}, above the limit of {limit:,}")
    if config.env.leg_phase_offset and not config.env.include_phase_in_obs:
        raise UserError(f"`env.leg_phase_offset` in {source} shifts leg 1's clock, but there is no clock: set "
                        f"`env.include_phase_in_obs: true` too")
    first, last = config.run.eval_seed, config.run.eval_seed + config.run.eval_episodes - 1
    if first < STANDARD_SEED + RESERVED and last >= STANDARD_SEED:
        raise UserError(f"`run.eval_seed` in {source} gives the evaluation seeds {first:,}-{last:,}, which overlap the "
                        f"standard evaluation's held-out block {STANDARD_SEED:,}-{STANDARD_SEED + RESERVED - 1:,}: "
                        f"model selection must not see the seeds it is measured on; choose another block")
    batch = config.env.num_envs * config.ppo.num_steps_per_env
    if batch > MAX_BATCH:
        raise UserError(f"`env.num_envs` x `ppo.num_steps_per_env` in {source} is {batch:,} transitions per "
                        f"iteration, above the limit of {MAX_BATCH:,}")
    for key in ("brain.mlp_hidden_dims", "brain.critic_hidden_dims"):
        dims = _value_at(config, key)
        if not dims or any(d < 1 for d in dims):
            raise UserError(f"`{key}` in {source} must be a non-empty list of layer sizes >= 1, got {quote(dims)}")
        if len(dims) > MAX_LAYERS or max(dims) > MAX_LAYER_SIZE:
            raise UserError(f"`{key}` in {source} is {quote(dims)}; the limit is {MAX_LAYERS} layers of at most "
                            f"{MAX_LAYER_SIZE:,} units")
    weights = {f"reward.{name}": value for name, value in dataclasses.asdict(config.reward).items()}
    weights.update({f"brain.dale_signs.{name}": value for name, value in config.brain.dale_signs.items()})
    for i, phase in enumerate(config.schedule.phases):
        for group, overrides in phase.weights.items():
            weights.update({f"schedule.phases[{i}].weights.{group}.{name}": v for name, v in overrides.items()})
    for key, value in weights.items():
        if not math.isfinite(value):
            raise UserError(f"`{key}` in {source} must be a finite number, got {quote(value)}")
        if abs(value) > MAX_WEIGHT:  # 1e300 passes isfinite but overflows the reward sums to inf
            raise UserError(f"`{key}` in {source} must be a weight of magnitude at most {MAX_WEIGHT:g}, "
                            f"got {quote(value)}")


def check_leg_neuropils(config: Config, source: str) -> None:
    """`connectome.leg_neuropils` maps each walker leg, 0 and 1 (the walker has two), to a neuropil name."""
    legs = config.connectome.leg_neuropils
    if sorted(legs) != [0, 1] or not all(isinstance(name, str) and name.strip() for name in legs.values()):
        raise UserError(f"`connectome.leg_neuropils` in {source} must map the walker's legs 0 and 1 (and only "
                        f"those) to neuropil names, got {quote(legs)}")


def check_body(config: Config, source: str) -> None:
    """`env.body`: every range [low, high] with low <= high, and every value one the walker can have
    (`envs.declarations.BODY_PARAMETERS`, which the body's own checks read too); the scales within the bounds Box2D
    can simulate (a hull mass scale of 1e-20 trips its assertion), the same as `envs.joint_walker.body.SCALE_BOUNDS`
    (tests/envs/test_body_keys.py checks that the two agree)."""
    from envs.declarations import MIN_SEGMENT_SCALE

    scale_bounds = {"length_scale": (MIN_SEGMENT_SCALE, 1000.0), "width_scale": (MIN_SEGMENT_SCALE, 1000.0),
                    "strength_scale": (0.0, 1000.0), "friction_scale": (0.0, 1000.0),
                    "hull_mass_scale": (0.001, 1000.0)}
    body = config.env.body
    for parameter in BODY_PARAMETERS:
        key, value = f"env.body.{parameter.config_key}", getattr(body, parameter.config_key)
        if not parameter.drawn:
            if not parameter.check(value):
                raise UserError(f"`{key}` in {source} must be {parameter.expected}, got {quote(value)}")
            continue
        if len(value) != 2 or not value[0] <= value[1]:
            raise UserError(f"`{key}` in {source} must be a range [low, high] with low <= high, got {quote(value)}")
        if parameter.config_key in scale_bounds:
            lo, hi = scale_bounds[parameter.config_key]
            if not all(lo <= v <= hi for v in value):
                raise UserError(f"`{key}` in {source}: both ends must be scales in [{lo:g}, {hi:g}], "
                                f"got {quote(value)}")
        elif not all(parameter.check(v) for v in value):
            raise UserError(f"`{key}` in {source}: both ends must be {parameter.expected}, got {quote(value)}")


# Keys whose value names an entry of a registry (`decentral.registries`, filled by the component that owns
# it), so a new entry there is valid here too; the docs table lists their names as the type.
REGISTERED_NAMES = ("brain.controller", "brain.init", "brain.hidden_init", "brain.activation", "brain.coloring")


def check_registered_names(config: Config, source: str) -> None:
    for key in REGISTERED_NAMES:
        value, allowed = _value_at(config, key), registered_names(key)
        if value not in allowed:
            raise UserError(f"`{key}` expects {' | '.join(map(repr, allowed))}, got {value!r} in {source}")
