"""Return normalisation: rewards divided by a running std of the discounted return, one column per agent.

rsl_rl normalises observations but not rewards. This is Stable-Baselines3's `VecNormalize(norm_reward=True)`
(what rl-baselines3-zoo's BipedalWalker-v3 entry uses): each environment keeps its discounted return
`R <- gamma * R + r` (reset when its episode ends), a running variance of `R` is updated with every step's
returns, and the reward the algorithm stores is `clip(r / sqrt(var + eps), -clip, +clip)`. The mean is not
subtracted (that would change which policy is optimal). With one column per agent (the per-joint rewards) each
agent's rewards get their own scale.

Everything downstream follows from the scaled rewards: values, returns and advantages are in scaled units, and a
time-out is bootstrapped with the critic's (scaled) value after the scaling. The statistics travel in the
algorithm's checkpoint (`ReturnNormalization.save` / `load`), so `--resume` continues with them; the running
returns do not (a resumed run starts fresh episodes).
"""

from __future__ import annotations

import torch


class ReturnNormalizer:
    """Running std of the discounted return for `num_envs` environments x `columns` reward columns."""

    def __init__(self, num_envs: int, columns: int, gamma: float, clip: float = 10.0, epsilon: float = 1e-8) -> None:
        self.gamma, self.clip, self.epsilon = float(gamma), float(clip), float(epsilon)
        self.returns = torch.zeros(num_envs, columns, dtype=torch.float64)
        # SB3's RunningMeanStd starts at mean 0, var 1 with a pseudo-count of 1e-4.
        self.mean = torch.zeros(columns, dtype=torch.float64)
        self.var = torch.ones(columns, dtype=torch.float64)
        self.count = 1e-4

    @property
    def std(self) -> torch.Tensor:
        """(columns,): the std the rewards are divided by."""
        return torch.sqrt(self.var + self.epsilon)

    def __call__(self, rewards: torch.Tensor, dones: torch.Tensor) -> torch.Tensor:
        """Scale one step's rewards `(num_envs, columns)`; `dones` `(num_envs,)` ends those envs' returns."""
        r = rewards.to(torch.float64).reshape(self.returns.shape)
        self.returns = self.returns * self.gamma + r
        self._update(self.returns)
        scaled = (r / self.std).clamp(-self.clip, self.clip)
        self.returns[dones.reshape(-1).bool()] = 0.0
        return scaled.to(rewards.dtype).reshape(rewards.shape)

    def _update(self, batch: torch.Tensor) -> None:
        """Chan et al.'s parallel update of the running mean and variance (SB3's `RunningMeanStd.update`)."""
        batch_mean, batch_var, n = batch.mean(0), batch.var(0, unbiased=False), batch.shape[0]
        delta = batch_mean - self.mean
        total = self.count + n
        self.mean = self.mean + delta * n / total
        m2 = self.var * self.count + batch_var * n + delta.square() * self.count * n / total
        self.var = m2 / total
        self.count = total

    def state_dict(self) -> dict:
        return {"mean": self.mean.clone(), "var": self.var.clone(), "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        mean, var = torch.as_tensor(state["mean"], dtype=torch.float64), torch.as_tensor(state["var"], dtype=torch.float64)
        if mean.shape != self.mean.shape or var.shape != self.var.shape:
            raise ValueError(f"return normaliser statistics have {tuple(mean.shape)} columns, this run has "
                             f"{tuple(self.mean.shape)}")
        self.mean, self.var, self.count = mean, var, float(state["count"])


class ReturnNormalization:
    """Mixin for an rsl_rl PPO subclass: `normalise_rewards` before storing a step, the statistics in `save`/`load`.

    Put it before `PPO` in the bases; call `init_return_normalization` after `PPO.__init__`."""

    return_normalizer: ReturnNormalizer | None = None

    def init_return_normalization(self, enabled: bool, columns: int, clip: float) -> None:
        self.return_normalizer = (ReturnNormalizer(self.storage.num_envs, columns, self.gamma, clip)
                                  if enabled else None)

    def normalise_rewards(self, rewards: torch.Tensor, dones: torch.Tensor) -> torch.Tensor:
        if self.return_normalizer is None:
            return rewards
        return self.return_normalizer(rewards, dones)

    def save(self) -> dict:
        saved = super().save()
        if self.return_normalizer is not None:
            saved["return_normalizer"] = self.return_normalizer.state_dict()
        return saved

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        result = super().load(loaded_dict, load_cfg, strict)
        if self.return_normalizer is not None:
            if "return_normalizer" in loaded_dict:
                self.return_normalizer.load_state_dict(loaded_dict["return_normalizer"])
            elif strict:
                raise KeyError("return_normalizer (the checkpoint was trained without ppo.return_normalization)")
        return result
