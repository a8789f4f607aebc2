"""Schedule phases given in env steps or as a fraction of the budget: resolution, validation, the ablation file."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from decentral.cli import main
from decentral.config import load_config
from decentral.errors import UserError
from decentral.assembly.schedule import RewardSchedule

REPO = Path(__file__).resolve().parents[2]
TINY = ["env.num_envs=2", "ppo.num_steps_per_env=16", "ppo.num_mini_batches=1", "ppo.num_learning_epochs=1",
        "run.progress=false", "run.export=false"]  # 32 env steps per iteration


def phases(*starts: str) -> str:
    """`schedule.phases=[...]`: hips from the first start, then everyone from each further one."""
    items = [f"{{{start}, learn: [{'hip' if i == 0 else 'all'}]}}" for i, start in enumerate(starts)]
    return f"schedule.phases=[{', '.join(items)}]"


def starts(*overrides: str) -> list[int]:
    return RewardSchedule.for_config(load_config(None, list(overrides))).starts


def test_start_step_resolves_to_the_first_iteration_whose_env_step_count_reaches_it():
    # Iteration i starts after i * 32 env steps: 32 is reached at iteration 1, 33 only at iteration 2.
    assert starts(*TINY, phases("start_step: 0", "start_step: 32")) == [0, 1]
    assert starts(*TINY, phases("start_step: 0", "start_step: 33")) == [0, 2]
    assert starts(*TINY, phases("start_step: 0", "start_step: 64")) == [0, 2]
    assert starts(*TINY, phases("start_step: 0", "start_step: 65")) == [0, 3]
    # Twice the environments, twice the steps per iteration: the same env step, half the iteration.
    assert starts(*TINY, "env.num_envs=4", phases("start_step: 0", "start_step: 128")) == [0, 2]
    # Past the run's end is allowed (the phase never comes), as for start_iteration.
    assert starts(*TINY, "run.iterations=3", phases("start_step: 0", "start_step: 10000")) == [0, 313]


def test_training_switches_phase_at_that_iteration(tmp_path, capsys):
    from decentral.training import training_runner

    config = load_config(None, TINY + ["run.iterations=3", phases("start_iteration: 0", "start_step: 33")])
    runner = training_runner(config, tmp_path)
    runner.train(config.run.iterations)
    with (tmp_path / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["phase"]) for r in rows] == [0, 0, 1]
    assert [int(r["env_steps"]) for r in rows] == [32, 64, 96]  # counted after each iteration
    assert "phase 1 (from iteration 2 = env step 64, start_step 33): learning hip_0" in capsys.readouterr().out
    header = (tmp_path / "config.yaml").read_text().splitlines()[1]
    assert header == "# Schedule: phase 0 at iteration 0 (env step 0), phase 1 at iteration 2 (env step 64)."
    assert load_config(tmp_path / "config.yaml").schedule.phases[1].start_step == 33  # reloads as written


@pytest.mark.parametrize("shape", [(2, 16, 8), (4, 16, 8), (2, 32, 20), (3, 16, 40)])
def test_the_same_schedule_in_iterations_steps_and_fractions_gives_the_same_phases(shape):
    num_envs, steps, iterations = shape
    run = [f"env.num_envs={num_envs}", f"ppo.num_steps_per_env={steps}", "ppo.num_mini_batches=1",
           f"run.iterations={iterations}"]
    per_iteration = num_envs * steps
    # Phases at a quarter and at half of the run (iterations divisible by 4).
    by_iteration = starts(*run, phases("start_iteration: 0", f"start_iteration: {iterations // 4}",
                                       f"start_iteration: {iterations // 2}"))
    by_step = starts(*run, phases("start_step: 0", f"start_step: {iterations // 4 * per_iteration}",
                                  f"start_step: {iterations // 2 * per_iteration}"))
    by_fraction = starts(*run, phases("start_fraction: 0", "start_fraction: 0.25", "start_fraction: 0.5"))
    mixed = starts(*run, phases("start_iteration: 0", f"start_step: {iterations // 4 * per_iteration}",
                                "start_fraction: 0.5"))
    assert by_iteration == by_step == by_fraction == mixed == [0, iterations // 4, iterations // 2]


def test_a_fraction_is_exact_for_its_decimal():
    # 0.28 * 25 * 32 / 32 is 7.000000000000001 in floats, which would start the phase an iteration late.
    assert starts(*TINY, "run.iterations=25", phases("start_fraction: 0", "start_fraction: 0.28")) == [0, 7]


@pytest.mark.parametrize("schedule, message", [
    (phases("start_iteration: 0", "start_iteration: 2, start_step: 64"),
     r"^`schedule.phases\[1\]` in .* gives `start_iteration` and `start_step`: expected exactly one of"),
    ("schedule.phases=[{start_iteration: 0}, {learn: [all]}]",
     r"^`schedule.phases\[1\]` in .* gives no start: expected exactly one of `start_iteration`, `start_step`"),
    (phases("start_iteration: 0", "start_step: -32"), r"^`schedule.phases\[1\].start_step` in .* must be >= 0, got -32"),
    (phases("start_iteration: 0", "start_iteration: -1"), r"^`schedule.phases\[1\].start_iteration` .* >= 0, got -1"),
    (phases("start_iteration: 0", "start_fraction: 1.0"),
     r"^`schedule.phases\[1\].start_fraction` in .* must be in \[0, 1\) .*, got 1.0"),
    (phases("start_iteration: 0", "start_fraction: -0.1"), r"^`schedule.phases\[1\].start_fraction` .*, got -0.1"),
    (phases("start_step: 1"), r"^`schedule.phases\[0\].start_step` in .* must be 0, got 1: the schedule must start"),
    # 40 and 50 env steps are both first reached at iteration 2 (64 steps): not increasing once resolved.
    (phases("start_iteration: 0", "start_step: 40", "start_step: 50"),
     r"^`schedule.phases\[2\].start_step` in .* \(50\) resolves to iteration 2 \(env step 64\), not after phase 1's"),
    (phases("start_fraction: 0", "start_fraction: 0.5", "start_iteration: 3"),
     r"^`schedule.phases\[2\].start_iteration` in .* \(3\) resolves to iteration 3 .* not after phase 1's iteration 4"),
    (phases("start_iteration: 0", "start_step: 1.5"), r"^`schedule.phases\[1\].start_step` expects int \| null, got 1.5"),
])
def test_a_bad_phase_is_a_one_line_error_naming_it(schedule, message):
    with pytest.raises(UserError, match=message) as error:
        load_config(None, TINY + ["run.iterations=8", schedule])
    assert "\n" not in str(error.value)


def test_a_bad_phase_stops_train_before_it_starts(tmp_path, capsys):
    code = main(["train", "--run-dir", str(tmp_path / "run"), "--set", "run.progress=false",
                 "--set", phases("start_iteration: 0", "start_fraction: 0.5, start_step: 10")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "`schedule.phases[1]` in the default config" in err and "gives `start_step` and `start_fraction`" in err
    assert not (tmp_path / "run" / "checkpoints").exists()


def test_schedule_ablation_file_validates_with_the_reports_reward():
    from decentral.ablation.spec import load_ablation

    spec = load_ablation(REPO / "configs" / "ablation_schedule.yaml")  # builds every variant's controller once
    assert {"all_at_once", "hips_first", "knees_first", "speed_hips_imitate_knees"} <= set(spec.variants)
    assert spec.budget >= 1_000_000 and spec.seeds >= 3
    for variant in spec.variants:
        config = spec.config(variant, 0)
        assert (config.reward.native, config.reward.goal, config.reward.imitation) == (0.0, 0.2, 0.8)
    hips_first = RewardSchedule.for_config(spec.config("hips_first", 0))
    iterations = spec.iterations(spec.config("hips_first", 0))
    quarter = -(-iterations // 4)  # the first iteration at or after a quarter of the budget
    assert hips_first.starts == [0, quarter]
    assert hips_first.learning(0).tolist() == [True, False, True, False]  # knees hold the reference's action
    assert hips_first.learning(1).all()
    knees_first = RewardSchedule.for_config(spec.config("knees_first", 0))
    assert knees_first.starts == [0, quarter] and knees_first.learning(0).tolist() == [False, True, False, True]
    assert RewardSchedule.for_config(spec.config("all_at_once", 0)).starts == [0]
    speed = RewardSchedule.for_config(spec.config("speed_hips_imitate_knees", 0))
    first = speed.reward_weights(0)
    assert first["hip_0"].goal > 0 and first["hip_0"].imitation == 0  # hips: speed only
    assert first["knee_1"].imitation > 0 and first["knee_1"].goal == 0  # knees: imitation only
    assert speed.learning(0).all()
    later = speed.reward_weights(len(speed.starts) - 1)
    assert all((w.native, w.goal, w.imitation) == (0.0, 0.2, 0.8) for w in later.values())


def test_ablation_variants_selects_those_variants_in_the_order_given():
    from decentral.ablation.spec import load_ablation
    from decentral.errors import UserError

    path = REPO / "configs" / "ablation_schedule.yaml"
    spec = load_ablation(path, variants=["knees_first", "all_at_once"], seeds=1)
    assert list(spec.variants) == ["knees_first", "all_at_once"] and spec.seeds == 1
    with pytest.raises(UserError, match="unknown variant.*hips_last"):
        load_ablation(path, variants=["hips_last"])
