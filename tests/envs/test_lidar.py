"""The batched lidar (`envs.joint_walker.lidar.TerrainLidar`) gives bitwise Box2D's ray-cast fractions, and the
batched walkers that use it give bitwise the observations of walkers that cast their own rays."""

from __future__ import annotations

import numpy as np

from envs.joint_walker.lidar import TerrainLidar
from envs.joint_walker.spec import LIDAR
from envs.joint_walker.vector import WalkerBatch
from envs.joint_walker.walker import Walker


def test_batched_fractions_equal_box2d_ray_casts_across_episodes():
    rng = np.random.default_rng(0)
    walkers = [Walker() for _ in range(6)]
    lidar = TerrainLidar(len(walkers))
    for j, walker in enumerate(walkers):
        walker.reset(seed=500 + j)
        lidar.load(j, walker)
    compared, ends, hits = 0, 0, 0
    for _ in range(700):
        position = np.empty((len(walkers), 2), np.float32)
        box2d = np.empty((len(walkers), 10), np.float32)
        for j, walker in enumerate(walkers):
            obs, _, terminated, _, _ = walker.step(rng.uniform(-1, 1, 4).astype(np.float32))
            if terminated:  # a new terrain: the reset's own observation is compared
                obs, _ = walker.reset()
                lidar.load(j, walker)
                ends += 1
            box2d[j] = obs[list(LIDAR)]
            position[j] = tuple(walker.hull.position)
        batched = lidar.fractions(position)
        np.testing.assert_array_equal(batched, box2d)
        compared += batched.size
        hits += int((batched < 1.0).sum())
    assert ends >= 3 and hits > compared // 2  # resets were crossed and most rays hit the ground


def test_batch_without_its_walkers_rays_steps_the_same():
    actions = np.random.default_rng(1).uniform(-1, 1, (400, 4, 4)).astype(np.float32)
    fast, rays = WalkerBatch(4), WalkerBatch(4)
    rays.lidar = None  # the walkers cast their own rays, as on hardcore terrain or with a body
    rays.envs = [Walker() for _ in range(4)]
    assert fast.lidar is not None and not fast.envs[0].lidar_rays
    np.testing.assert_array_equal(fast.reset(range(4))[0], rays.reset(range(4))[0])
    for a in actions:
        for x, y in zip(fast.step(a)[:13], rays.step(a)[:13]):
            np.testing.assert_array_equal(x, y)
