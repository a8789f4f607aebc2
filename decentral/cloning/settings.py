"""`decentral clone`'s settings and seed blocks (no torch here: the CLI reads the defaults while building its parser)."""

from __future__ import annotations

from dataclasses import dataclass

from decentral.errors import UserError

ROLLOUT_SEED = 5_000_000
HELDOUT_SEED = 6_000_000
MAX_ITERATIONS = 500  # ROLLOUT_SEED + 1,024 x 500 stays below HELDOUT_SEED
MAX_STEPS = 100_000
MAX_ENVS = 1024


@dataclass
class CloneSettings:
    """What `decentral clone` does (its options); the controller and the walker come from the config."""

    iterations: int = 8
    rollout_steps: int = 500
    num_envs: int = 16
    beta: float = 1.0
    beta_decay: float = 0.5
    epochs: int = 20
    chunk: int = 32
    batch: int = 32
    learning_rate: float = 1e-3
    heldout_envs: int = 16

    def check(self) -> None:
        ints = {"--iterations": (self.iterations, MAX_ITERATIONS), "--rollout-steps": (self.rollout_steps, MAX_STEPS),
                "--num-envs": (self.num_envs, MAX_ENVS), "--epochs": (self.epochs, 10_000),
                "--chunk": (self.chunk, MAX_STEPS), "--batch": (self.batch, 100_000),
                "--heldout-envs": (self.heldout_envs, MAX_ENVS)}
        for name, (value, limit) in ints.items():
            if not 1 <= value <= limit:
                raise UserError(f"{name} must be in [1, {limit:,}], got {value}")
        for name, value in (("--beta", self.beta), ("--beta-decay", self.beta_decay)):
            if not 0.0 <= value <= 1.0:
                raise UserError(f"{name} must be in [0, 1], got {value}")
        if not 0.0 < self.learning_rate <= 1.0:
            raise UserError(f"--learning-rate must be in (0, 1], got {self.learning_rate}")

    def beta_at(self, iteration: int) -> float:
        return self.beta * self.beta_decay**iteration
