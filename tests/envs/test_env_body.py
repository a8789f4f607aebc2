"""Body perturbations (envs/joint_walker/body.py): sizes, motors, pushes, noise and delay do what they say, the
same seed gives the same bodies in both env paths, and off means the native walker, bit for bit."""

import numpy as np
import pytest
from gymnasium.envs.box2d.bipedal_walker import BipedalWalker

from decentral.config import load_config
from decentral.errors import UserError
from decentral.assembly.parts import make_vec_env, walker_options
from envs.joint_walker import AGENTS, JointWalkerVecEnv, parallel_env
from envs.joint_walker.body import Body, BodyRanges, PerturbedWalker, make_walker
from envs.joint_walker.walker import Walker

RANGES = BodyRanges(length=(0.8, 1.2), width=(0.8, 1.2), strength=(0.5, 1.0), friction=(0.5, 1.5),
                    hull_mass=(0.8, 1.2), push_step=(5, 30), push_impulse=(-5.0, 5.0), obs_noise=0.01)


def _half_extents(body):
    v = np.asarray(body.fixtures[0].shape.vertices)
    return np.abs(v[:, 0]).max(), np.abs(v[:, 1]).max()


def _fixed(body: Body) -> PerturbedWalker:
    return PerturbedWalker(BipedalWalker(), BodyRanges.fixed(body))


def test_a_scaled_leg_segment_has_the_scaled_box2d_fixture_and_stays_jointed():
    native = BipedalWalker()
    native.reset(seed=3)
    scale_length, scale_width = (1.2, 0.8, 1.0, 0.7), (0.8, 1.0, 1.3, 1.0)
    walker = _fixed(Body(length=scale_length, width=scale_width))
    walker.reset(seed=3)
    for k in range(4):
        nw, nh = _half_extents(native.legs[k])
        w, h = _half_extents(walker.legs[k])
        assert w == pytest.approx(nw * scale_width[k], rel=1e-5)
        assert h == pytest.approx(nh * scale_length[k], rel=1e-5)
    assert walker.legs[1].mass == pytest.approx(native.legs[1].mass * 0.8, rel=1e-4)  # density kept: mass ~ area
    for _ in range(50):
        walker.step(np.array([0.5, -0.5, -0.5, 0.5], dtype=np.float32))
    for joint, native_joint in zip(walker.joints, native.joints):  # joints hold, limits are the native ones
        assert np.allclose(joint.anchorA, joint.anchorB, atol=0.05)
        assert (joint.lowerLimit, joint.upperLimit) == (native_joint.lowerLimit, native_joint.upperLimit)
    walker.close()
    native.close()


def test_half_motor_strength_halves_the_applied_torque():
    native, weak = BipedalWalker(), _fixed(Body(strength=(0.5, 1.0, 1.0, 1.0)))
    native.reset(seed=1)
    weak.reset(seed=1)
    action = np.array([1.0, 0.3, -0.4, 0.2], dtype=np.float32)
    native.step(action)
    weak.step(action)
    torque = [j.GetMotorTorque(50.0) for j in native.joints]
    weak_torque = [j.GetMotorTorque(50.0) for j in weak.walker.joints]
    assert weak_torque[0] == pytest.approx(0.5 * torque[0], rel=1e-6)  # the motor is saturated on this step
    assert weak.walker.joints[0].GetMaxMotorTorque() == pytest.approx(0.5 * native.joints[0].GetMaxMotorTorque())
    assert weak_torque[2:] == pytest.approx(torque[2:])


def test_a_push_changes_the_hull_velocity_by_about_impulse_over_mass_at_its_step():
    native, pushed = BipedalWalker(), _fixed(Body(push_step=5, push_impulse=-10.0))
    native.reset(seed=1)
    pushed.reset(seed=1)
    zero = np.zeros(4, dtype=np.float32)
    for step in range(7):
        native.step(zero)
        pushed.step(zero)
        difference = native.hull.linearVelocity.x - pushed.hull.linearVelocity.x
        if step < 5:
            assert difference == 0.0
    assert difference == pytest.approx(10.0 / pushed.hull.mass, rel=0.15)  # joints pass a little to the legs


