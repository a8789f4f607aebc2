"""Rollout storage for per-agent (vector) rewards."""

from decentral.storage.vector_rollout_storage import ChunkBatch, VectorRolloutStorage

__all__ = ["ChunkBatch", "VectorRolloutStorage"]
