"""Controller specs are typed, round-trip through the plain dict a checkpoint stores, and read old checkpoints."""

from __future__ import annotations

import pytest

from decentral.config import load_config
from decentral.controller.spec import (
    BrainRNNControllerSpec,
    JointMLPControllerSpec,
    controller_spec_from_dict,
)
from decentral.assembly.parts import controller_spec_for


@pytest.mark.parametrize("controller, cls", [("decentral", BrainRNNControllerSpec),
                                             ("mlp_per_joint", JointMLPControllerSpec)])
def test_each_controller_kind_has_its_spec_and_round_trips(controller, cls):
    spec = controller_spec_for(load_config(None, [f"brain.controller={controller}"]))
    assert isinstance(spec, cls)
    data = spec.to_dict()
    assert data["kind"] == controller
    assert controller_spec_from_dict(data) == spec
    assert spec["agents"] == spec.agents  # read access by key, as for the stored dict


def test_checkpoints_from_before_the_typed_specs_still_load():
    spec = controller_spec_for(load_config(None))
    legacy = {key: value for key, value in spec.to_dict().items() if key != "kind"}
    assert controller_spec_from_dict(legacy) == spec
    mlp = controller_spec_for(load_config(None, ["brain.controller=mlp_per_joint"]))
    legacy_mlp = {"actor_class": mlp.actor_class, **{k: v for k, v in mlp.to_dict().items() if k != "kind"}}
    assert controller_spec_from_dict(legacy_mlp) == mlp
    with pytest.raises(ValueError, match="unknown controller spec kind"):
        controller_spec_from_dict({"kind": "transformer", "agents": []})


def test_the_mlp_baseline_has_no_spec():
    assert controller_spec_for(load_config(None, ["brain.controller=mlp"])) is None
