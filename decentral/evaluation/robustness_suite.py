"""The robustness suite: one fixed, named set of bodies and disturbances, the same for every run evaluated.

Each case gives the body of each of its episodes (`Case.body(i)`); episode i of every case runs on terrain seed
`SUITE_SEED + i`, so two runs (or a run with and without a lesion) meet the same terrain and the same bodies.

- `native`: the native walker.
- `iid`: bodies drawn inside `TRAINING_RANGES`, the ranges of `configs/changing_body.yaml` (a run trained on a
  changing body has seen bodies like these; a flat-ground run has not).
- `ood`: bodies drawn beyond them: each value from the bands between the training range and `OOD_RANGES`.
- families with a strength axis (for the figure): `weak_knee` (knee_0's motor at 75/50/25%), `short_leg` (both
  segments of leg 0 at 90/80/70% length), `heavy_hull` (x1.5/2/3), `low_friction` (x0.5/0.2/0.1), `push`
  (a backward impulse on the hull at step 200 of 20/30/40/50 N s; the hull is ~5.4 kg). Suite version 1 pushed
  with 5-20 N s, which cost the shipped controller little; on 10 episodes of it (seeds 3,000,000 + i) a push of
  20 / 40 / 60 N s gave 263.9 (1 fall) / 205.7 (3) / -24.1 (9), against 283.1 (1) unpushed.

The named cases of issue 22 are levels of these families: weak knee = `weak_knee@0.5`, short leg = `short_leg@0.8`.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from envs.joint_walker.body import Body, BodyRanges

SUITE_SEED = 3_000_000  # terrain seed of episode 0; training (run.seed + j) and evaluation (1e6, 2e6) use others
TRAINING_RANGES = BodyRanges(length=(0.8, 1.2), width=(0.8, 1.2), strength=(0.8, 1.2), friction=(0.7, 1.3),
                             hull_mass=(0.8, 1.2))
OOD_RANGES = BodyRanges(length=(0.6, 1.4), width=(0.6, 1.4), strength=(0.6, 1.4), friction=(0.4, 1.6),
                        hull_mass=(0.6, 1.4))
PUSH_STEP = 200


@dataclass(frozen=True)
class Case:
    """One case of the suite: a family, a strength on the family's axis (None: no axis) and its bodies."""

    name: str
    family: str
    strength: float | None
    fixed: Body | None = None
    ranges: BodyRanges | None = None
    outside: BodyRanges | None = None

    def body(self, episode: int) -> Body:
        """Episode `episode`'s body: the fixed one, or a draw seeded by the case's name and the episode."""
        if self.fixed is not None:
            return self.fixed
        rng = np.random.default_rng([zlib.crc32(self.name.encode()), int(episode)])
        return self.ranges.sample(rng, outside=self.outside)


def _level(family: str, strength: float, body: Body) -> Case:
    return Case(f"{family}@{strength:g}", family, float(strength), fixed=body)


def _suite() -> dict[str, Case]:
    cases = [Case("native", "native", None, fixed=Body()),
             Case("iid", "iid", None, ranges=TRAINING_RANGES),
             Case("ood", "ood", None, ranges=TRAINING_RANGES, outside=OOD_RANGES)]
    cases += [_level("weak_knee", s, Body(strength=(1.0, s, 1.0, 1.0))) for s in (0.75, 0.5, 0.25)]
    cases += [_level("short_leg", s, Body(length=(s, s, 1.0, 1.0))) for s in (0.9, 0.8, 0.7)]
    cases += [_level("heavy_hull", s, Body(hull_mass=s)) for s in (1.5, 2.0, 3.0)]
    cases += [_level("low_friction", s, Body(friction=s)) for s in (0.5, 0.2, 0.1)]
    cases += [_level("push", s, Body(push_step=PUSH_STEP, push_impulse=-s)) for s in (20.0, 30.0, 40.0, 50.0)]
    return {case.name: case for case in cases}


SUITE: dict[str, Case] = _suite()

# The value of each family's axis at which the body is native (the figure's first point: the native case).
FAMILY_NATIVE = {"weak_knee": 1.0, "short_leg": 1.0, "heavy_hull": 1.0, "low_friction": 1.0, "push": 0.0}
FAMILY_AXIS = {"weak_knee": "knee_0 motor strength (scale)", "short_leg": "leg 0 length (scale)",
               "heavy_hull": "hull mass (scale)", "low_friction": "ground friction (scale)",
               "push": "backward push at step 200 (N s)"}
