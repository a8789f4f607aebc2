"""Learning algorithms: shared-critic PPO with per-agent rewards on top of rsl_rl."""

from decentral.algorithms.vector_ppo import VectorPPO

__all__ = ["VectorPPO"]
