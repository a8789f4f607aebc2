"""Legs blind to each other (`env.neighbourhood_k: 0`, configs/local.yaml): no agent observes the other leg, the
critic keeps the whole state, and every controller, variant and lesion works on it (issue 35)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from decentral.ablation.spec import load_ablation
from decentral.config import load_config
from decentral.evaluation.lesions import lesion_names, lesioned
from decentral.assembly.policy import TrainedPolicy
from decentral.evaluation.rollout import run_episodes
from decentral.assembly.schedule import RewardSchedule
from decentral.assembly.parts import assemble, controller_spec_for, walker_options
from envs.joint_walker.spec import HULL, JointWalkerSpec

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
LEG = {0: {4, 5, 6, 7, 8}, 1: {9, 10, 11, 12, 13}}  # each leg's joint angles, speeds and ground contact


def test_at_k0_each_agent_sees_its_own_leg_and_the_hull_only():
    spec = JointWalkerSpec(neighbourhood_k=0)
    for agent, indices in spec.obs_indices.items():
        leg = int(agent[-1])
        seen = set(int(i) for i in indices)
        assert not seen & LEG[1 - leg], (agent, seen)  # nothing of the other leg
        assert seen <= LEG[leg] | set(int(i) for i in np.atleast_1d(HULL)), (agent, seen)
    assert spec.state_dim == 24  # the critic (training only) keeps the whole observation
    k1 = JointWalkerSpec(neighbourhood_k=1)
    assert set(int(i) for i in k1.obs_indices["hip_0"]) & LEG[1]  # at the old default a hip sees the other hip


def test_the_local_config_and_its_ablation_build_every_variant():
    config = load_config(CONFIGS / "local.yaml")
    assert config.env.neighbourhood_k == 0 and walker_options(config).spec().obs_dim("hip_0") == 7
    spec = load_ablation(CONFIGS / "ablation_local.yaml")
    assert set(spec.variants) == {"full", "no_coordination", "rewired", "mlp_per_joint", "full_k1"}
    for variant in spec.variants:
        config = spec.config(variant, 0)
        assert config.env.neighbourhood_k == (1 if variant == "full_k1" else 0)
        assert config.run.iterations == 733  # 1.5M env steps


@pytest.mark.parametrize("sets", [[], ["brain.coordination=none"], ["brain.coordination=rewired"],
                                  ["brain.controller=mlp_per_joint"], ["brain.controller=mlp"]],
                         ids=["full", "no_coordination", "rewired", "mlp_per_joint", "mlp"])
def test_every_controller_acts_and_every_lesion_applies_at_k0(sets):
    torch.manual_seed(0)
    # The MLP baseline sees the whole walker observation: it refuses a neighbourhood (k = 0) it would ignore.
    overrides = ["env.neighbourhood_k=1"] if sets == ["brain.controller=mlp"] else []
    config = load_config(CONFIGS / "local.yaml", sets + overrides + ["env.max_cycles=40"])
    spec = controller_spec_for(config)
    actor = assemble(config, spec).build_actor()
    policy = TrainedPolicy(config=config, actor=actor, multi_agent=spec is not None,
                           learning=RewardSchedule.for_config(config).learning(1), iteration=0, checkpoint=None)
    names = lesion_names(policy)
    if sets == []:
        assert {"coordination_silenced", "coordination_deafened", "legs_swapped"} <= set(names)
    for name in ["intact", *names]:
        with lesioned(policy, name):
            episodes = run_episodes(policy, [7_000_000, 7_000_001])
        assert all(e.length > 0 and np.isfinite(e.native_return) for e in episodes)


def test_the_real_wiring_ablation_builds_every_variant_legs_blind(shared_dir, monkeypatch):
    # configs/real_excerpt.yaml reads the excerpt relative to the working directory (the repository root).
    monkeypatch.chdir(CONFIGS.parent)
    spec = load_ablation(CONFIGS / "ablation_local_real.yaml")
    assert set(spec.variants) == {"full", "no_coordination", "rewired"} and spec.seeds >= 5
    for variant in spec.variants:
        config = spec.config(variant, 0)
        assert config.env.neighbourhood_k == 0 and config.run.iterations == 733
        assert str(config.connectome.source).endswith("manc_t1l_standard_leg")
        actor = assemble(config, controller_spec_for(config)).build_actor()
        assert sum(p.numel() for p in actor.parameters()) > 0
