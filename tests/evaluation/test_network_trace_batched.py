"""`decentral inspect`'s network trace runs on the batched evaluation (`run_episodes`) and records the same
episodes, node states included, as the one-at-a-time PettingZoo loop it replaced (that loop is kept here, as it
was, as the reference), with and without silenced nodes."""

from __future__ import annotations

import numpy as np
import pytest

from decentral.assembly.parts import load_reference, walker_options
from decentral.assembly.policy import load_trained_policy
from decentral.evaluation.network_trace import record_episode, record_episodes, silenced, union_of
from decentral.pretrained import pretrained_run_dir
from envs.joint_walker import AGENTS, parallel_env
from envs.joint_walker.spec import JOINT_ANGLE, JOINT_SPEED, LEG_CONTACT

SEEDS = [12345, 12346]


def _old_loop(policy, seed, silence=None):
    """The network trace's own episode loop before issue 49 (decentral/evaluation/network_trace.py)."""
    union = union_of(policy)
    zeroed = np.concatenate([np.asarray(v, dtype=np.int64) + union.node_offsets[k]
                             for k, v in (silence or {}).items()] + [np.zeros(0, dtype=np.int64)])
    env = parallel_env(**walker_options(policy.config).as_kwargs(), reference=load_reference(policy.config))
    hidden, actions, raw, total = [], [], [], 0.0
    with silenced(union, silence or {}):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        state = env.state()
        try:
            while env.agents:
                reference = np.concatenate([env.reference_actions()[a] for a in AGENTS])
                action = policy.act(obs, state, reference)
                h = policy.actor.hidden_state
                if zeroed.size:
                    h[..., zeroed] = 0.0
                hidden.append(h.reshape(-1).numpy().copy())
                obs, _, _, _, infos = env.step({agent: action[i: i + 1] for i, agent in enumerate(AGENTS)})
                state = env.state()
                raw.append(env.observation)
                actions.append(action)
                total += infos[AGENTS[0]]["reward_native"]
        finally:
            env.close()
    raw = np.array(raw)
    return np.array(hidden), np.array(actions), raw[:, JOINT_ANGLE], raw[:, list(LEG_CONTACT)], total, raw[:, JOINT_SPEED]


@pytest.mark.parametrize("silence", [None, {0: [0, 1, 2], 2: [3]}])
def test_the_batched_trace_records_what_the_old_loop_recorded(silence):
    policy = load_trained_policy(pretrained_run_dir("default"))
    policy.config.env.max_cycles = 300  # long enough to walk and to diverge, were the paths different
    traces = record_episodes(policy, SEEDS, silence)
    for seed, trace in zip(SEEDS, traces):
        hidden, actions, angles, contacts, total, speeds = _old_loop(policy, seed, silence)
        assert trace.length == len(actions) and trace.hidden.shape == hidden.shape
        assert trace.native_return == pytest.approx(total, rel=1e-9, abs=1e-9)
        for got, want in ((trace.hidden, hidden), (trace.actions, actions), (trace.joint_angles, angles),
                          (trace.contacts, contacts), (trace.joint_speeds, speeds)):
            np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    one = record_episode(policy, SEEDS[1], silence)
    np.testing.assert_array_equal(one.hidden, traces[1].hidden)  # alone or beside another: the same episode