def test_heavier_hull_lower_friction_noise_and_delay():
    native = BipedalWalker()
    obs_native, _ = native.reset(seed=2)
    body = Body(hull_mass=2.0, friction=0.5, obs_noise=0.05, action_delay=2)
    walker = _fixed(body)
    obs, info = walker.reset(seed=2)
    assert walker.hull.mass == pytest.approx(2.0 * native.hull.mass, rel=1e-5)
    assert info["body"]["hull_mass"] == 2.0 and info["body"]["action_delay"] == 2
    seen = walker.seen
    assert not np.array_equal(seen, obs) and seen[8] == obs[8]  # noise, but contact flags stay 0/1
    again = _fixed(body)
    again.reset(seed=2)
    assert np.array_equal(seen, again.seen)  # the noise is seeded by the reset seed
    # The delay: the first two actions have no effect (zero actions are applied), the third acts.
    plain = _fixed(Body(hull_mass=2.0, friction=0.5))
    plain.reset(seed=2)
    for step, action in enumerate([np.ones(4), -np.ones(4), np.ones(4) * 0.5]):
        walker.step(action.astype(np.float32))
        plain.step(np.zeros(4, dtype=np.float32) if step < 2 else np.ones(4, dtype=np.float32))
        assert np.allclose(walker.hull.position, plain.hull.position, atol=0)


def test_the_same_seed_gives_the_same_bodies_in_parallel_env_and_the_batched_path():
    vec = JointWalkerVecEnv(num_envs=2, seed=7, body=RANGES)
    _, state = vec.reset()
    env = parallel_env(body=RANGES)
    _, infos = env.reset(seed=8)  # vec env 1 is reset with seed 7 + 1
    assert np.array_equal(state[1, :24], env.state()[:24])
    rng = np.random.default_rng(0)
    bodies_vec, bodies_env = [], [infos["hip_0"]["body"]]
    for _ in range(800):
        action = rng.uniform(-1, 1, (2, 4)).astype(np.float32)
        _, state, _, _, _, vec_infos = vec.step(action)
        env.step({agent: action[1, i:i + 1] for i, agent in enumerate(AGENTS)})
        if vec_infos["_episode"][1]:
            bodies_vec.append(vec_infos["episode_body"][1])
        if not env.agents:
            _, infos = env.reset()
            bodies_env.append(infos["hip_0"]["body"])
        assert np.array_equal(state[1, :24], env.state()[:24])
    assert len(bodies_vec) >= 2 and bodies_vec == bodies_env[:len(bodies_vec)]
    assert len({b["length.upper_0"] for b in bodies_env}) == len(bodies_env)  # a new body every episode
    vec.close()
    env.close()


def test_off_is_the_native_walker_bit_for_bit():
    config = load_config(None)
    assert walker_options(config).body is None
    raw = BipedalWalker()
    obs_raw, _ = raw.reset(seed=11)
    envs = [parallel_env(), parallel_env(body=BodyRanges()), parallel_env(body={**_config_body(config)})]
    for env in envs:
        env.reset(seed=11)
        assert not isinstance(env._walker, PerturbedWalker)
        assert np.array_equal(env.state()[:24], obs_raw)
    vec = make_vec_env(config, num_envs=4, seed=11)
    _, state = vec.reset()
    assert np.array_equal(state[0, :24], obs_raw)
    rng = np.random.default_rng(1)
    for step in range(300):
        action = rng.uniform(-1, 1, 4).astype(np.float32)
        obs_raw, _, terminated, _, _ = raw.step(action)
        for env in envs:
            env.step({agent: action[i:i + 1] for i, agent in enumerate(AGENTS)})
            assert np.array_equal(env.state()[:24], obs_raw)
        if terminated:
            break
    assert step > 20
    vec.close()
    assert make_walker(BodyRanges(push_step=(10, 20))).__class__ is Walker  # a push of 0 is no push: not wrapped


def _config_body(config):
    import dataclasses

    return dataclasses.asdict(config.env.body)


@pytest.mark.parametrize("override, named", [
    ("env.body.length_scale=[0, 1.2]", "env.body.length_scale"),
    ("env.body.width_scale=[-0.5, 1]", "env.body.width_scale"),
    ("env.body.friction_scale=[-0.1, 1]", "env.body.friction_scale"),
    ("env.body.hull_mass_scale=[1.2, 0.8]", "low <= high"),
    ("env.body.strength_scale=[1]", "env.body.strength_scale"),
    ("env.body.obs_noise=-1", "env.body.obs_noise"),
    ("env.body.action_delay=-2", "env.body.action_delay"),
    ("env.body.lenght_scale=[1, 1]", "did you mean `env.body.length_scale`"),
])
def test_out_of_range_body_values_are_one_line_errors_naming_the_key(override, named):
    with pytest.raises(UserError) as error:
        load_config(None, [override])
    assert named in str(error.value) and "\n" not in str(error.value)


