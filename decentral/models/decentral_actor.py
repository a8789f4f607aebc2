"""The decentral controller as an rsl_rl actor model (class `DecentralActor`, given to rsl_rl by class name).

One BrainRNN per joint agent plus (optionally) one coordination BrainRNN, evaluated together in one
block-structured pass per environment step (`BrainRNNUnion`). Agent i's network reads only agent i's
observation group; the coordination network reads no observation, only the joint networks' interface
neurons, and writes back into them along the connectome's interface edges, always with a one-tick delay.
So agent i's action depends on agent i's observation, its own network's state and what arrives through
the coordination network, and nothing else.

rsl_rl contract: the hidden state is one tensor `(1, num_envs, total_nodes)` (shaped like a one-layer GRU
state so rsl_rl's storage saves it and cuts recurrent mini-batches from it); rollout mode keeps it
inside the model, batch mode (`masks` given) runs padded trajectories from their saved start states.
"""

from __future__ import annotations

import torch
import torch.nn as nn
from rsl_rl.utils import unpad_trajectories
from tensordict import TensorDict

from decentral.brain import BrainRNN, BrainRNNUnion
from decentral.brain.union import own_copies
from decentral.controller.spec import ControllerSpec, controller_spec_from_dict
from decentral.models.per_agent_actor import PerAgentActor


