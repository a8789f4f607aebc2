"""Typed, validated configuration: YAML files under `configs/` -> nested dataclasses.

One dataclass per concern (`connectome`, `brain`, `env`, `reward`, `schedule`, `ppo`, `run`). Loading
checks every key and every value against the dataclass fields, so a misspelt key or a wrong type fails
at start-up with a message naming the file, the full key path and what was expected, instead of being
silently ignored hours into a run. `--set section.key=value` overrides are parsed with the field's type.
The fully resolved config is written into each run folder (`to_yaml`), and loading that file alone
reproduces the run.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from decentral.errors import UserError
from decentral.registries import registered_entry, registered_names
from decentral.schedule_phases import resolve_phase_starts


@dataclass
class ConnectomeConfig:
    """Where the wiring comes from and how subgraphs are selected from it."""

    source: str = "synthetic"
    """`synthetic` (the embedded, deterministic MANC-like default) or a path to a MANC/neuPrint export."""
    synthetic_seed: int = 0
    """Seed of the synthetic generator (same seed, same files)."""
    synthetic_legs: int = 2
    """Legs the synthetic generator builds: 2 (one left/right pair) or 6."""
    min_weight: int = 5
    """Edges with fewer synapses than this are dropped (the report used 5)."""
    k_hops: int = 2
    """Premotor interneurons within this many synaptic hops upstream of a joint's motor pools join it."""
    leg_neuropils: dict[int, str] = field(default_factory=lambda: {0: "LegNpT1_L", 1: "LegNpT1_R"})
    """Walker leg number -> fly leg neuropil its joint networks are taken from."""
    mirror: bool = False
    """Let two walker legs map to one leg neuropil: the second gets a mirrored copy of the first's joint networks
    (same neurons, edges and synapse counts) and the same interface edges to the coordination network. Assumes
    bilateral symmetry; needed for the one-leg real excerpt (`configs/real_excerpt.yaml`)."""
    hip_knee_edges: Literal["drop", "delayed"] = "drop"
    """Synapses between a leg's hip and knee networks (35% of the within-leg synapses on the synthetic default,
    17.5% on the real excerpt): `drop` leaves them out (the legs' joints then talk only through the coordination
    network); `delayed` keeps them as one-tick delayed, trainable edges between the two joint networks, with
    their source network's init and Dale sign, like the interface edges."""


@dataclass
class BrainConfig:
    """How each BrainRNN is built from its subgraph, and which controller is used."""

    controller: str = "decentral"  # a name registered in decentral.controller.registry.CONTROLLERS
    """`decentral`: one BrainRNN per joint (+ coordination); `mlp_per_joint`: an MLP per joint with about the
    same parameter count; `mlp`: rsl_rl's own MLP actor-critic on the whole observation (baseline)."""
    coordination: str = "connectome"
    """Coordination variant, a name registered in `decentral/controller/coordination_variants.py`:
    `connectome` (the real inter-leg subgraph), `none` (independent legs), `rewired` / `random` (the
    coordination pathway degree-preserving rewired / randomised per block), `rewired_internal` /
    `random_internal` (its internal edges only), `rewired_all` (every network and edge, degree-preserving)."""
    init: str = "pytorch"  # a name registered in decentral.brain.init.INIT_REGISTRY (checked in `validate`)
    """Weight initialisation: report 3.1.4 (synapse-count scaled), PyTorch uniform, Dale's law signs, or the
    count-scaled schemes (|w| proportional to the synapse count, scaled per network to the PyTorch init's mean
    square; random or Dale signs). The report's scheme (and `dale`, which uses its magnitudes) makes the joint
    networks chaotic (a 1e-6 state perturbation grows ~1e6-fold over a rollout); the scaled schemes do not, and
    their first-update gradient norm is within 2x of PyTorch's (`benchmarks/init_gradients.py`); `pytorch` is
    the default."""
    hidden_init: str = "zeros"  # one of decentral.brain.brain_rnn.HIDDEN_INITS
    """Hidden state at episode start: zeros or N(0, 1) (the report retained N(0, 1))."""
    activation: str = "tanh"  # one of decentral.brain.core.ACTIVATIONS
    """Neuron activation function."""
    p_in: float = 1.0
    """Fraction of each joint network's nodes that receive the observation (seeded choice); 1.0 learned
    faster than 0.5 in our runs."""
    motor_last: bool = True
    """Force motor neurons (the readout) into the last layer, as the report does."""
    coloring: str = "largest_first"  # one of decentral.brain.layering.COLORING_STRATEGIES
    """networkx greedy colouring strategy used to layer the graph."""
    dale_signs: dict[str, float] = field(
        default_factory=lambda: {"acetylcholine": 1.0, "gaba": -1.0, "glutamate": -1.0, "unknown": 1.0}
    )
    """Sign of a neuron's outgoing weights by transmitter, for `init: dale`."""
    mlp_hidden_dims: list[int] = field(default_factory=lambda: [64, 64])
    """Hidden sizes of the `mlp` baseline actor (and of each `mlp_per_joint` MLP, rescaled to match)."""
    critic_hidden_dims: list[int] = field(default_factory=lambda: [256, 256])
    """Hidden sizes of the centralised critic MLP."""
    seed: int = 0
    """Seed for input-node choice and weight initialisation."""


