"""Test-time lesions (decentral/evaluation/lesions.py) and `decentral robustness` (the suite, its tables, figure)."""

import shutil
import numpy as np
import pandas as pd
import pytest
import torch
from conftest import TINY, one_line_error, run_cli
from tensordict import TensorDict

from decentral.errors import UserError
from decentral.evaluation.lesions import LESIONS, lesion_names, lesioned
from decentral.assembly.policy import load_trained_policy
from decentral.evaluation.robustness import ALL_CASES, INTACT, lesion_table, summary_table
from decentral.evaluation.robustness_suite import SUITE, TRAINING_RANGES
from envs.joint_walker import AGENTS, parallel_env


@pytest.fixture(scope="module")
def mlp_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("mlp") / "run"
    result = run_cli("train", "--config", "configs/mlp_baseline.yaml", "--run-dir", run_dir, *TINY,
                     "--set", "run.iterations=1")
    assert result.returncode == 0, result.stderr
    return run_dir


def _observation(policy, seed=0):
    env = parallel_env()
    obs, _ = env.reset(seed=seed)
    return obs, env.state()


def _coordination_nodes(policy):
    union = policy.actor.union
    coordination = [k for k in range(len(union.nets)) if k not in policy.actor.agent_net]
    assert coordination, "the default controller has a coordination network"
    return [i for k in coordination for i in range(union.node_offsets[k], union.node_offsets[k + 1])]


def test_silencing_coordination_makes_the_joint_networks_inputs_from_it_exactly_zero(tiny_run):
    policy = load_trained_policy(tiny_run)
    union, actor = policy.actor.union, policy.actor
    obs, state = _observation(policy)
    # A loaded policy acts in float64 (decentral.assembly.policy: batch-size invariant episodes).
    groups = TensorDict({a: torch.as_tensor(obs[a], dtype=torch.float64).reshape(1, -1) for a in AGENTS},
                        batch_size=[1])
    nodes = _coordination_nodes(policy)
    torch.manual_seed(0)
    hidden = torch.randn(1, union.hidden_size, dtype=torch.float64) * 0.5
    other = hidden.clone()
    other[:, nodes] = torch.randn(1, len(nodes), dtype=torch.float64)  # a different coordination state, same joint states
    joint_nodes = [i for i in range(union.hidden_size) if i not in set(nodes)]

    def tick(h):
        with torch.no_grad():
            actions, new = actor.tick(groups, h)
        return actions, new[:, joint_nodes]

    assert not torch.equal(tick(hidden)[0], tick(other)[0])  # intact: the coordination state reaches the joints
    with lesioned(policy, "coordination_silenced"):
        silenced_a, silenced_h = tick(hidden)
        other_a, other_h = tick(other)
        assert torch.equal(silenced_a, other_a) and torch.equal(silenced_h, other_h)
    with lesioned(policy, "coordination_deafened"):  # the joints still hear it; it no longer hears them
        assert not torch.equal(tick(hidden)[0], tick(other)[0])


def test_the_unlesioned_path_is_unchanged_and_every_lesion_restores_the_weights(tiny_run):
    policy = load_trained_policy(tiny_run)
    obs, state = _observation(policy)
    reference = np.zeros(4)
    before = {k: v.clone() for k, v in policy.actor.state_dict().items()}
    policy.reset()
    intact = policy.act(obs, state, reference)
    assert lesion_names(policy) == list(LESIONS)  # the default controller has every pathway
    for name in LESIONS:
        with lesioned(policy, name):
            policy.reset()
            lesioned_action = policy.act(obs, state, reference)
        if name.endswith("_silenced") and name.split("_silenced")[0] in AGENTS:
            assert lesioned_action[AGENTS.index(name.split("_silenced")[0])] == 0.0
    after = policy.actor.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)
    with lesioned(policy, INTACT):
        policy.reset()
        assert np.array_equal(policy.act(obs, state, reference), intact)
    policy.reset()
    assert np.array_equal(policy.act(obs, state, reference), intact)


