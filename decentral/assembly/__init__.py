"""How a run is put together, below both training (`decentral.runners`) and evaluation (`decentral.evaluation`).

- `parts`: config -> the run's parts (walker options, reference gait, controller spec, rsl_rl's actor / critic /
  algorithm config, reward schedule), for a new run (`assemble`) or a trained one (`parts_of_checkpoint`: the
  config and controller spec a checkpoint stores);
- `schedule`: the per-joint reward schedule;
- `checkpoint`: reading, checking and writing checkpoints; `run_identity`: which run a checkpoint belongs to;
  `checkpoint_choice`: which checkpoint of a run `--checkpoint` names;
- `training_evaluation`: the figures of an evaluation during training and how the best one is ranked (what the
  runner logs and `best.pt` stores);
- `policy`: a checkpoint's deterministic policy, rebuilt from its parts.

The runners and the evaluation depend on this package and not on each other (`tests/test_import_layers.py`);
`decentral.training` is where the two meet (the runner with its evaluation during training).
"""
