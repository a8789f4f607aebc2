"""A trained policy rebuilt from a run folder's checkpoint (its parts: `decentral.assembly.parts`), acting
deterministically in one environment or a batch of them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from decentral.assembly.checkpoint import check_state_dict
from decentral.assembly.checkpoint_choice import choose_checkpoint
from decentral.assembly.parts import parts_of_checkpoint
from decentral.config import Config
from decentral.errors import UserError
from decentral.frozen_actions import hold_frozen_actions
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


def load_trained_policy(run_dir: Path | None, checkpoint: Path | str | None = None) -> TrainedPolicy:
    """The deterministic policy of a run's checkpoint: `checkpoint` is a `--checkpoint` choice (best, latest,
    an iteration number or a file; `decentral.assembly.checkpoint_choice`), None for the run's default."""
    chosen = choose_checkpoint(run_dir, checkpoint)
    payload, path = chosen.payload, chosen.path
    parts = parts_of_checkpoint(payload, path)
    config = parts.config
    actor = parts.build_actor(source=f"checkpoint {path}: its controller spec")
    check_state_dict(path, actor, payload["algorithm"]["actor_state_dict"], "actor_state_dict")
    actor.load_state_dict(payload["algorithm"]["actor_state_dict"])
    actor.eval()
    if hasattr(actor, "untie"):  # a bilateral controller: lesions and silencing must reach one leg only
        actor.untie()
    phase = payload.get("phase")
    if phase is not None and (isinstance(phase, bool) or not isinstance(phase, int)
                              or not 0 <= phase < len(config.schedule.phases)):
        raise UserError(f"checkpoint {path}: `phase` {str(phase)[:50]} is not a phase of its schedule "
                        f"(0-{len(config.schedule.phases) - 1})")
    learning = parts.schedule.learning(phase if phase is not None else 0)
    return TrainedPolicy(config=config, actor=actor, multi_agent=parts.multi_agent, learning=learning,
                         iteration=int(payload["iteration"]), checkpoint=chosen.path, notes=chosen.notes,
                         choice=chosen.reason)