def test_impossible_bodies_are_refused_by_the_env_too():
    for bad in (dict(length=(0.0, 1, 1, 1)), dict(friction=-0.1), dict(hull_mass=0.0), dict(strength=(1, 1, -1, 1))):
        with pytest.raises(ValueError, match="body"):
            Body(**bad)
    with pytest.raises(ValueError, match="low <= high"):
        BodyRanges(length=(1.2, 0.8))
    with pytest.raises(ValueError, match="needs an env made with body ranges"):
        parallel_env().reset(seed=0, options={"body": Body(hull_mass=2.0)})


def _foot_contacts(walker):
    """(friction, touching) of every contact between a leg and the terrain in the walker's world."""
    legs = walker.legs  # Box2D's proxies compare equal for one body (their ids differ per access)
    return [(c.friction, c.touching) for c in walker.world.contacts
            if c.fixtureA.body in legs or c.fixtureB.body in legs]


@pytest.mark.parametrize("scale", [0.5, 0.1, 1.3])
def test_the_foot_ground_contact_friction_is_the_native_one_times_the_scale(scale):
    # Measured on the contacts themselves: Box2D mixes two frictions as sqrt(f_a * f_b), so scaling only the
    # terrain's by s would scale the contact's by sqrt(s); and contacts made at reset must be mixed again.
    native = BipedalWalker()
    native.reset(seed=4)
    walker = _fixed(Body(friction=scale))
    walker.reset(seed=4)
    at_reset = _foot_contacts(walker)
    assert at_reset, "the legs touch the ground at reset"
    native_friction = {round(f, 6) for f, _ in _foot_contacts(native)}
    assert native_friction == {round(float(np.sqrt(0.2 * 2.5)), 6)}  # gymnasium's legs 0.2 x terrain 2.5
    for friction, _ in at_reset:
        assert friction == pytest.approx(scale * np.sqrt(0.2 * 2.5), rel=1e-6)
    for _ in range(60):
        walker.step(np.array([0.5, -0.5, -0.5, 0.5], dtype=np.float32))
        for friction, _ in _foot_contacts(walker):
            assert friction == pytest.approx(scale * np.sqrt(0.2 * 2.5), rel=1e-6)


def test_observation_noise_reaches_the_networks_only_not_the_rewards_or_the_observation():
    # The same seeds and actions with and without noise: the rewards (every term), the clean observation
    # (what the evaluation's traces and gait measures read) and the episode are identical; only what the
    # agents and the critic get differs.
    weights = dict(native=1.0, goal=0.5, imitation=0.5, limit=0.1, alternation=1.0, offset=0.2, stride=0.3,
                   flight=0.1, footfall=0.2)
    noisy_ranges, clean_ranges = BodyRanges(hull_mass=(1.2, 1.2), obs_noise=0.2), BodyRanges(hull_mass=(1.2, 1.2))
    noisy, clean = (parallel_env(body=r, reward_weights=weights) for r in (noisy_ranges, clean_ranges))
    vecs = [JointWalkerVecEnv(num_envs=2, seed=5, body=r, reward_weights=weights) for r in (noisy_ranges, clean_ranges)]
    obs_noisy, _ = noisy.reset(seed=5)
    obs_clean, _ = clean.reset(seed=5)
    vec_obs = [v.reset()[0] for v in vecs]
    rng = np.random.default_rng(3)
    for step in range(120):
        assert np.array_equal(noisy.observation, clean.observation)
        assert not np.array_equal(obs_noisy["hip_0"], obs_clean["hip_0"])
        assert not np.array_equal(noisy.state(), clean.state())
        assert not np.array_equal(vec_obs[0]["hip_0"], vec_obs[1]["hip_0"])
        action = rng.uniform(-1, 1, 4).astype(np.float32)
        obs_noisy, r_noisy, term_noisy, _, i_noisy = noisy.step({a: action[i:i + 1] for i, a in enumerate(AGENTS)})
        obs_clean, r_clean, term_clean, _, i_clean = clean.step({a: action[i:i + 1] for i, a in enumerate(AGENTS)})
        assert r_noisy == r_clean and i_noisy == i_clean and term_noisy == term_clean
        out = [v.step(np.stack([action, action])) for v in vecs]
        vec_obs = [o[0] for o in out]
        assert np.array_equal(out[0][2], out[1][2])  # rewards
        assert np.array_equal(out[0][5]["stepped_observation"], out[1][5]["stepped_observation"])
        assert np.array_equal(out[0][5]["stepped_observation"][0], noisy.observation)
        if not noisy.agents:
            break
    assert step > 20
    for env in (noisy, clean, *vecs):
        env.close()
