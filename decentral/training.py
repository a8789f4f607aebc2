"""The runner as `decentral train` builds it: `DecentralRunner` with its evaluation during training.

The one module that joins training (`decentral.runners`) and evaluation (`decentral.evaluation`), which import
each other in neither direction (`tests/test_import_layers.py`): the runner is handed its evaluator here.
"""

from __future__ import annotations

from pathlib import Path

from decentral.config import Config
from decentral.controller.spec import ControllerSpec
from decentral.evaluation.during_training import TrainingEvaluator
from decentral.runners.train_runner import DecentralRunner


def training_runner(config: Config, run_dir: Path | None, controller_spec: ControllerSpec | dict | None = None,
                    num_envs: int | None = None) -> DecentralRunner:
    """A runner that evaluates every `run.eval_interval` iterations and keeps the best as `checkpoints/best.pt`."""
    return DecentralRunner(config, run_dir, controller_spec=controller_spec, num_envs=num_envs,
                           evaluator=TrainingEvaluator)
