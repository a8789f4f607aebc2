"""Rollout storage for per-agent (vector) rewards."""

from decentral.storage.vector_rollout_storage import VectorRolloutStorage

__all__ = ["VectorRolloutStorage"]
