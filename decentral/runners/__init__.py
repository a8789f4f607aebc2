"""Training runs: the runner (rollout + update loop), schedule, checkpoints and metrics."""
