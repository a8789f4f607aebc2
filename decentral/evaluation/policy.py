"""A trained policy rebuilt from a run folder's checkpoint, acting deterministically in one environment."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from rsl_rl.utils import resolve_class
from tensordict import TensorDict

from decentral.config import Config, config_from_dict
from decentral.controller.spec import controller_spec_from_dict
from decentral.errors import UserError
from decentral.frozen_actions import hold_frozen_actions
from decentral.runners.checkpoint import check_state_dict
from decentral.runners.schedule import RewardSchedule
from decentral.runners.setup import rsl_train_cfg, walker_options
from envs.joint_walker import AGENTS


@dataclass
class TrainedPolicy:
    """The actor of a checkpoint plus what it needs to act: the agent split and the frozen agents."""

    config: Config
    actor: torch.nn.Module
    multi_agent: bool
    learning: np.ndarray
    iteration: int
    checkpoint: Path | None
    notes: list[str] = field(default_factory=list)
    """Why another checkpoint than the newest was used (unreadable newer ones), for the user to see."""
    choice: str = ""
    """Which checkpoint this is and why it was chosen (`best.pt: the run's best evaluation, ...`)."""

    def __post_init__(self) -> None:
        # The policy acts in float64 and its actions are rounded to float32 for the physics. A float32 actor's
        # output depends on the batch size at the last bit (a different matrix kernel), and the walker's contacts
        # make such differences grow into different episodes within a few hundred steps; in float64 they stay
        # far below float32's resolution, so an episode is the same whether it runs alone or beside 99 others.
        self.actor.double()

    @property
    def reads_lidar(self) -> bool:
        """Whether the actor reads the walker's lidar: the single-agent MLP reads the whole state, a per-joint
        controller only with `env.lidar` (an evaluation without it skips the ray casts: `run_episodes`)."""
        return not self.multi_agent or bool(self.config.env.lidar)

    def reset(self, seeds: list[int] | None = None) -> None:
        """A fresh recurrent state for a batch of episodes. With `brain.hidden_init: normal` episode i's initial
        state is drawn from its own seed `seeds[i]`, so a deterministic evaluation is reproducible and one
        episode's start does not depend on which others run beside it (None: drawn from torch's global RNG)."""
        union = getattr(self.actor, "union", None)
        if seeds is None or union is None or self.config.brain.hidden_init == "zeros":
            self.actor.reset(hidden_state=None)
            return
        states = [union.initial_state(1, torch.Generator().manual_seed(int(seed) % 2**63)) for seed in seeds]
        self.actor.reset(hidden_state=torch.cat(states).unsqueeze(0))

    @torch.no_grad()
    def act(self, obs: dict[str, np.ndarray], state: np.ndarray, reference_actions: np.ndarray) -> np.ndarray:
        """Deterministic actions in agent order, (4,) for one episode's observations (obs[agent] (d,), state (S,))
        or (N, 4) for a batch (obs[agent] (N, d), state (N, S)); frozen agents hold their fixed action, as in
        training."""
        single = np.ndim(state) == 1
        batch = 1 if single else len(state)
        groups = {agent: torch.as_tensor(obs[agent], dtype=torch.float64).reshape(batch, -1) for agent in AGENTS}
        groups["state"] = torch.as_tensor(state, dtype=torch.float64).reshape(batch, -1)
        actions = self.actor(TensorDict(groups, batch_size=[batch])).reshape(batch, -1).numpy().copy()
        if single:
            actions = actions.reshape(-1)
        if self.multi_agent:
            actions = hold_frozen_actions(actions, self.learning, self.config.schedule.frozen_action,
                                          lambda: reference_actions)
        return np.clip(actions, -1.0, 1.0)


def build_actor(config: Config, spec, source: str = "the controller spec") -> torch.nn.Module:
    """A fresh actor for `config` and controller spec (None: the single-agent MLP), as training builds it."""
    cfg = rsl_train_cfg(config, spec)
    env_spec = walker_options(config).spec()
    # The models only need the observation shapes to be built.
    shapes = {agent: torch.zeros(1, env_spec.obs_dim(agent)) for agent in AGENTS}
    shapes["state"] = torch.zeros(1, env_spec.state_dim)
    obs = TensorDict(shapes, batch_size=[1])
    actor_class, actor_cfg = resolve_class(cfg["actor"])
    try:
        return actor_class(obs, cfg["obs_groups"], "actor", len(AGENTS), **actor_cfg)
    except (KeyError, TypeError, ValueError, IndexError, RuntimeError) as error:  # a damaged spec
        raise UserError(f"{source} does not build a controller "
                        f"({type(error).__name__}: {' '.join(str(error).split())[:200]})") from None


def load_trained_policy(run_dir: Path | None, checkpoint: Path | str | None = None) -> TrainedPolicy:
    """The deterministic policy of a run's checkpoint: `checkpoint` is a `--checkpoint` choice (best, latest,
    an iteration number or a file; `decentral.evaluation.checkpoint_choice`), None for the run's default."""
    from decentral.controller.registry import is_single_agent
    from decentral.evaluation.checkpoint_choice import choose_checkpoint

    chosen = choose_checkpoint(run_dir, checkpoint)
    payload, path = chosen.payload, chosen.path
    config = config_from_dict(payload["config"], source=f"{path} (stored config)")
    try:
        spec = controller_spec_from_dict(payload["controller_spec"])
    except (KeyError, TypeError, ValueError) as error:
        raise UserError(f"checkpoint {path}: `controller_spec` cannot be read ({type(error).__name__}: "
                        f"{' '.join(str(error).split())[:200]})") from None
    if (spec is None) != is_single_agent(config.brain.controller):
        raise UserError(f"checkpoint {path}: `controller_spec` does not fit its `{config.brain.controller}` "
                        f"controller")
    actor = build_actor(config, spec, source=f"checkpoint {path}: its controller spec")
    check_state_dict(path, actor, payload["algorithm"]["actor_state_dict"], "actor_state_dict")
    actor.load_state_dict(payload["algorithm"]["actor_state_dict"])
    actor.eval()
    if hasattr(actor, "untie"):  # a bilateral controller: lesions and silencing must reach one leg only
        actor.untie()
    schedule = RewardSchedule.for_config(config)
    phase = payload.get("phase")
    if phase is not None and (isinstance(phase, bool) or not isinstance(phase, int)
                              or not 0 <= phase < len(config.schedule.phases)):
        raise UserError(f"checkpoint {path}: `phase` {str(phase)[:50]} is not a phase of its schedule "
                        f"(0-{len(config.schedule.phases) - 1})")
    learning = schedule.learning(phase if phase is not None else 0)
    return TrainedPolicy(config=config, actor=actor, multi_agent=spec is not None, learning=learning,
                         iteration=int(payload["iteration"]), checkpoint=chosen.path, notes=chosen.notes,
                         choice=chosen.reason)
