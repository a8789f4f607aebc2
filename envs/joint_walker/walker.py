"""The walker's physics tick: gymnasium's ``BipedalWalker`` with the same ``step``, written for speed.

Every walker of the project (both env paths, the body-perturbed walker, the evaluation) is a :class:`Walker`.
Its ``step`` makes the same Box2D calls in the same order with the same arguments as gymnasium's, and returns
bitwise the same observation, reward and flags (``tests/envs/test_walker.py`` steps both side by side, over
terminations, both terrains and float32 / float64 / int actions). What it saves is Python: gymnasium's step
calls ``np.clip`` on a numpy scalar eight times (~5 us each) and re-computes the ten lidar directions every tick;
here the clip is a comparison on the same numpy scalar (so the reward keeps gymnasium's float32 arithmetic, which
NumPy 2 gives ``python float - np.float32``) and the directions are computed once. With ``lidar_rays=False`` it
also skips the ten ray casts (they only read the world, so the physics is unchanged) and reports the lidar
entries as NaN, so that a reader of them cannot go unseen: for evaluations whose actors read no lidar.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium.envs.box2d import bipedal_walker as gym_walker
from gymnasium.envs.box2d.bipedal_walker import (
    FPS,
    LIDAR_RANGE,
    MOTORS_TORQUE,
    SCALE,
    SPEED_HIP,
    SPEED_KNEE,
    TERRAIN_GRASS,
    TERRAIN_LENGTH,
    TERRAIN_STEP,
    VIEWPORT_H,
    VIEWPORT_W,
)

# gymnasium's own expressions, evaluated once (the same floats it computes every tick).
_LIDAR_DIRECTIONS = [(math.sin(1.5 * i / 10.0) * LIDAR_RANGE, math.cos(1.5 * i / 10.0) * LIDAR_RANGE)
                     for i in range(10)]
_VX_SCALE = VIEWPORT_W / SCALE
_VY_SCALE = VIEWPORT_H / SCALE
_FINISH_X = (TERRAIN_LENGTH - TERRAIN_GRASS) * TERRAIN_STEP
_SPEEDS = (SPEED_HIP, SPEED_KNEE, SPEED_HIP, SPEED_KNEE)
_NO_LIDAR = [math.nan] * 10


def _sign(a) -> float:
    """`float(np.sign(a))` of a numpy scalar, without the ufunc call for the usual cases."""
    if a > 0:
        return 1.0
    if a < 0:
        return -1.0
    return float(np.sign(a))  # 0, -0.0 or NaN: exactly as gymnasium


class Walker(gym_walker.BipedalWalker):
    """gymnasium's ``BipedalWalker`` (``hardcore``, ``render_mode`` as there) with a faster, bitwise-equal
    ``step``; ``lidar_rays=False`` skips the ray casts and reports NaN lidar."""

    def __init__(self, render_mode: str | None = None, hardcore: bool = False, lidar_rays: bool = True):
        super().__init__(render_mode=render_mode, hardcore=hardcore)
        self.lidar_rays = bool(lidar_rays)

    def step(self, action):
        assert self.hull is not None
        joints = self.joints
        # gymnasium iterates the action's numpy scalars; np.clip(abs(a), 0, 1) of one is this comparison, in the
        # scalar's own type (np.clip keeps it; a NaN stays NaN).
        clipped = []
        for joint, speed, a in zip(joints, _SPEEDS, np.asarray(action)):
            x = abs(a)
            if x > 1:
                x = type(x)(1)
            clipped.append(x)
            joint.motorSpeed = float(speed * _sign(a))
            joint.maxMotorTorque = float(MOTORS_TORQUE * x)

        self.world.Step(1.0 / FPS, 6 * 30, 2 * 30)

        hull = self.hull
        pos = hull.position
        vel = hull.linearVelocity
        if self.lidar_rays:
            world, x0, y0 = self.world, pos[0], pos[1]
            for lidar, (dx, dy) in zip(self.lidar, _LIDAR_DIRECTIONS):
                lidar.fraction = 1.0
                lidar.p1 = pos
                lidar.p2 = (x0 + dx, y0 - dy)
                world.RayCast(lidar, lidar.p1, lidar.p2)
            lidar_state = [lidar.fraction for lidar in self.lidar]
        else:
            lidar_state = _NO_LIDAR
        j0, j1, j2, j3 = joints
        legs = self.legs
        angle = hull.angle
        state = [
            angle,
            2.0 * hull.angularVelocity / FPS,
            0.3 * vel.x * _VX_SCALE / FPS,
            0.3 * vel.y * _VY_SCALE / FPS,
            j0.angle,
            j0.speed / SPEED_HIP,
            j1.angle + 1.0,
            j1.speed / SPEED_KNEE,
            1.0 if legs[1].ground_contact else 0.0,
            j2.angle,
            j2.speed / SPEED_HIP,
            j3.angle + 1.0,
            j3.speed / SPEED_KNEE,
            1.0 if legs[3].ground_contact else 0.0,
            *lidar_state,
        ]

        x = pos[0]
        self.scroll = x - VIEWPORT_W / SCALE / 5
        shaping = 130 * x / SCALE
        shaping -= 5.0 * abs(angle)
        reward = 0
        if self.prev_shaping is not None:
            reward = shaping - self.prev_shaping
        self.prev_shaping = shaping
        for c in clipped:
            reward -= 0.00035 * MOTORS_TORQUE * c  # float32 arithmetic for a float32 action, as in gymnasium

        terminated = False
        if self.game_over or x < 0:
            reward = -100
            terminated = True
        if x > _FINISH_X:
            terminated = True
        if self.render_mode == "human":
            self.render()
        return np.array(state, dtype=np.float32), reward, terminated, False, {}


__all__ = ["Walker"]
