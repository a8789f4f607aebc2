"""The config schema: one dataclass per section (`connectome`, `brain`, `env`, `reward`, `schedule`, `ppo`,
`run`), each field with its type, default and docstring (the docs' configuration table is generated from them,
`decentral.config.describe`)."""

from __future__ import annotations

from dataclasses import dataclass, field, make_dataclass
from typing import Literal

from envs.declarations import BODY_PARAMETERS, REWARD_TERMS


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
    bilateral: bool = False
    """One hip and one knee network shared by both legs (each leg feeds its own observation and keeps its own
    state), their observation normalisers shared and each leg-1 interface edge tied to its leg-0 mirror: the
    controller is then exactly leg-swap symmetric, as the fly's mirrored legs. Needs both legs wired alike
    (`connectome.mirror: true` with both legs on one neuropil; `configs/bilateral.yaml`) and a schedule that
    treats both legs alike."""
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


def _declared(name: str, doc: str, fields: list[tuple[str, type, object, str]]) -> type:
    """A config section whose keys are declared elsewhere (`envs.declarations`): `(key, type, default, doc)` each,
    in order; the docs' configuration table reads the docs from `__field_docs__`."""
    def default(value):
        if isinstance(value, list):
            return field(default_factory=lambda: list(value))
        return field(default=value)

    cls = make_dataclass(name, [(key, kind, default(value)) for key, kind, value, _ in fields])
    cls.__module__ = __name__  # make_dataclass names the caller only from Python 3.12 on
    cls.__doc__ = doc
    cls.__field_docs__ = {key: text for key, _, _, text in fields}
    return cls


def _body_key(parameter) -> tuple[str, type, object, str]:
    number = int if parameter.integer else float
    if parameter.drawn:
        return parameter.config_key, list[number], list(parameter.config_default), parameter.doc
    return parameter.config_key, number, parameter.config_default, parameter.doc


BodyConfig = _declared(
    "BodyConfig",
    """The body drawn at every episode's reset (`envs.joint_walker.body`); every default is the native walker, and
    native ranges leave the walker unchanged. A range is [low, high], drawn uniformly, each segment / joint on its
    own. One key per `envs.declarations.BODY_PARAMETERS` entry.""",
    [_body_key(parameter) for parameter in BODY_PARAMETERS])


@dataclass
class EnvConfig:
    """The per-joint walker and how many copies run per rollout."""

    num_envs: int = 16
    """Environment copies stepped together."""
    workers: int = 1
    """Processes stepping the physics: the envs split into this many shares, this process stepping the first
    while `workers - 1` worker processes step the others at the same time (1: all in this process). The results
    do not depend on it; the speed does (docs/results/throughput.md)."""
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
    a trained default controller; it limps), `alternating` = the shipped alternating gait (hips in anti-phase,
    recorded from a bilateral controller), `procedural` = gymnasium's scripted walker, the default of runs before
    it."""
    include_phase_in_state: bool = False
    """Append the reference phase to the critic's global state."""
    include_phase_in_obs: bool = False
    """Append the reference phase (sin, cos) to every agent's observation: a clock the actors share, so that they
    can follow the reference in time (imitation)."""
    leg_phase_offset: float = 0.0
    """A clock per leg (with `include_phase_in_obs`): leg 1's agents see the phase shifted by this fraction of a
    cycle, in [0, 1). At 0.5 on the bilateral controller (`brain.bilateral`), leg 1 runs leg 0's program half a
    cycle later: the legs alternate by construction once the policy uses its clock (`configs/leg_clock.yaml`)."""
    body: BodyConfig = field(default_factory=BodyConfig)
    """Body perturbations, off by default (see the `env.body.*` keys)."""

    def phase_inputs(self) -> list[str]:
        """The `include_phase_in_*` keys that are on: where the reference phase is fed to the networks (what has no
        leg-swap image and no place in a recorded reference)."""
        return [key for key in ("include_phase_in_state", "include_phase_in_obs", "leg_phase_offset")
                if getattr(self, key)]


