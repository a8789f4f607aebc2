"""One conformance test per registry, run over every registered entry (as PettingZoo's `api_test` is run over
every environment): a new controller, coordination variant, init scheme, lesion, reward term, connectome source
or table layout passes the same checks as the ones before it, or the suite names it (issue 38, item 3)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from decentral.config import load_config
from decentral.config.schema import RewardConfig
from decentral.connectome.sources import CONNECTOME_SOURCES, ConnectomeRequest
from decentral.connectome.tables import TABLE_LAYOUTS, discover
from decentral.errors import UserError
from decentral.evaluation.lesions import INTACT, LESIONS, lesioned
from decentral.assembly.policy import TrainedPolicy
from decentral.evaluation.rollout import run_episodes
from decentral.registries import registered_names
from decentral.assembly.schedule import RewardSchedule
from decentral.assembly.parts import assemble, controller_spec_for
from envs.joint_walker import AGENTS, JointWalkerVecEnv, parallel_env
from envs.joint_walker.rewards import RewardWeights, WeightTable

SEEDS = [7_000_000, 7_000_001]


def _policy(sets: list[str]) -> TrainedPolicy:
    torch.manual_seed(0)
    config = load_config(None, sets + ["env.max_cycles=40"])
    spec = controller_spec_for(config)
    actor = assemble(config, spec).build_actor()
    return TrainedPolicy(config=config, actor=actor, multi_agent=spec is not None,
                         learning=RewardSchedule.for_config(config).learning(1), iteration=0, checkpoint=None)


def _acts(policy: TrainedPolicy) -> None:
    """Deterministic, finite, in range, the same twice, and the actor's weights survive a state-dict round trip."""
    episodes = run_episodes(policy, SEEDS)
    again = run_episodes(policy, SEEDS)
    for a, b in zip(episodes, again):
        assert a.length > 0 and np.isfinite(a.native_return)
        assert np.all(np.abs(a.actions) <= 1.0) and np.isfinite(a.actions).all()
        np.testing.assert_array_equal(a.actions, b.actions)
    clone = assemble(policy.config).build_actor()
    clone.load_state_dict(policy.actor.state_dict())


@pytest.mark.parametrize("controller", registered_names("brain.controller"))
def test_every_controller(controller):
    _acts(_policy([f"brain.controller={controller}"]))


@pytest.mark.parametrize("variant", registered_names("brain.coordination"))
def test_every_coordination_variant(variant):
    _acts(_policy([f"brain.coordination={variant}"]))


@pytest.mark.parametrize("scheme", registered_names("brain.init"))
def test_every_init_scheme(scheme):
    policy = _policy([f"brain.init={scheme}"])
    assert all(torch.isfinite(p).all() for p in policy.actor.parameters())
    _acts(policy)


@pytest.mark.parametrize("name", [*registered_names("brain.activation"), *registered_names("brain.hidden_init"),
                                  *registered_names("brain.coloring")])
def test_every_named_brain_option(name):
    key = next(k for k in ("brain.activation", "brain.hidden_init", "brain.coloring") if name in registered_names(k))
    _acts(_policy([f"{key}={name}"]))


@pytest.mark.parametrize("lesion", list(LESIONS))
def test_every_lesion_changes_the_default_controller_and_restores_it(lesion):
    policy = _policy([])
    before = {k: v.clone() for k, v in policy.actor.state_dict().items()}
    intact = run_episodes(policy, SEEDS)
    with lesioned(policy, lesion):
        changed = run_episodes(policy, SEEDS)
    assert any(not np.array_equal(a.actions, b.actions) for a, b in zip(intact, changed)), lesion
    after = policy.actor.state_dict()
    assert all(torch.equal(before[k], after[k]) for k in before)  # nothing left lesioned
    assert "act" not in vars(policy)  # the patched act is gone
    single = _policy(["brain.controller=mlp"])  # a lesion that needs what a controller lacks is a UserError
    try:
        with lesioned(single, lesion):
            pass
    except UserError as error:
        assert lesion in str(error)
    assert INTACT not in LESIONS


REWARD_TERMS = [f.name for f in dataclasses.fields(RewardConfig) if f.name not in ("pose", "velocity")]


