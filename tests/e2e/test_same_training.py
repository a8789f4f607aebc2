"""Issue 47: what makes training faster leaves the training itself unchanged. Two tiny runs with the same seed, the
envs stepped in one process or split over this process and a worker (`env.workers`), log the same metrics and
write bitwise the same checkpoint tensors."""

from __future__ import annotations

import pandas as pd
import torch

from tests.conftest import run_cli

SETS = ["run.iterations=3", "env.num_envs=4", "ppo.num_steps_per_env=16", "ppo.num_mini_batches=2",
        "run.eval_interval=0", "run.export=false", "run.save_interval=3", "run.progress=false"]
TIMING = ("steps_per_s", "collect_s", "learn_s")  # wall-clock columns: the only ones allowed to differ


def _train(run_dir, *extra):
    args = [a for s in SETS + list(extra) for a in ("--set", s)]
    result = run_cli("train", "--config", "configs/default.yaml", "--run-dir", str(run_dir), *args)
    assert result.returncode == 0, result.stderr
    return pd.read_csv(run_dir / "metrics.csv"), torch.load(run_dir / "checkpoints" / "model_3.pt",
                                                            weights_only=False)["algorithm"]


def _assert_same(a, b):
    (metrics_a, alg_a), (metrics_b, alg_b) = a, b
    pd.testing.assert_frame_equal(metrics_a.drop(columns=list(TIMING)), metrics_b.drop(columns=list(TIMING)))
    for part in ("actor_state_dict", "critic_state_dict"):
        assert alg_a[part].keys() == alg_b[part].keys()
        for key, tensor in alg_a[part].items():
            assert torch.equal(tensor, alg_b[part][key]), f"{part}.{key}"


def test_env_workers_train_bitwise_alike(tmp_path):
    _assert_same(_train(tmp_path / "one"), _train(tmp_path / "split", "env.workers=2"))