class DecentralActor(PerAgentActor):
    """Per-joint BrainRNNs (+ coordination) with a Gaussian over the joint actions."""

    is_recurrent: bool = True

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict[str, list[str]],
        obs_set: str,
        output_dim: int,
        controller: ControllerSpec | dict | None = None,
        obs_normalization: bool = True,
        distribution_cfg: dict | None = None,
    ) -> None:
        if controller is None:
            raise ValueError("DecentralActor needs a `controller` spec (see decentral.controller.build)")
        controller = controller_spec_from_dict(controller)
        super().__init__(obs, list(controller.agents), output_dim, obs_normalization, distribution_cfg)
        self.controller_spec = controller
        self.obs_groups = list(obs_groups[obs_set])
        if self.obs_groups != self.agents:
            raise ValueError(f"actor obs groups {self.obs_groups} must be the agents {self.agents}, in order")
        if output_dim != len(self.agents):
            raise ValueError(f"one action per agent expected: {len(self.agents)} agents, {output_dim} actions")

        nets = [BrainRNN.from_wiring(w) for w in controller.networks]
        shared = list(controller.shared_nets) or list(range(len(nets)))
        nets = [nets[k] for k in shared]  # a bilateral controller's leg-1 slots hold leg 0's modules
        self.union = BrainRNNUnion(nets, delayed_edges=[tuple(e) for e in controller.delayed_edges],
                                   delayed_ties=list(controller.delayed_ties) or None)
        if controller.shared_nets and self.obs_normalization:
            # Twins read their observations through one normaliser (statistics pooled over both legs), so that
            # swapping the legs' observations swaps the actions exactly.
            for agent, net in enumerate(controller.agent_net):
                self.normalizers[agent] = self.normalizers[controller.agent_net.index(shared[net])]
        self.agent_net: list[int] = list(controller.agent_net)
        self.num_nets = len(nets)
        for agent, net in zip(self.agents, self.agent_net):
            if nets[net].n_outputs != 1 or nets[net].n_inputs != obs[agent].shape[-1]:
                raise ValueError(f"network for {agent} has {nets[net].n_inputs} inputs / {nets[net].n_outputs} "
                                 f"outputs; expected {obs[agent].shape[-1]} / 1")
        self.hidden_state: torch.Tensor | None = None

    def untie(self) -> None:
        """Give each slot of a bilateral controller its own copy of its network, edges and normaliser, with the
        values they have now (the same function; see `BrainRNNUnion.untie`). Evaluation does this so that a
        lesion or silencing of one leg's network leaves its twin alone."""
        self.union.untie()
        own_copies(self.normalizers)

    # -- core ---------------------------------------------------------------------------------------

    @property
    def hidden_size(self) -> int:
        return self.union.hidden_size

    def _net_inputs(self, obs: TensorDict) -> list[torch.Tensor]:
        """Observation of each network, in union order (empty for networks that read none)."""
        inputs: list[torch.Tensor | None] = [None] * self.num_nets
        for net, x in zip(self.agent_net, self.normalised(obs)):
            inputs[net] = x
        template = obs[self.agents[0]]
        return [x if x is not None else template.new_zeros(*template.shape[:-1], 0) for x in inputs]

    def _actions_from(self, outputs: list[torch.Tensor]) -> torch.Tensor:
        return torch.cat([outputs[net] for net in self.agent_net], dim=-1)

    def tick(self, obs: TensorDict, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One environment step for all agents: (action means (B, A), new hidden (B, H))."""
        outputs, hidden = self.union(self._net_inputs(obs), hidden)
        return self._actions_from(outputs), hidden

    def forward(
        self,
        obs: TensorDict,
        masks: torch.Tensor | None = None,
        hidden_state: torch.Tensor | None = None,
        stochastic_output: bool = False,
    ) -> torch.Tensor:
        if masks is not None:  # batch mode: padded trajectories (T, N, ...) from their saved start states
            if hidden_state is None:
                raise ValueError("hidden states not passed to DecentralActor during the policy update")
            outputs, _ = self.union.forward_sequence(self._net_inputs(obs), hidden_state[0])
            mean = unpad_trajectories(self._actions_from(outputs), masks)
        else:
            batch = obs.batch_size[0]
            if self.hidden_state is None:
                self.init_hidden_state(batch)
            mean, hidden = self.tick(obs, self.hidden_state[0])
            self.hidden_state = hidden.unsqueeze(0)
        return self.sample_or_mean(mean, stochastic_output)

    # -- recurrent-state protocol used by rsl_rl --------------------------------------------------------

    def reset(self, dones: torch.Tensor | None = None, hidden_state: torch.Tensor | None = None) -> None:
        if dones is None:
            self.hidden_state = hidden_state
            return
        if self.hidden_state is None:
            return
        done = dones.reshape(-1).bool()
        if done.any():
            fresh = self.union.initial_state(int(done.sum())).to(self.hidden_state)
            self.hidden_state[0, done] = fresh

    def get_hidden_state(self) -> torch.Tensor | None:
        return self.hidden_state

    def detach_hidden_state(self, dones: torch.Tensor | None = None) -> None:
        if self.hidden_state is not None:
            self.hidden_state = self.hidden_state.detach()

    def agent_parameters(self, agent: int) -> list[nn.Parameter]:
        """Parameters that belong to agent `agent` alone (its BrainRNN), for freezing by the schedule."""
        return list(self.union.nets[self.agent_net[agent]].parameters())

    def agent_parameter_entries(self, agent: int) -> list[tuple[nn.Parameter, torch.Tensor]]:
        """The agent's action-std entry and the delayed edges that end in its network."""
        dst = torch.as_tensor([e[2] for e in self.union.delayed_edges], dtype=torch.long)
        into = (dst == self.agent_net[agent]).to(self.union.delayed_weight.device)
        return super().agent_parameter_entries(agent) + [(self.union.delayed_weight, into)]

    def init_hidden_state(self, batch_size: int) -> None:
        """Draw the rollout's initial state now (`hidden_init`), so it can be stored before the first step."""
        self.hidden_state = self.union.initial_state(batch_size).unsqueeze(0)

    # -- export --------------------------------------------------------------------------------------

    def as_jit(self) -> nn.Module:
        return _ExportedDecentralPolicy(self)

    def as_onnx(self, verbose: bool = False) -> nn.Module:
        return _ExportedDecentralPolicy(self)


class _ExportedDecentralPolicy(nn.Module):
    """Deterministic one-step policy for export: (concatenated agent observations, hidden) -> (actions, hidden).

    The agent observations are concatenated in agent order; `obs_dims` says where each one ends.
    """

    def __init__(self, actor: DecentralActor) -> None:
        super().__init__()
        self.actor = actor  # traced and saved right away, so no copy is needed
        self.obs_dims = list(actor.obs_dims)

    def forward(self, obs: torch.Tensor, hidden: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        parts = torch.split(obs, self.obs_dims, dim=-1)
        mean, hidden = self.actor.tick(dict(zip(self.actor.agents, parts)), hidden)  # type: ignore[arg-type]
        return mean, hidden

    def get_dummy_inputs(self) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.zeros(1, sum(self.obs_dims)), torch.zeros(1, self.actor.hidden_size)