@dataclass
class EnvConfig:
    """The per-joint walker and how many copies run per rollout."""

    num_envs: int = 16
    """Environment copies stepped together."""
    workers: int = 1
    """Processes stepping them (1 = in-process; faster on 2 cores)."""
    hardcore: bool = False
    """BipedalWalkerHardcore terrain."""
    max_cycles: int = 1600
    """Steps before an episode is truncated (BipedalWalker-v3's own limit is 1600)."""
    neighbourhood_k: int = 1
    """Each agent also sees the joints within k hops in the body graph (0 = its own joint only)."""
    lidar: bool = False
    """Give every agent the 10 lidar readings."""
    reference: str = "default"
    """Reference gait `.npz` for imitation rewards and frozen agents; `default` = the shipped one (recorded from
    a trained default controller), `procedural` = gymnasium's scripted walker, the default of runs before it."""
    include_phase_in_state: bool = False
    """Append the reference phase to the critic's global state."""


@dataclass
class RewardConfig:
    """Default per-agent reward weights (report 3.2.2); schedule phases may override them per joint."""

    native: float = 1.0
    """Weight of BipedalWalker's own (shared) reward: forward progress, torque cost, fall penalty."""
    goal: float = 0.0
    """w_G: weight of the goal reward (equation 2)."""
    imitation: float = 0.0
    """w_I: weight of the imitation reward (equation 1)."""
    pose: float = 0.7
    """w_P: pose term inside the imitation reward."""
    velocity: float = 0.3
    """w_V: velocity term inside the imitation reward."""
    limit: float = 0.0
    """Gait term: penalty per step on each joint's agent while its joint is within 0.05 rad of a joint limit
    (`envs.joint_walker.gait_terms`; the limp pins one hip there)."""
    alternation: float = 0.0
    """Gait term: shared bonus each time the hips pass each other (hip_0 - hip_1 changes side by more than
    0.25 rad), which a limping walker never does."""


@dataclass
class PhaseConfig:
    """One phase of a per-joint reward schedule, active from its start until the next phase.

    A phase gives exactly one start (`decentral.schedule_phases.resolve_phase_starts` turns it into an iteration).
    """

    start_iteration: int | None = None
    """First training iteration of this phase (or give `start_step` or `start_fraction` instead)."""
    start_step: int | None = None
    """Start at the first iteration whose env-step count (steps collected before it) reaches this many env steps;
    keeps its meaning when `env.num_envs` or `ppo.num_steps_per_env` changes."""
    start_fraction: float | None = None
    """Start at this fraction, in [0, 1), of the run's env-step budget (`run.iterations` x `env.num_envs` x
    `ppo.num_steps_per_env`), resolved like `start_step`."""
    learn: list[str] = field(default_factory=lambda: ["hip", "knee"])
    """Agents (`hip_0`) or joint groups (`hip`, `knee`, `all`) that learn in this phase; others are frozen."""
    weights: dict[str, dict[str, float]] = field(default_factory=dict)
    """Per agent or group reward-weight overrides, e.g. `{knee: {native: 0.5}}`."""


@dataclass
class ScheduleConfig:
    """Per-joint reward schedule: phases by training iteration, env step or fraction of the budget."""

    phases: list[PhaseConfig] = field(
        default_factory=lambda: [
            PhaseConfig(start_iteration=0, learn=["hip"]),
            PhaseConfig(start_iteration=20, learn=["hip", "knee"]),
        ]
    )
    """Phases in order of their start (`start_iteration`, `start_step` or `start_fraction`, one per phase); the first
    must start at 0, and the starts, resolved to iterations, must strictly increase."""
    frozen_action: Literal["reference", "zero"] = "reference"
    """What a frozen agent does: the reference gait's action at the current phase, or 0."""