@pytest.mark.parametrize("term", REWARD_TERMS)
def test_every_reward_term_is_declared_everywhere_and_both_env_paths_agree(term):
    with pytest.raises(UserError, match=f"reward.{term}"):  # validated: a weight that is not a number is refused
        load_config(None, [f"reward.{term}=.nan"])
    assert term in {f.name for f in dataclasses.fields(RewardWeights)}  # a weight
    weights = RewardWeights(native=0.0, **{term: 1.0}) if term != "native" else RewardWeights()
    # in the weight table (the imitation weight folds into the pose and velocity terms there)
    table = WeightTable({a: weights for a in AGENTS})
    assert term in ("native", "imitation") or (table.gait[term] if term in table.gait else getattr(table, term)).any()
    assert term != "imitation" or table.pose.any()
    actions = np.random.default_rng(1).uniform(-1, 1, (60, 4)).astype(np.float32)
    vec = JointWalkerVecEnv(1, seed=4, max_cycles=60, reward_weights=weights, reference="alternating")
    env = parallel_env(max_cycles=60, reward_weights=weights, reference="alternating")
    vec.reset()
    env.reset(seed=4)
    paid = []
    for action in actions:
        _, _, rewards, terminated, truncated, _ = vec.step(action[None])
        _, rew, *_ = env.step({a: action[i:i + 1] for i, a in enumerate(AGENTS)})
        np.testing.assert_allclose(rewards[0], [rew[a] for a in AGENTS], rtol=1e-5, atol=1e-5)
        paid.append(rewards[0])
        if terminated[0] or truncated[0]:
            break
    assert np.isfinite(paid).all()
    vec.close()
    env.close()


@pytest.mark.parametrize("name", list(CONNECTOME_SOURCES))
def test_every_connectome_source_loads_a_checked_connectome(name, tmp_path):
    from decentral.connectome.synthetic import write_synthetic_connectome

    source = CONNECTOME_SOURCES[name]
    value = name
    if source.claims is not None:  # a source of paths: give it the synthetic tables as files
        value = str(write_synthetic_connectome(tmp_path / "export"))
        assert source.claims(value)
    connectome = source.load(ConnectomeRequest(source=value))
    assert len(connectome.neurons) > 0 and len(connectome.edges) > 0
    assert (connectome.edges["weight"] >= 5).all()  # the threshold, the loader's one change
    assert set(connectome.edges["bodyId_pre"]) <= set(connectome.neurons.index)


@pytest.mark.parametrize("layout", list(TABLE_LAYOUTS))
def test_every_table_layout_is_recognised_by_its_file_names(layout, tmp_path):
    spec = TABLE_LAYOUTS[layout]
    folder = tmp_path / "export"
    folder.mkdir()
    for role in ("neurons", "edges"):
        stem = (spec.names.get(role) or ())[:1] or tuple(f"{p}_x" for p in spec.prefixes.get(role, ())[:1])
        assert stem, (layout, role)
        (folder / f"{stem[0]}.csv").write_text("bodyId\n1\n")
    if spec.properties_suffix:
        (tmp_path / f"manc-{spec.properties_suffix}.csv").write_text("bodyId\n1\n")
    assert discover(folder).layout == layout


def test_a_lesion_registered_as_docs_extending_shows():
    import contextlib

    from decentral.evaluation.lesions import register_lesion

    @register_lesion("knees_halved")
    @contextlib.contextmanager
    def knees_halved(policy):
        original = policy.act

        def act(obs, state, reference_actions):
            actions = original(obs, state, reference_actions)
            actions[..., [1, 3]] *= 0.5
            return actions

        policy.act = act
        try:
            yield
        finally:
            del policy.act

    try:
        policy = _policy([])
        intact = run_episodes(policy, SEEDS)
        with lesioned(policy, "knees_halved"):
            halved = run_episodes(policy, SEEDS)
        np.testing.assert_allclose(halved[0].actions[0, [1, 3]], 0.5 * intact[0].actions[0, [1, 3]], atol=1e-12)
        test_every_lesion_changes_the_default_controller_and_restores_it("knees_halved")
    finally:
        LESIONS.pop("knees_halved", None)
