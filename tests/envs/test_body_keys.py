"""Issue 49: `Body`, `BodyRanges` and `parallel_env(body={...})` take the config's key names (`env.body.*`), a
missing key defaults, an unknown one is a one-line error naming the known ones; the body scales are bounded where
they are parsed (the env's own checks and the config's validation, the same bounds), inside what Box2D simulates."""

from __future__ import annotations

import numpy as np
import pytest

from decentral.config import load_config
from decentral.errors import UserError
from envs.declarations import BODY_PARAMETERS
from envs.joint_walker import AGENTS, parallel_env
from envs.joint_walker.body import SCALE_BOUNDS, Body, BodyRanges, make_walker


def test_body_takes_the_config_key_names():
    assert Body(strength_scale=0.8, hull_mass_scale=1.2) == Body(strength=(0.8,) * 4, hull_mass=1.2)
    assert Body(length_scale=(0.9, 1.0, 1.1, 1.2)).length == (0.9, 1.0, 1.1, 1.2)
    assert BodyRanges(strength_scale=(0.8, 1.2)) == BodyRanges(strength=(0.8, 1.2))
    assert BodyRanges(strength_scale=(0.8, 1.2)).strength == ((0.8, 1.2),) * 4


def test_a_partial_config_style_mapping_draws_what_it_names_and_defaults_the_rest():
    env = parallel_env(body={"strength_scale": [0.8, 1.2]})
    assert env.body_ranges.strength == ((0.8, 1.2),) * 4
    assert env.body_ranges.friction == (1.0, 1.0) and env.body_ranges.obs_noise == 0.0
    drawn = [env.reset(seed=seed)[1]["hip_0"]["body"] for seed in range(5)]
    strengths = [body[f"strength.{agent}"] for body in drawn for agent in AGENTS]
    assert all(0.8 <= s <= 1.2 for s in strengths) and len(set(strengths)) == len(strengths)
    assert all(body["friction"] == 1.0 and body["length.upper_0"] == 1.0 for body in drawn)
    # A push range without `push_step` takes the config's default window, as `env.body.push_impulse` alone does.
    assert BodyRanges.from_mapping({"push_impulse": [-5, 5]}).push_step == (100, 400)
    assert BodyRanges.from_mapping({}).is_native
    env.close()


@pytest.mark.parametrize("make", [lambda: Body(strenght_scale=0.8), lambda: BodyRanges(lenght_scale=(1, 1)),
                                  lambda: parallel_env(body={"strength_scale": [0.8, 1.2], "mass": [1, 2]})])
def test_an_unknown_body_key_is_one_line_naming_it_and_the_known_ones(make):
    with pytest.raises(ValueError) as error:
        make()
    message = str(error.value)
    assert "unknown body" in message and "\n" not in message
    assert all(p.config_key in message for p in BODY_PARAMETERS)


def test_one_parameter_under_both_names_is_refused():
    with pytest.raises(ValueError, match="given twice"):
        Body(strength=(1.0,) * 4, strength_scale=0.8)


@pytest.mark.parametrize("make", [lambda: Body(hull_mass_scale=1e-30), lambda: Body(friction=1e20),
                                  lambda: parallel_env(body={"hull_mass_scale": [1e-30, 1.0]})])
def test_a_scale_box2d_cannot_simulate_is_refused_with_the_valid_range(make):
    with pytest.raises(ValueError, match=r"expected a scale in \[") as error:
        make()
    assert "\n" not in str(error.value)


def test_the_config_refuses_the_same_scales_in_one_line():
    with pytest.raises(UserError) as error:
        load_config(None, ["env.body.hull_mass_scale=[1e-30, 1]"])
    assert str(error.value).count("\n") == 0
    assert "env.body.hull_mass_scale" in str(error.value) and "[0.001, 1000]" in str(error.value)


@pytest.mark.parametrize("name", sorted(SCALE_BOUNDS))
def test_the_config_and_the_body_bound_each_scale_alike(name):
    key = next(p.config_key for p in BODY_PARAMETERS if p.name == name)
    lo, hi = SCALE_BOUNDS[name]
    for value, valid in ((lo, True), (hi, True), (lo - max(lo, 1e-3) / 2, False), (hi * 1.5, False)):
        try:
            Body(**{key: value})
            body_ok = True
        except ValueError:
            body_ok = False
        try:
            load_config(None, [f"env.body.{key}=[{value!r}, {value!r}]"])
            config_ok = True
        except UserError:
            config_ok = False
        assert body_ok == config_ok == valid, (key, value)


@pytest.mark.parametrize("corner", ["lo", "hi"])
def test_a_body_at_the_bounds_steps(corner):
    values = {name: bounds[0 if corner == "lo" else 1] for name, bounds in SCALE_BOUNDS.items()}
    if corner == "lo":
        values["strength"] = SCALE_BOUNDS["strength"][1]  # the strongest motors on the lightest, smallest body
    walker = make_walker(BodyRanges.fixed(Body(**values)))
    rng = np.random.default_rng(0)
    walker.reset(seed=0)
    for _ in range(200):
        obs, reward, terminated, _, _ = walker.step(rng.uniform(-1, 1, 4).astype(np.float32))
        assert np.isfinite(obs).all()
        if terminated:
            break
    walker.close()


def test_a_push_without_its_step_is_refused():
    with pytest.raises(ValueError, match="needs its push_step"):
        Body(push_impulse=10.0)
    with pytest.raises(ValueError, match="needs its push_step range"):
        BodyRanges(push_impulse=(-5.0, 5.0))
    with pytest.raises(ValueError, match="both ends >= 0"):
        BodyRanges(push_impulse=(-5.0, 5.0), push_step=(-1, 5))
    assert Body(push_impulse=10.0, push_step=0).push_step == 0 and BodyRanges(push_step=(10, 20)).is_native