def test_legs_swapped_drives_each_leg_with_the_other_legs_networks(tiny_run):
    policy = load_trained_policy(tiny_run)
    obs, state = _observation(policy)
    mirror = [2, 3, 0, 1]
    swapped_obs = {AGENTS[i]: obs[AGENTS[mirror[i]]] for i in range(4)}
    policy.reset()
    expected = policy.act(swapped_obs, state, np.zeros(4))[mirror]
    with lesioned(policy, "legs_swapped"):
        policy.reset()
        assert np.array_equal(policy.act(obs, state, np.zeros(4)), expected)


def test_a_lesion_of_a_controller_without_that_pathway_is_a_one_line_error(mlp_run, tmp_path):
    policy = load_trained_policy(mlp_run)
    assert lesion_names(policy) == []
    with pytest.raises(UserError, match="coordination_silenced.*needs a BrainRNN controller"):
        with lesioned(policy, "coordination_silenced"):
            pass
    result = run_cli("robustness", mlp_run, "--lesions", "coordination_silenced", "--episodes", "1",
                     "--cases", "native", "--out", tmp_path / "out")
    assert "needs a BrainRNN controller" in one_line_error(result)
    assert "unknown lesion" in str(pytest.raises(UserError, lesioned, policy, "cerebellum_silenced").value)


def test_robustness_writes_its_tables_and_figure_and_reuses_finished_runs(tiny_run, mlp_run, tmp_path):
    out = tmp_path / "robustness"
    args = ["robustness", tiny_run, mlp_run, "--episodes", "2", "--cases", "native,iid,weak_knee@0.5,push@30",
            "--lesion-cases", "native", "--out", out]
    result = run_cli(*args)
    assert result.returncode == 0, result.stderr
    for name in ("robustness.csv", "robustness.md", "robustness_summary.csv", "lesions.csv", "lesions.md",
                 "robustness.png"):
        assert (out / name).stat().st_size > 0, name
    table = pd.read_csv(out / "robustness.csv")
    decentral = table[table.run == str(tiny_run)]
    assert len(decentral) == (4 + len(LESIONS)) * 2  # 4 cases intact + every lesion on `native`, 2 episodes each
    assert len(table[table.run == str(mlp_run)]) == 4 * 2  # no lesion applies to the MLP baseline
    # Every run met the same episodes: the same terrain seeds and bodies per case and episode.
    bodies = table.groupby(["case", "episode"])["body"].nunique()
    assert (bodies == 1).all()
    assert "[1/2]" in result.stdout and "[2/2]" in result.stdout
    lesions = pd.read_csv(out / "lesions.csv")
    assert set(lesions.lesion) == set(LESIONS) and (lesions.runs == 1).all()
    again = run_cli(*args)
    assert again.returncode == 0 and again.stdout.count("reused") == 2
    assert pd.read_csv(out / "robustness.csv").equals(table)
    # The cache is keyed by the policy, not the file: a copy of the run folder (new path, new times) reuses it,
    # its rows naming the folder as asked; a different policy does not.
    copy = tmp_path / "copied" / "seed_0"
    shutil.copytree(tiny_run, copy)
    moved = run_cli(*[copy if a == tiny_run else a for a in args])
    assert moved.returncode == 0 and moved.stdout.count("reused") == 2
    assert set(pd.read_csv(out / "robustness.csv").run) == {str(copy), str(mlp_run)}
    changed = tmp_path / "changed" / "seed_0"
    shutil.copytree(tiny_run, changed)
    best = changed / "checkpoints" / "best.pt"
    payload = torch.load(best, weights_only=False)
    weights = payload["algorithm"]["actor_state_dict"]
    name = next(iter(weights))
    weights[name] = weights[name] + 1e-3
    torch.save(payload, best)
    other = run_cli("robustness", f"edited={changed}", *args[3:])
    assert other.returncode == 0 and other.stdout.count("reused") == 0
    assert set(pd.read_csv(out / "robustness.csv").label) == {"edited"}  # LABEL=RUN names the run's row


