"""Adam for the agent entries of shared parameters as if each agent had its own parameter.

A shared tensor (the action std, the delayed edges between networks) has entries that belong to one agent
(`PerAgentActor.agent_parameter_entries`). While an agent is frozen its entries get no gradient and keep zero
moments, but the tensor's one Adam step counter runs on; when the agent starts learning, Adam's bias correction
(1 - beta^step) is then ~1 while its moments hold one gradient, so its first updates move 2-4 learning rates
instead of one (measured on the default schedule: 1.77 learning rates per update for the knees' std entries).

`AgentEntrySteps` keeps, in the optimiser's own state (so checkpoints and `--resume` carry it), the number of
steps each entry has learned in (`entry_step`) and whether it learned in the last one (`entry_learning`). An
entry that starts learning gets fresh moments and an entry step of 0, and after every optimiser step the entries
whose count differs from the tensor's are recomputed with their own bias correction: exactly the update of a
fresh Adam. Entries whose count equals the tensor's (every entry, when no agent was ever frozen) are left as
torch computed them, so runs without freezing are unchanged.
"""

from __future__ import annotations

import torch


class AgentEntrySteps:
    """Per-entry Adam step counts for the agent entries of shared parameters during one update."""

    def __init__(self, optimizer: torch.optim.Optimizer, actor, learning: torch.Tensor) -> None:
        self.optimizer = optimizer
        self.enabled = _plain_adam(optimizer)
        self.params: list[tuple[torch.nn.Parameter, torch.Tensor]] = []  # (parameter, entries that learn now)
        if not self.enabled:
            return
        owned: dict[int, list] = {}
        for agent, learns in enumerate(learning.bool().tolist()):
            for param, mask in actor.agent_parameter_entries(agent):
                entry = owned.setdefault(id(param), [param, torch.zeros_like(mask), torch.zeros_like(mask)])
                entry[1] |= mask
                if learns:
                    entry[2] |= mask
        for param, mine, learning_entries in owned.values():
            if not param.requires_grad:  # not learned at all (an action std set by `ppo.noise_std_schedule`)
                continue
            self.params.append((param, ~mine | learning_entries))  # entries no agent owns always learn
        self._before: list[tuple[torch.Tensor, torch.Tensor] | None] = []

    def before_step(self) -> None:
        """Reset the moments of entries that start learning; remember the values of entries Adam will miscorrect."""
        self._before = []
        for param, learns in self.params:
            state = self.optimizer.state.get(param)
            if not state or "step" not in state:
                self._before.append(None)
                continue
            step = float(state["step"])
            if "entry_step" not in state:  # a state from before per-entry counts: every entry took every step
                state["entry_step"] = torch.full_like(param, step)
                state["entry_learning"] = torch.ones_like(param)
            starting = learns & (state["entry_learning"] == 0)
            if bool(starting.any()):
                state["exp_avg"][starting] = 0.0
                state["exp_avg_sq"][starting] = 0.0
                state["entry_step"][starting] = 0.0
            state["entry_learning"] = learns.to(param.dtype)
            behind = learns & (state["entry_step"] != step)
            self._before.append((behind, param.detach()[behind].clone()) if bool(behind.any()) else None)

    @torch.no_grad()
    def after_step(self) -> None:
        group_of = {id(p): group for group in self.optimizer.param_groups for p in group["params"]}
        for (param, learns), before in zip(self.params, self._before, strict=True):
            state = self.optimizer.state[param]
            if "entry_step" not in state:  # this was the tensor's first step: step 1 for every learning entry
                state["entry_step"] = learns.to(param.dtype)
                state["entry_learning"] = learns.to(param.dtype)
                continue
            if before is not None:
                behind, value = before
                group = group_of[id(param)]
                beta1, beta2 = group["betas"]
                k = state["entry_step"][behind] + 1
                m, v = state["exp_avg"][behind], state["exp_avg_sq"][behind]
                denom = (v / (1 - beta2**k)).sqrt() + group["eps"]  # torch: sqrt(v) / sqrt(bc2) + eps
                param[behind] = value - group["lr"] * (m / (1 - beta1**k)) / denom
            state["entry_step"][learns] += 1


def _plain_adam(optimizer: torch.optim.Optimizer) -> bool:
    """Plain Adam (what rsl_rl's PPO builds by default): the update rule `after_step` recomputes."""
    if type(optimizer) is not torch.optim.Adam:
        return False
    return all(not g.get("amsgrad") and not g.get("maximize") and not g.get("weight_decay")
               for g in optimizer.param_groups)
