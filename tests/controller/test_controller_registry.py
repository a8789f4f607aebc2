"""A new controller is a spec, a model and one registry line: a toy one registered here builds, acts, trains
and comes back from its checkpoint, through the same functions a user's run goes through."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torch import nn

from decentral.cli import main
from decentral.config import load_config
from decentral.controller.registry import CONTROLLERS, register_controller
from decentral.controller.spec import ControllerSpec, controller_spec_from_dict
from decentral.assembly.policy import load_trained_policy
from decentral.models.per_agent_actor import PerAgentActor
from decentral.assembly.parts import assemble, controller_spec_for, walker_options
from envs.joint_walker import AGENTS


@dataclass(frozen=True)
class ToyLinearSpec(ControllerSpec):  # 1. the spec
    kind: ClassVar[str] = "toy_linear"
    actor_class: ClassVar[str] = f"{__name__}:ToyLinearActor"
    gain: float = 1.0
    obs_dims: dict[str, int] = field(default_factory=dict)

    @classmethod
    def from_config(cls, config, obs_dims: dict[str, int]) -> ToyLinearSpec:
        return cls(agents=list(obs_dims), gain=0.5, obs_dims=dict(obs_dims))


class ToyLinearActor(PerAgentActor):  # 2. the model: one linear readout per agent
    is_recurrent = False

    def __init__(self, obs, obs_groups, obs_set, output_dim, controller=None, obs_normalization=True,
                 distribution_cfg=None):
        controller = controller_spec_from_dict(controller)
        super().__init__(obs, list(controller.agents), output_dim, obs_normalization, distribution_cfg)
        self.gain = controller.gain
        self.linears = nn.ModuleList(nn.Linear(d, 1) for d in self.obs_dims)

    def forward(self, obs, masks=None, hidden_state=None, stochastic_output=False):
        mean = self.gain * torch.cat([lin(x) for lin, x in zip(self.linears, self.normalised(obs))], -1)
        return self.sample_or_mean(mean, stochastic_output)

    def agent_parameters(self, agent):
        return list(self.linears[agent].parameters())

    def reset(self, dones=None, hidden_state=None):
        pass

    def get_hidden_state(self):
        return None

    def detach_hidden_state(self, dones=None):
        pass


@pytest.fixture
def toy_controller():
    entry = register_controller("toy_linear", ToyLinearSpec)  # 3. the registry line
    yield entry
    del CONTROLLERS["toy_linear"]


TINY = ["--set", "brain.controller=toy_linear", "--set", "env.num_envs=2", "--set", "ppo.num_steps_per_env=16",
        "--set", "ppo.num_mini_batches=1", "--set", "ppo.bptt_chunk_length=0", "--set", "run.iterations=2",
        "--set", "run.export=false", "--set", "run.progress=false", "--set", "run.eval_interval=0",
        "--set", "run.save_interval=1"]


def test_a_registered_toy_controller_builds_and_acts(toy_controller):
    config = load_config(None, [t for t in TINY if t != "--set"])
    spec = controller_spec_for(config)
    assert isinstance(spec, ToyLinearSpec) and spec.agents == list(AGENTS) and spec.gain == 0.5
    assert controller_spec_from_dict(spec.to_dict()) == spec  # what a checkpoint stores comes back typed
    actor = assemble(config, spec).build_actor()
    obs = TensorDict({agent: torch.randn(3, spec.obs_dims[agent]) for agent in AGENTS}, batch_size=[3])
    actions = actor(obs)
    assert actions.shape == (3, len(AGENTS)) and torch.isfinite(actions).all()


def test_a_registered_toy_controller_trains_and_its_checkpoint_evaluates(toy_controller, tmp_path):
    run_dir = tmp_path / "toy"
    assert main(["train", "--run-dir", str(run_dir), *TINY]) == 0
    first, last = (load_trained_policy(run_dir, str(i)) for i in (1, 2))
    assert isinstance(last.actor, ToyLinearActor) and last.iteration == 2
    assert not torch.equal(first.actor.linears[0].weight, last.actor.linears[0].weight)  # PPO moved it
    env_spec = walker_options(last.config).spec()
    action = last.act({agent: np.zeros(env_spec.obs_dim(agent)) for agent in AGENTS}, np.zeros(env_spec.state_dim),
                      np.zeros(len(AGENTS)))
    assert action.shape == (len(AGENTS),) and np.all(np.abs(action) <= 1)