@pytest.mark.parametrize("args, named", [
    (["--cases", "native,moon_gravity"], "moon_gravity"),
    (["--lesion-cases", "nowhere"], "nowhere"),
    (["--lesions", "amygdala"], "amygdala"),
    (["--episodes", "0"], "--episodes"),
])
def test_bad_suite_and_lesion_names_are_one_line_errors(tiny_run, tmp_path, args, named):
    result = run_cli("robustness", tiny_run, *args, "--out", tmp_path / "out")
    assert named in one_line_error(result)
    assert not (tmp_path / "out").exists()


def test_a_bad_run_label_is_a_one_line_error(tiny_run, tmp_path):
    result = run_cli("robustness", f"two words={tiny_run}", "--out", tmp_path / "out")
    assert "run label 'two words'" in one_line_error(result)


def test_a_missing_run_folder_is_a_one_line_error(tmp_path):
    result = run_cli("robustness", tmp_path / "no_such_run", "--out", tmp_path / "out")
    assert "no_such_run" in one_line_error(result)
    assert "give at least one RUN" in one_line_error(run_cli("robustness", "--out", tmp_path / "out"))


def test_the_suite_is_fixed_iid_bodies_lie_inside_the_training_ranges_and_ood_ones_outside():
    for case in SUITE.values():
        assert case.body(3) == case.body(3)  # seeded by the case and the episode: the same for every run
    lo, hi = TRAINING_RANGES.length[0]
    iid = [SUITE["iid"].body(i) for i in range(20)]
    ood = [SUITE["ood"].body(i) for i in range(20)]
    assert all(lo <= v <= hi for b in iid for v in b.length + b.width)
    assert all(not lo <= v <= hi for b in ood for v in b.length + b.width)
    assert all(0.6 <= v <= 1.4 for b in ood for v in b.length)
    assert len({b.length for b in iid}) == 20
    assert SUITE["weak_knee@0.5"].body(0).strength == (1.0, 0.5, 1.0, 1.0)
    assert SUITE["short_leg@0.8"].body(0).length == (0.8, 0.8, 1.0, 1.0)


def test_the_lesion_table_pairs_episodes_within_runs():
    rows = []
    rng = np.random.default_rng(0)
    for run in range(4):
        for episode in range(3):
            base = 200 + 40 * run + rng.normal()  # runs differ a lot; the lesion costs 10 in every episode
            rows += [{"label": "full", "run": f"r{run}", "case": "native", "episode": episode, "lesion": INTACT,
                      "return": base, "fell": False},
                     {"label": "full", "run": f"r{run}", "case": "native", "episode": episode,
                      "lesion": "coordination_silenced", "return": base - 10.0 - 0.2 * run, "fell": False}]
    result = lesion_table(pd.DataFrame(rows)).iloc[0]
    assert result.mean_difference == pytest.approx(-10.3)  # the mean of -10, -10.2, -10.4, -10.6
    assert result.runs == 4 and -10.9 < result.ci_low < -10.3 < result.ci_high < -9.7
    assert result.wilcoxon_p == pytest.approx(0.125)  # 4 runs all negative: the smallest two-sided p of n = 4


def test_the_summary_row_over_the_whole_suite_weighs_every_case_alike():
    rows = []
    for run, level in (("r0", 100.0), ("r1", 140.0)):
        for case, episodes, offset in (("native", 3, 0.0), ("iid", 1, -60.0)):  # cases of unequal episode counts
            rows += [{"label": "full", "run": run, "case": case, "episode": e, "lesion": INTACT,
                      "return": level + offset + e, "fell": case == "iid", "gait.alternating": 0.0}
                     for e in range(episodes)]
    summary = summary_table(pd.DataFrame(rows)).set_index("case")
    assert list(summary.index) == ["native", "iid", ALL_CASES]
    whole = summary.loc[ALL_CASES]
    # run means over cases: r0 (101 + 40) / 2 = 70.5, r1 (141 + 80) / 2 = 110.5 (not the mean over episodes)
    assert whole.mean_return == pytest.approx(90.5) and whole.runs == 2
    assert whole.ci_low < 90.5 < whole.ci_high and (whole.falls, whole.episodes) == (2, 8)