@dataclass
class PPOConfig:
    """Shared-critic PPO hyper-parameters (names follow rsl_rl's PPO)."""

    num_steps_per_env: int = 128
    """Rollout length per environment per iteration."""
    learning_rate: float = 3e-4
    """Adam learning rate."""
    schedule: Literal["fixed", "adaptive"] = "fixed"
    """`adaptive` changes the learning rate to keep the KL near `desired_kl`."""
    desired_kl: float = 0.01
    """Target KL for the adaptive schedule."""
    num_learning_epochs: int = 5
    """Passes over each rollout."""
    num_mini_batches: int = 4
    """Mini-batches per epoch (split over environments for recurrent actors)."""
    bptt_chunk_length: int = 8
    """Truncated backpropagation through time for recurrent actors: the update cuts each environment's rollout
    into chunks of this many steps, each started from the hidden state stored during the rollout (0 = whole
    trajectories, rsl_rl's layout). Must divide `num_steps_per_env`."""
    clip_param: float = 0.2
    """PPO ratio clipping."""
    gamma: float = 0.99
    """Discount factor."""
    lam: float = 0.95
    """GAE lambda."""
    value_loss_coef: float = 1.0
    """Weight of the value loss."""
    use_clipped_value_loss: bool = True
    """Clip the value update like the policy update."""
    entropy_coef: float = 0.0
    """Entropy bonus."""
    max_grad_norm: float = 1.0
    """Gradient-norm clipping."""
    init_noise_std: float = 0.5
    """Initial action standard deviation."""
    obs_normalization: bool = True
    """Running mean/std normalisation of observations (actor and critic)."""


@dataclass
class RunConfig:
    """Budget, seeding, logging and checkpoints of one training run."""

    name: str = "default"
    """Run folder name under `runs/` when `--run-dir` is not given."""
    iterations: int = 1500
    """Training iterations (each = num_envs * num_steps_per_env env steps)."""
    seed: int = 0
    """Seed for torch, numpy and the environments."""
    save_interval: int = 25
    """Write a checkpoint every this many iterations (and at the end, and on Ctrl-C)."""
    eval_interval: int = 50
    """Evaluate the deterministic policy every this many iterations and at the end (0: never); the best
    evaluation so far is kept as `checkpoints/best.pt` (`decentral.runners.evaluation`)."""
    eval_episodes: int = 3
    """Deterministic episodes per evaluation during training."""
    eval_seed: int = 1_000_000
    """Episode i of every evaluation during training uses seed eval_seed + i (training never seeds an episode
    there; `decentral evaluate` defaults to other seeds, 12345 + i, for a fresh estimate)."""
    torch_threads: int = 1
    """torch intra-op threads (1 is fastest for these small networks)."""
    export: bool = True
    """Export the trained policy (TorchScript and ONNX) at the end."""
    progress: bool = True
    """Show a progress bar."""


