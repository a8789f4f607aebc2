"""Which terrain seeds are used for what. Each block has one job, so a figure measured on one block is not an
estimate that was selected on it (episode i of a block uses seed `start + i`):

- training: the env seeds of `run.seed` (`seed + j` for env j, then each env's own RNG);
- evaluation during training, and so the choice of `best.pt`: `run.eval_seed` (default 1,000,000 + i);
- behaviour cloning (`decentral clone`): its rollouts 5,000,000 + 1,024 k + j (iteration k), its held-out
  episodes 6,000,000 + j
  (`decentral.cloning.settings`);
- the robustness suite: `decentral.evaluation.robustness_suite.SUITE_SEED` (3,000,000 + i);
- the standard evaluation (`decentral evaluate`'s default, every table's figure): `STANDARD_SEED` + i, which
  nothing else uses; `run.eval_seed`'s block may not overlap it (`decentral.config.validation`). The "fresh"
  block 2,000,000 + i of earlier tables was compared on for weeks and is retired.
"""

#: The first seed of the standard evaluation's held-out block.
STANDARD_SEED = 7_000_000
#: Episodes of the standard evaluation (Gymnasium's "solved" is a mean over 100 consecutive episodes).
STANDARD_EPISODES = 100
#: Seeds `STANDARD_SEED + i`, i < RESERVED, are kept for it.
RESERVED = 100_000
