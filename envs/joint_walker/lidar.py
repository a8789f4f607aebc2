"""The walker's ten lidar rays for a whole batch at once, in NumPy, bitwise equal to Box2D's ray casts.

gymnasium's `BipedalWalker` casts ten rays from the hull every step (`world.RayCast` with a Python callback that
keeps the closest terrain hit): ~40% of a walker's tick, most of it the callback's round trips between C++ and
Python. On the ordinary (not hardcore) terrain the only fixtures a ray may report are the terrain's edges
(category bit 1; the walker's own parts are filtered out), a polyline of `TERRAIN_LENGTH - 1` static edges
whose x are `i * TERRAIN_STEP`. A ray's fraction is then the smallest `t` in [0, 1] of
Box2D's `b2EdgeShape::RayCast` over the edges it crosses (every hit clips the ray to its own fraction, so the
last one reported is the nearest), or 1.0.

`TerrainLidar` computes exactly that, for all walkers and all rays at once, with Box2D's float32 expressions in
its order of operations (static bodies sit at the origin unrotated, so the edge's frame is the world's):

    d = p2 - p1;  n = normalise(e.y, -e.x) with e = v2 - v1   (length = sqrtf(x*x + y*y), x *= 1/length, ...)
    t = dot(n, v1 - p1) / dot(n, d)          rejected if the denominator is 0, t < 0 or t > 1
    q = p1 + t * d;  s = dot(q - v1, e) / dot(e, e)           rejected unless 0 <= s <= 1

with p1 the hull's position and p2 = float32(p1 + the ray's offset), as gymnasium's step builds them. Only the
edges under the rays' reach are looked at (a window of `WINDOW` edges from just behind the hull). Tests hold it
bitwise equal to Box2D's ray casts over many episodes (`tests/envs/test_lidar.py`); the batched walkers use it
where it applies (`WalkerBatch`: not hardcore, no body perturbation).
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium.envs.box2d.bipedal_walker import LIDAR_RANGE, TERRAIN_LENGTH, TERRAIN_STEP

# gymnasium's ray offsets (walker.py's _LIDAR_DIRECTIONS): p2 = (x0 + dx, y0 - dy), computed in double.
RAY_DX = np.array([math.sin(1.5 * i / 10.0) * LIDAR_RANGE for i in range(10)])
RAY_DY = np.array([math.cos(1.5 * i / 10.0) * LIDAR_RANGE for i in range(10)])
EDGES = TERRAIN_LENGTH - 1
#: Edges looked at per walker: from two edges behind the hull's to past the farthest ray's reach (dx <= 5.2, i.e.
#: 11.2 edges), with a margin of two edges for rounding at the window's ends.
WINDOW = int(math.ceil(RAY_DX.max() / TERRAIN_STEP)) + 4

_F = np.float32
_ZERO, _ONE = _F(0.0), _F(1.0)
_OFFSETS = np.arange(WINDOW)


class TerrainLidar:
    """Lidar fractions of `n` walkers on their (not hardcore) terrains: `load` a walker's terrain after each reset,
    then `fractions` of the hulls' positions after every physics step."""

    def __init__(self, n: int) -> None:
        # Per walker and edge, one row: v1.x, v1.y, e.x, e.y, n.x, n.y, dot(e, e) (one gather per step, not seven).
        self.edges = np.zeros((n, EDGES, 7), dtype=_F)
        self.edges[..., 6] = 1.0

    def load(self, j: int, walker) -> None:
        """Walker `j`'s terrain edges, as gymnasium built them (`terrain_x`, `terrain_y` as float32 vertices)."""
        x = np.asarray(walker.terrain_x, dtype=_F)
        y = np.asarray(walker.terrain_y, dtype=_F)
        if x.shape != (TERRAIN_LENGTH,) or y.shape != (TERRAIN_LENGTH,):
            raise ValueError(f"walker {j}'s terrain has {x.shape[0]} points, expected {TERRAIN_LENGTH}")
        ex, ey = x[1:] - x[:-1], y[1:] - y[:-1]
        nx, ny = ey, -ex
        length = np.sqrt(nx * nx + ny * ny)  # b2Vec2::Normalize: edges are ~0.47 long, far above b2_epsilon
        inv = _ONE / length
        self.edges[j] = np.stack([x[:-1], y[:-1], ex, ey, nx * inv, ny * inv, ex * ex + ey * ey], axis=-1)

    def fractions(self, position: np.ndarray, walkers: np.ndarray | None = None) -> np.ndarray:
        """(m, 10) float32 fractions for hull positions `position` (m, 2) float32 of walkers `walkers` (m,)
        (default: all, in order)."""
        position = np.asarray(position, dtype=_F)
        m = position.shape[0]
        walkers = np.arange(m) if walkers is None else np.asarray(walkers)
        x0, y0 = position[:, 0:1], position[:, 1:2]  # (m, 1)
        p2x = (x0.astype(np.float64) + RAY_DX).astype(_F)  # (m, 10): Python's double sum, then b2Vec2's float
        p2y = (y0.astype(np.float64) - RAY_DY).astype(_F)
        ddx, ddy = (p2x - x0)[:, :, None], (p2y - y0)[:, :, None]  # (m, 10, 1)
        start = np.minimum(np.maximum((x0[:, 0] / _F(TERRAIN_STEP)).astype(np.int64) - 2, 0), EDGES - WINDOW)
        g = self.edges[walkers[:, None], start[:, None] + _OFFSETS][:, None]  # (m, 1, W, 7)
        v1x, v1y, ex, ey, nx, ny, ee = (g[..., i] for i in range(7))
        x0, y0 = x0[:, :, None], y0[:, :, None]  # (m, 1, 1)
        numerator = nx * (v1x - x0) + ny * (v1y - y0)  # (m, 1, W)
        denominator = nx * ddx + ny * ddy  # (m, 10, W)
        usable = denominator != _ZERO
        t = np.divide(numerator, denominator, out=np.full(denominator.shape, -_ONE, dtype=_F), where=usable)
        hit = (t >= _ZERO) & (t <= _ONE)
        s = ((x0 + t * ddx - v1x) * ex + (y0 + t * ddy - v1y) * ey) / ee
        hit &= (s >= _ZERO) & (s <= _ONE)
        return np.where(hit, t, _ONE).min(axis=-1)

__all__ = ["EDGES", "RAY_DX", "RAY_DY", "TerrainLidar", "WINDOW"]
