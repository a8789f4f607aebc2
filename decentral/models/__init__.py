"""rsl_rl model classes (actors and critics) given to rsl_rl by `class_name`."""

from decentral.models.decentral_actor import DecentralActor

__all__ = ["DecentralActor"]