@dataclass
class Config:
    """The whole configuration of a run."""

    connectome: ConnectomeConfig = field(default_factory=ConnectomeConfig)
    brain: BrainConfig = field(default_factory=BrainConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    run: RunConfig = field(default_factory=RunConfig)


# --------------------------------------------------------------------------------------------------
# Conversion of plain YAML data into the dataclasses, with errors that name the key path.


def _type_name(tp: Any) -> str:
    if tp is type(None):
        return "null"
    origin = typing.get_origin(tp)
    if origin is Literal:
        return " | ".join(repr(a) for a in typing.get_args(tp))
    if origin in (list, dict):
        return f"{origin.__name__}[{', '.join(_type_name(a) for a in typing.get_args(tp))}]"
    if origin in (typing.Union, types.UnionType):
        return " | ".join(_type_name(a) for a in typing.get_args(tp))
    if dataclasses.is_dataclass(tp):
        return "mapping"
    return getattr(tp, "__name__", str(tp))


QUOTE_MAX_CHARS = 200  # an error message quotes at most this much of a value (a huge list, a long string)


def quote(value: Any, limit: int = QUOTE_MAX_CHARS) -> str:
    """`repr(value)`, cut to about `limit` characters; bounded work even for a huge or deeply shared value."""
    import reprlib

    short = reprlib.Repr()
    short.maxlevel, short.maxstring, short.maxother, short.maxlong = 3, limit, limit, limit
    short.maxlist = short.maxdict = short.maxtuple = short.maxset = 20
    text = short.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


_FLOAT_RE = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


class _ConfigValueError(Exception):
    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


def _convert(value: Any, tp: Any, key: str, source: str) -> Any:
    """Convert `value` to type `tp`, raising `_ConfigValueError` naming `key` on mismatch."""
    origin = typing.get_origin(tp)

    def fail() -> typing.NoReturn:
        raise _ConfigValueError(key, f"`{key}` expects {_type_name(tp)}, got {quote(value)}")

    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            fail()
        return _build_dataclass(tp, value, key, source)
    if origin is Literal:
        if value not in typing.get_args(tp):
            fail()
        return value
    if origin in (typing.Union, types.UnionType):  # `int | None`: null, or the first member that takes the value
        members = typing.get_args(tp)
        if value is None and type(None) in members:
            return None
        for member in members:
            if member is not type(None):
                try:
                    return _convert(value, member, key, source)
                except _ConfigValueError:
                    pass
        fail()
    if origin is list:
        if not isinstance(value, list):
            fail()
        (item_tp,) = typing.get_args(tp)
        return [_convert(v, item_tp, f"{key}[{i}]", source) for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            fail()
        key_tp, val_tp = typing.get_args(tp)
        return {
            _convert(k, key_tp, f"{key}.{k}", source): _convert(v, val_tp, f"{key}.{k}", source)
            for k, v in value.items()
        }
    if tp is bool:
        if not isinstance(value, bool):
            fail()
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail()
        return value
    if tp is float:
        # PyYAML reads `1e-3` (no dot) as a string; accept what Python reads as a number.
        if isinstance(value, str) and _FLOAT_RE.fullmatch(value.strip()):
            return float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail()
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            fail()
        return value
    raise TypeError(f"unsupported config field type {tp!r} at {key}")


def _build_dataclass(cls: type, data: dict, prefix: str, source: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    kwargs = {}
    for name, value in data.items():
        key = f"{prefix}.{name}" if prefix else str(name)
        if name not in hints:
            close = difflib.get_close_matches(str(name), names, n=1, cutoff=0.5)
            hint = f"; did you mean `{prefix + '.' if prefix else ''}{close[0]}`?" if close else (
                f"; valid keys: {', '.join(names)}"
            )
            raise UserError(f"unknown key `{key}` in {source}{hint}")
        try:
            kwargs[name] = _convert(value, hints[name], key, source)
        except _ConfigValueError as error:
            raise UserError(f"{error} in {source}") from None
    return cls(**kwargs)


def _merge(base: dict, update: dict) -> dict:
    """Recursively merge mapping `update` into a copy of `base` (lists and scalars are replaced)."""
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) and key != "weights":
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def config_to_dict(config: Config) -> dict:
    return dataclasses.asdict(config)


def config_from_dict(data: dict, source: str = "<dict>") -> Config:
    """Validate a plain mapping (as read from YAML) into a `Config`; missing keys take defaults."""
    if not isinstance(data, dict):
        raise UserError(f"{source} must hold a mapping of sections, got {type(data).__name__}")
    config = _build_dataclass(Config, data, "", source)
    validate(config, source)
    return config


def validate(config: Config, source: str) -> None:
    """Checks that span several fields (single values are checked by type above)."""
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
    if config.env.num_envs % config.ppo.num_mini_batches:
        raise UserError(f"`env.num_envs` ({config.env.num_envs}) in {source} must be divisible by "
                        f"`ppo.num_mini_batches` ({config.ppo.num_mini_batches}) for recurrent mini-batches")
    chunk = config.ppo.bptt_chunk_length
    if chunk < 0 or (chunk and config.ppo.num_steps_per_env % chunk):
        raise UserError(f"`ppo.bptt_chunk_length` in {source} must be 0 (whole trajectories) or divide "
                        f"`ppo.num_steps_per_env` ({config.ppo.num_steps_per_env}), got {chunk}")
    variants = registered_names("brain.coordination")
    if config.brain.coordination not in variants:
        raise UserError(f"`brain.coordination` in {source} expects one of {', '.join(variants)}, "
                        f"got {config.brain.coordination!r}")
    if not 0.0 < config.brain.p_in <= 1.0:
        raise UserError(f"`brain.p_in` in {source} must be in (0, 1], got {config.brain.p_in}")
    check_ranges(config, source)
    resolve_phase_starts(phases, config.env.num_envs * config.ppo.num_steps_per_env, config.run.iterations, source)
    check_registered_names(config, source)
    check_schedule_fits_controller(config, source)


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


# --------------------------------------------------------------------------------------------------
# Value ranges and registered names: what the type check alone lets through (a negative learning rate,
# gamma 1.5, `activation: elu`) would otherwise fail deep inside torch or train silently on nonsense.

_SEED_MAX = 2**32 - 1  # numpy's legacy seeding (np.random.seed) accepts [0, 2**32 - 1]

# key -> (predicate, what is expected); NaN fails every predicate, so `.nan` is caught as well.
RANGES: dict[str, tuple[typing.Callable[[float], bool], str]] = {
    "run.iterations": (lambda v: v >= 1, ">= 1"),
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
    "reward.limit": (lambda v: 0 <= v < math.inf, "a finite number >= 0 (a penalty weight)"),
    "reward.alternation": (lambda v: 0 <= v < math.inf, "a finite number >= 0 (a bonus weight)"),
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


# Keys whose value names an entry of a registry (`decentral.registries`, filled by the component that owns
# it), so a new entry there is valid here too; the docs table lists their names as the type.
REGISTERED_NAMES = ("brain.controller", "brain.init", "brain.hidden_init", "brain.activation", "brain.coloring")


def check_registered_names(config: Config, source: str) -> None:
    for key in REGISTERED_NAMES:
        value, allowed = _value_at(config, key), registered_names(key)
        if value not in allowed:
            raise UserError(f"`{key}` expects {' | '.join(map(repr, allowed))}, got {value!r} in {source}")


class UniqueKeyLoader(yaml.SafeLoader):
    """`yaml.SafeLoader` that refuses a key given twice in one mapping (PyYAML silently keeps the last)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            first_line: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":  # `<<: *anchor` may legitimately repeat keys
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    hash(key)
                except TypeError:
                    continue  # the base class reports unhashable keys
                if key in first_line:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key `{key}` (first given at line {first_line[key]})",
                        key_node.start_mark)
                first_line[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep)


    # Bounded input: PyYAML's composer recurses once per nesting level (50,000 `[` end in a RecursionError),
    # and aliases let a few lines stand for billions of nodes ("billion laughs") that every later walk over the
    # data (validation, an error message's repr) would expand.
    def compose_node(self, parent, index):
        depth = getattr(self, "_depth", 0) + 1
        if depth > MAX_YAML_DEPTH:
            raise yaml.composer.ComposerError(None, None, f"nested deeper than {MAX_YAML_DEPTH} levels",
                                              self.peek_event().start_mark)
        self._depth = depth
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth = depth - 1

    def compose_document(self):
        node = super().compose_document()
        if _expanded_nodes(node, {}) > MAX_YAML_NODES:
            raise yaml.composer.ComposerError(None, None, f"its aliases expand to more than {MAX_YAML_NODES:,} "
                                              f"values", node.start_mark)
        return node


MAX_YAML_DEPTH = 64
MAX_YAML_NODES = 100_000


def _expanded_nodes(node, sizes: dict) -> float:
    """Values in `node` with every alias expanded, counted without expanding (shared nodes counted once each
    time they are used; a recursive alias counts as infinite)."""
    key = id(node)
    if key in sizes:
        return sizes[key]
    sizes[key] = math.inf  # while counting its children: a node reached from itself is recursive
    total = 1.0
    if isinstance(node, yaml.SequenceNode):
        for child in node.value:
            total += _expanded_nodes(child, sizes)
            if total > MAX_YAML_NODES:
                break
    elif isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            total += _expanded_nodes(key_node, sizes) + _expanded_nodes(value_node, sizes)
            if total > MAX_YAML_NODES:
                break
    sizes[key] = total
    return total


UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, UniqueKeyLoader.construct_mapping)


def parse_yaml(text: str) -> Any:
    """`yaml.safe_load` that also rejects duplicate keys (raises `yaml.YAMLError`)."""
    return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass


def read_yaml(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise UserError(f"config file {path} not found")
    try:
        raw = path.read_bytes()
    except OSError as error:
        raise UserError(f"config file {path} cannot be read: {error.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise UserError(f"config file {path} is not UTF-8 text (byte 0x{raw[error.start]:02x} at offset "
                        f"{error.start}); save it as UTF-8") from None
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise UserError(f"{path} is not valid YAML{where}: {getattr(error, 'problem', error)}") from None
    return {} if data is None else data


def parse_override(text: str) -> tuple[list[str], Any]:
    """`section.key=value` -> (["section", "key"], YAML-parsed value)."""
    if "=" not in text:
        raise UserError(f"--set expects section.key=value, got {quote(text)}")
    key, raw = text.split("=", 1)
    parts = key.strip().split(".")
    if len(parts) < 2 or not all(parts):
        raise UserError(f"--set expects section.key=value, got {quote(text)}")
    try:
        value = parse_yaml(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    return parts, value


def _coerce_override(parts: list[str], value: Any) -> Any:
    """YAML reads `--set run.name=123` as an int; give str fields their string back."""
    cls: Any = Config
    for part in parts:
        if not dataclasses.is_dataclass(cls):
            return value
        hints = typing.get_type_hints(cls)
        if part not in hints:
            return value
        cls = hints[part]
    if cls is str and not isinstance(value, str):
        return str(value)
    return value


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> Config:
    """Load `path` (or the defaults when None), apply `--set` overrides, validate everything."""
    data = read_yaml(path) if path is not None else {}
    source = str(path) if path is not None else "the default config"
    return config_with_overrides(data, source, overrides)


def config_with_overrides(data: dict, source: str, overrides: list[str] | None = None) -> Config:
    """Validate mapping `data` (read from `source`) with `--set` overrides applied on top."""
    if not isinstance(data, dict):
        raise UserError(f"{source} must hold a mapping of sections, got {type(data).__name__}")
    for text in overrides or []:
        parts, value = parse_override(text)
        value = _coerce_override(parts, value)
        nested: Any = value
        for part in reversed(parts):
            nested = {part: nested}
        data = _merge(data, nested)
        source_note = f"{source} (with --set {text})"
        _build_dataclass(Config, data, "", source_note)  # fail early, naming the override
    return config_from_dict(data, source)


def to_yaml(config: Config) -> str:
    return yaml.safe_dump(config_to_dict(config), sort_keys=False, default_flow_style=None)


def save_config(config: Config, path: str | Path) -> None:
    """Write the resolved config atomically (a run folder's `config.yaml`)."""
    from decentral.io import atomic_write_text

    steps = config.env.num_envs * config.ppo.num_steps_per_env
    starts = resolve_phase_starts(config.schedule.phases, steps, config.run.iterations, str(path))
    phases = ", ".join(f"phase {i} at iteration {start} (env step {start * steps:,})"
                       for i, start in enumerate(starts))
    atomic_write_text(path, "# Fully resolved decentral config: `decentral train --config` this file "
                            f"reproduces the run.\n# Schedule: {phases}.\n" + to_yaml(config))


def _cell(text: str) -> str:
    """Text for a markdown table cell: a bare | would split it."""
    return text.replace("|", "\\|")


def describe_config() -> str:
    """Markdown table of every key with type, default and docstring (docs/reference/config.md, generated by docs/hooks.py)."""
    import ast
    import inspect

    rows = ["| key | type | default | meaning |", "|---|---|---|---|"]

    def field_docs(cls: type) -> dict[str, str]:
        tree = ast.parse(inspect.getsource(cls))
        body = tree.body[0].body  # type: ignore[attr-defined]
        docs = {}
        for node, nxt in zip(body, body[1:]):
            if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
                docs[node.target.id] = " ".join(str(nxt.value.value).split())  # type: ignore[attr-defined]
        return docs

    defaults = Config()
    for section in dataclasses.fields(Config):
        cls = typing.get_type_hints(Config)[section.name]
        docs = field_docs(cls)
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            default = getattr(getattr(defaults, section.name), f.name)
            if f.name == "phases":
                default = "; ".join(f"{'+'.join(p.learn)} from iteration {p.start_iteration}" for p in default)
            key = f"{section.name}.{f.name}"
            type_name = (" | ".join(map(repr, registered_names(key))) if key in REGISTERED_NAMES
                         else _type_name(hints[f.name])).replace("|", "\\|")  # a bare | would split the cell
            rows.append(f"| `{section.name}.{f.name}` | {type_name} | `{default}` | "
                        f"{_cell(docs.get(f.name, ''))} |")
    return "\n".join(rows)