RewardConfig = _declared(
    "RewardConfig",
    """Default per-agent reward weights (report 3.2.2); schedule phases may override them per joint. One key per
    `envs.declarations.REWARD_TERMS` entry (the gait terms: `envs.joint_walker.gait_terms`).""",
    [(term.name, float, term.default, term.doc) for term in REWARD_TERMS])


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
    schedule: Literal["fixed", "adaptive", "linear"] = "fixed"
    """`adaptive` changes the learning rate to keep the KL near `desired_kl`; `linear` anneals it from
    `learning_rate` to `learning_rate_final` over the run's `run.iterations` (`decentral.algorithms.annealing`)."""
    learning_rate_final: float = 0.0
    """Where `schedule: linear` ends (0: annealed to zero, as rl-algo-impls' BipedalWalker PPO)."""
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
    """PPO ratio clipping (rsl_rl clips the value update with the same parameter, `use_clipped_value_loss`)."""
    clip_schedule: Literal["fixed", "linear"] = "fixed"
    """`linear`: the clip range anneals from `clip_param` to `clip_param_final` over the run's `run.iterations`
    (the value clipping with it, as rsl_rl ties the two)."""
    clip_param_final: float = 0.0
    """Where `clip_schedule: linear` ends."""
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
    noise_std_type: Literal["scalar", "log"] = "scalar"
    """How rsl_rl's Gaussian keeps the state-independent action std: the std itself, or its log (a learned
    log-std moves by ratios, so it cannot cross 0)."""
    min_noise_std: float = 0.0
    """A floor under the learned action std (rsl_rl's `std_range`; 0: rsl_rl's own floor of 1e-6)."""
    noise_std_schedule: Literal["learned", "linear"] = "learned"
    """`learned`: PPO learns the std; `linear`: the std is not learned but follows a line from `init_noise_std`
    to `noise_std_final` over the run's `run.iterations`."""
    noise_std_final: float = 0.1
    """Where `noise_std_schedule: linear` ends."""
    return_normalization: bool = False
    """Divide the rewards PPO learns from by a running std of the discounted return, one per agent
    (Stable-Baselines3's `VecNormalize(norm_reward=True)`, rl-baselines3-zoo's BipedalWalker setting;
    `decentral.algorithms.return_normalization`); the statistics are saved in checkpoints. Logged returns,
    evaluations and `best.pt` stay on the native reward."""
    return_clip: float = 10.0
    """With `return_normalization`: the scaled rewards are clipped to +- this (SB3's `clip_reward`)."""
    train_fall_reward: float = -100.0
    """The native reward of a fall (BipedalWalker's -100) as PPO sees it during training only (-100: unchanged);
    every evaluation, `best.pt` choice, logged return and figure stays on the native reward. With per-joint
    rewards each agent gets it times its `reward.native` weight."""
    obs_normalization: bool = True
    """Running mean/std normalisation of observations (actor and critic)."""
    symmetry: Literal["none", "augmentation", "mirror_loss"] = "none"
    """Leg-swap symmetry for the single-agent MLP baseline (`brain.controller: mlp`), through rsl_rl's `Symmetry`
    extension (Mittal et al., ICRA 2024): `augmentation` adds every mini-batch's leg-swapped copy (observations and
    actions, same advantages and returns), `mirror_loss` adds `mirror_loss_coef` x the MSE between the policy's
    mean on the swapped observation and the swapped mean. rsl_rl refuses recurrent policies; a BrainRNN controller
    is made exactly symmetric with `brain.bilateral` instead."""
    mirror_loss_coef: float = 1.0
    """Weight of the mirror loss (`ppo.symmetry: mirror_loss`)."""
    teacher_coef: float = 0.0
    """Weight of a behaviour-cloning term in every PPO update (0: off): the mean squared error between the actor's
    mean action and gymnasium's scripted walker's action on the states the rollout visited, the teacher's state
    machine running alongside each environment (issue 36: a decaying cloning loss, so that PPO from a cloned
    controller does not unlearn its gait; `decentral.cloning.teacher_term`). Per-joint controllers only."""
    teacher_decay_steps: int = 1_000_000
    """Env steps over which `ppo.teacher_coef` decays linearly to 0."""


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
    evaluation so far is kept as `checkpoints/best.pt` (`decentral.evaluation.during_training`)."""
    eval_episodes: int = 20
    """Deterministic episodes per evaluation during training, run at once. `best.pt` is chosen on them: on 3
    (the default before the standard evaluation) neighbouring evaluations of one run read 317, 187, 203, 260,
    129, ..., and the choice was mostly noise; 20 cost ~1.6x the time of 3 batched."""
    best_by: Literal["return", "alternating"] = "return"
    """What makes an evaluation the best so far (`checkpoints/best.pt`): `return`, the highest mean return;
    `alternating`, an evaluation whose gait alternates (issue 21's criteria, `decentral.evaluation.gait`) beats
    one whose gait does not, and the mean return decides between two of a kind (`decentral.assembly.training_evaluation
    .BEST_BY`). Training is the same under either; only which checkpoint becomes `best.pt` differs."""
    eval_seed: int = 1_000_000
    """Episode i of every evaluation during training uses seed eval_seed + i (training never seeds an episode
    there). It may not overlap the standard evaluation's held-out block (7,000,000 + i,
    `decentral.evaluation.standard`), where `decentral evaluate` measures what was selected here."""
    torch_threads: int = 1
    """torch intra-op threads (1 is fastest for these small networks)."""
    export: bool = True
    """Export the trained policy (TorchScript and ONNX) at the end."""
    progress: bool = True
    """Show a progress bar."""
    init_checkpoint: str = ""
    """Start a fresh run's actor from this checkpoint's actor weights (a `.pt` file, or a run folder: its latest
    checkpoint), e.g. one written by `decentral clone`; empty: a fresh initialisation. The controller must be
    wired like this run's; the action std is the run's `ppo.init_noise_std`, the critic and optimiser start fresh.
    A resumed run continues from its own checkpoint instead (`decentral.cloning.warm_start`)."""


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
