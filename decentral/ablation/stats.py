"""The ablation's statistics moved to `decentral.statistics` (one module for evaluation, ablations and the study
scripts); this name stays for scripts and notebooks that import it."""

from decentral.statistics import *  # noqa: F401,F403
from decentral.statistics import CONFIDENCE, Comparison, Interval  # noqa: F401
