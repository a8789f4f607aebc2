"""A changing body: the walker's leg sizes, motor strengths, ground friction and hull mass drawn per episode, plus
pushes, observation noise and an action delay (off by default).

DMAP (Chiappa, Marin Vargas & Mathis, NeurIPS 2022) trains on bodies whose part lengths and thicknesses change from
episode to episode and tests zero-shot on bodies inside and outside the training range; this module gives the
walker those bodies. One implementation serves both env paths: `parallel_env` and the batched
`JointWalkerVecEnv` each wrap their gymnasium `BipedalWalker`s in a `PerturbedWalker` when the ranges are not
native, so the same seed gives the same bodies in both.

- `Body`: one episode's body. Per leg segment (upper_0, lower_0, upper_1, lower_1: the segment each joint of
  `AGENTS` drives) a length and a width scale; per joint a motor strength scale; a ground friction and a hull mass
  scale; a push (a horizontal impulse on the hull, N s, + = forward, before the physics of one step); the standard
  deviation of Gaussian noise on the continuous observations; an action delay in steps. All 1 / 0 = native.
- `BodyRanges`: where each of those is drawn from, uniformly, each segment and joint independently.
- `PerturbedWalker`: a `BipedalWalker` with a body applied after every reset.

How a body is applied, after gymnasium's own reset (which ends with one physics step of zero action):
- sizes: the four leg bodies are rebuilt with scaled boxes (same density, so the mass scales with the area) and
  re-jointed at the scaled ends with the native joints' anchors, limits and motors; the walker is moved so that the
  rebuilt feet start as low as the native ones, and one more zero-action step gives the first observation (as
  gymnasium's reset does);
- strength: a joint's motor torque, set by gymnasium's step as `MOTORS_TORQUE * |action|`, is multiplied by the
  scale (the joints in `walker.joints` are wrapped to do that);
- friction: the friction of every foot-ground contact is multiplied by the scale. Box2D mixes two surfaces'
  frictions as sqrt(f_a * f_b), so the terrain fixtures' friction is multiplied by the scale squared (the legs'
  own is left alone), and the contacts that already exist at reset are made to mix the new value again;
- hull mass: the hull's density is multiplied.

Observation noise reaches what the networks see and nothing else: `PerturbedWalker` returns the clean observation
(from which the rewards, the gait terms and the evaluation's traces are computed) and keeps the noisy one as
`seen`, which both env paths give the actors and the critic.

The body stream is its own generator (seeded from the reset seed), so the terrain of a seeded episode is the
native walker's terrain for that seed whatever the body.
"""

from __future__ import annotations

import dataclasses
import functools
from collections import deque
from collections.abc import Mapping, Sequence

import numpy as np

from envs.declarations import BODY_PARAMETERS, MIN_SEGMENT_SCALE

from .spec import AGENTS, LEG_CONTACT

SEGMENTS = ("upper_0", "lower_0", "upper_1", "lower_1")  # gymnasium's walker.legs order = the joint driving each
BODY_STREAM = 0xB0D7  # mixed into the reset seed: the body generator is not the terrain's

# The parameters, each declared once (`envs.declarations.BODY_PARAMETERS`, which the config's `env.body.*` keys
# and their validation read too); a per-part one has 4 values, in SEGMENTS (sizes) or AGENTS (strength) order.
_PARAMETERS = {parameter.name: parameter for parameter in BODY_PARAMETERS}
_PER_PART = tuple(name for name, p in _PARAMETERS.items() if p.parts)
# Every parameter answers to its field name (`strength`) and to its config key (`strength_scale`).
_BY_KEY = {**_PARAMETERS, **{parameter.config_key: parameter for parameter in BODY_PARAMETERS}}

MAX_BODY_SCALE = 1000.0
MIN_HULL_MASS_SCALE = 0.001
# The scales a walker can have: Box2D asserts on a hull of almost no mass (`hull_mass` 1e-20 trips
# `r.LengthSquared() > 0.0f`), overflows float32 on a density or friction past ~3e38 (friction enters squared); five
# bodies with every scale at one of its ends (all low with the strongest motors, all high, and mixed) stepped 3
# episodes of random actions. `decentral.config.validation.check_body` applies the same bounds to `env.body.*`
# (tests/envs/test_body_keys.py checks that the two agree).
SCALE_BOUNDS = {"length": (MIN_SEGMENT_SCALE, MAX_BODY_SCALE), "width": (MIN_SEGMENT_SCALE, MAX_BODY_SCALE),
                "strength": (0.0, MAX_BODY_SCALE), "friction": (0.0, MAX_BODY_SCALE),
                "hull_mass": (MIN_HULL_MASS_SCALE, MAX_BODY_SCALE)}


def _known_keys() -> str:
    return (", ".join(p.config_key for p in BODY_PARAMETERS) + " (or the field names "
            + ", ".join(p.name for p in BODY_PARAMETERS if p.name != p.config_key) + ")")


def field_values(values: Mapping, what: str = "body") -> dict:
    """`values` keyed by `Body` / `BodyRanges` field names: a config key (`strength_scale`, as in `env.body.*`)
    becomes its field name (`strength`); a key that is neither, or one parameter given under both names, is a
    one-line ValueError naming it and the known keys."""
    out: dict = {}
    for key, value in values.items():
        parameter = _BY_KEY.get(key)
        if parameter is None:
            raise ValueError(f"unknown {what} key {key!r}; known: {_known_keys()}")
        if parameter.name in out:
            raise ValueError(f"{what} key {parameter.config_key!r} given twice (also as {parameter.name!r})")
        out[parameter.name] = value
    return out


def _accept_config_keys(cls, what: str):
    """Let `cls(...)` take the config's key names too (`Body(strength_scale=0.8)`), and name an unknown key."""
    init = cls.__init__

    @functools.wraps(init)
    def __init__(self, *args, **kwargs):
        init(self, *args, **field_values(kwargs, what))

    cls.__init__ = __init__
    return cls


class _BodyMethods:
    def __post_init__(self) -> None:
        for p in BODY_PARAMETERS:
            value = getattr(self, p.name)
            if p.parts:
                value = (float(value),) * 4 if np.isscalar(value) else tuple(float(v) for v in value)
                if len(value) != 4:
                    raise ValueError(f"body {p.name} needs 4 values (one per {p.parts}), got {len(value)}")
            else:
                value = int(value) if p.integer else float(value)
            object.__setattr__(self, p.name, value)
        check_body_values(dataclasses.asdict(self))
        if self.push_impulse != 0 and self.push_step == -1:
            raise ValueError(f"body push_impulse = {self.push_impulse!r} needs its push_step (the step of the push, "
                             f">= 0); push_step -1 is no push")

    @property
    def resized(self) -> bool:
        return any(v != 1.0 for v in self.length + self.width)

    @property
    def is_native(self) -> bool:
        return dataclasses.replace(self, push_step=-1) == Body() if self.push_impulse == 0 else False

    def as_dict(self) -> dict:
        """Plain JSON-able values, parts named (`length.upper_0`, `strength.knee_1`, ...): the per-part values, then
        the other numbers, then the integers."""
        out: dict = {}
        for name in _PER_PART:
            names = AGENTS if _PARAMETERS[name].parts == "joint" else SEGMENTS
            out.update({f"{name}.{part}": round(v, 6) for part, v in zip(names, getattr(self, name))})
        for integers in (False, True):
            for p in BODY_PARAMETERS:
                if not p.parts and p.integer == integers:
                    value = getattr(self, p.name)
                    out[p.name] = round(value, 6) if isinstance(value, float) else value
        return out


Body = dataclasses.make_dataclass(
    "Body", [(p.name, tuple[float, ...] if p.parts else int if p.integer else float,
              dataclasses.field(default=(float(p.native),) * 4 if p.parts else p.native)) for p in BODY_PARAMETERS],
    bases=(_BodyMethods,), frozen=True)
Body.__module__ = __name__  # make_dataclass names the caller only from Python 3.12 on (pickling needs it)
_accept_config_keys(Body, "body")
Body.__doc__ = """One episode's body and disturbances, one field per `envs.declarations.BODY_PARAMETERS` entry (the
defaults are the native walker): a length and a width scale per leg segment (SEGMENTS order), a motor strength scale
per joint (AGENTS order), ground friction and hull mass scales, a push (`push_impulse` N s, + forward, before the
physics of step `push_step`, 0 = the first; -1: no push), observation noise (a standard deviation) and an action
delay (steps; the first steps apply zero actions).

Each field also answers to its config key (`Body(strength_scale=0.8, hull_mass_scale=1.2)`); a per-part field takes
one number for all four parts or four; an unknown key is a ValueError naming the known ones. The scales are bounded
(`SCALE_BOUNDS`: every scale <= 1000, a hull mass >= 0.001, a segment >= 0.01)."""


def check_body_values(values: Mapping) -> None:
    """ValueError naming the first value a body cannot have (`envs.declarations.BODY_PARAMETERS`' checks and, for the
    scales, `SCALE_BOUNDS`, which the config's validation applies too); a `push_step` of -1 is no push."""
    for p in BODY_PARAMETERS:
        for v in np.ravel(values[p.name]):
            if p.name == "push_step" and v == -1:
                continue
            if p.name in SCALE_BOUNDS:
                lo, hi = SCALE_BOUNDS[p.name]
                if not lo <= float(v) <= hi:
                    raise ValueError(f"body {p.name} ({p.config_key}) = {float(v)!r}: expected a scale in "
                                     f"[{lo:g}, {hi:g}]")
            elif not p.check(float(v)):
                raise ValueError(f"body {p.name} ({p.config_key}) = {float(v)!r}: expected {p.expected}")


Interval = tuple[float, float]


def _interval(value, name: str) -> Interval:
    lo, hi = (float(value), float(value)) if np.isscalar(value) else (float(value[0]), float(value[1]))
    if not lo <= hi:
        raise ValueError(f"body range {name} = [{lo}, {hi}]: expected [low, high] with low <= high")
    return lo, hi


class _BodyRangesMethods:
    def __post_init__(self) -> None:
        for p in BODY_PARAMETERS:
            value = getattr(self, p.name)
            if p.parts:
                parts = [value] if np.isscalar(value) or (len(value) == 2 and np.isscalar(value[0])) else list(value)
                if len(parts) == 1:
                    parts = parts * 4
                if len(parts) != 4:
                    raise ValueError(f"body range {p.name}: one [low, high] or four (one per part), got {len(parts)}")
                value = tuple(_interval(part, p.name) for part in parts)
            elif p.drawn:
                value = _interval(value, p.name)
                if p.integer:
                    value = (int(value[0]), int(value[1]))
            else:
                value = int(value) if p.integer else float(value)
            object.__setattr__(self, p.name, value)
        check_body_values({p.name: np.array(getattr(self, p.name), dtype=float) for p in BODY_PARAMETERS})
        if -1 in self.push_step and self.push_step != (-1, -1):
            raise ValueError(f"body range push_step = {list(self.push_step)}: both ends >= 0, or (-1, -1) for no push")
        if self.push_impulse != (0.0, 0.0) and self.push_step == (-1, -1):
            raise ValueError(f"body range push_impulse = {list(self.push_impulse)} needs its push_step range (the "
                             f"step of the push, e.g. (100, 400) as in a config); push_step (-1, -1) is no push")

    @property
    def is_native(self) -> bool:
        """Every episode's body is the native walker (a push of impulse 0 is no push, whenever it comes)."""
        if self.push_impulse == (0.0, 0.0):
            return dataclasses.replace(self, push_step=(-1, -1)) == BodyRanges()
        return False

    @classmethod
    def fixed(cls, body: Body) -> BodyRanges:
        """Ranges that give `body` at every reset."""
        def interval(p):
            value = getattr(body, p.name)
            if p.parts:
                return tuple((v, v) for v in value)
            return (value, value) if p.drawn else value

        return cls(**{p.name: interval(p) for p in BODY_PARAMETERS})

    @classmethod
    def from_mapping(cls, values: Mapping) -> BodyRanges:
        """From config-style keys (`{"strength_scale": [0.8, 1.2]}`, as `env.body.*`; see
        `decentral.config.schema.BodyConfig`), or the field names. A missing key takes the config's default (so a
        push range without `push_step` comes between steps 100 and 400, as in a config); an unknown key is a
        ValueError naming it and the known ones. A number for a drawn parameter is that value in every episode."""
        given = field_values(values, "body range")
        return cls(**{p.name: given.get(p.name, p.config_default) for p in BODY_PARAMETERS})

    def sample(self, rng: np.random.Generator, outside: BodyRanges | None = None) -> Body:
        """One body. With `outside` (wider ranges), each value is drawn from where `outside` extends beyond
        this one's interval (the lower or the upper band, by their widths), i.e. out of the training range;
        a value whose interval `outside` does not extend stays in this one. Drawn in `BODY_PARAMETERS` order."""
        def draw(interval: Interval, wide: Interval | None) -> float:
            lo, hi = interval
            if wide is not None:
                below, above = max(0.0, lo - wide[0]), max(0.0, wide[1] - hi)
                if below + above > 0:
                    u = rng.uniform(0.0, below + above)
                    return float(lo - (below - u)) if u < below else float(hi + (u - below))
            return float(rng.uniform(lo, hi)) if hi > lo else lo

        values = {}
        for p in BODY_PARAMETERS:
            own, wide = getattr(self, p.name), getattr(outside, p.name) if outside else None
            if p.parts:
                values[p.name] = tuple(draw(iv, wide[k] if wide else None) for k, iv in enumerate(own))
            elif p.drawn and p.integer:  # push_step: a step in [low, high], never out of the training range
                lo, hi = own
                values[p.name] = int(rng.integers(lo, hi + 1)) if hi > lo else lo
            elif p.drawn:
                values[p.name] = draw(own, wide)
            else:
                values[p.name] = own
        if values["push_impulse"] == 0.0:  # a push of impulse 0 is no push
            values["push_step"] = -1
        return Body(**values)


def _range_default(p):
    if p.parts:
        return ((float(p.native), float(p.native)),) * 4
    return (p.native, p.native) if p.drawn else p.native


BodyRanges = dataclasses.make_dataclass(
    "BodyRanges", [(p.name, tuple if p.drawn else int if p.integer else float,
                    dataclasses.field(default=_range_default(p))) for p in BODY_PARAMETERS],
    bases=(_BodyRangesMethods,), frozen=True)
BodyRanges.__module__ = __name__  # make_dataclass names the caller only from Python 3.12 on (pickling needs it)
_accept_config_keys(BodyRanges, "body range")
BodyRanges.__doc__ = """Where each episode's body is drawn from: uniform in each interval, each segment and joint on
its own; one field per `envs.declarations.BODY_PARAMETERS` entry.

A per-part field is one interval for every part or four (SEGMENTS / AGENTS order); a number is a fixed value.
`push_step` is drawn as an integer in [low, high]; `obs_noise` and `action_delay` are fixed values. Each field also
answers to its config key (`BodyRanges(strength_scale=(0.8, 1.2))`); a missing one is native (`push_step` (-1, -1):
no push, so a push range needs its `push_step` range, else a ValueError; `from_mapping` takes the config's
defaults instead, where `push_step` is (100, 400))."""


def resolve_body_ranges(body: BodyRanges | Body | Mapping | None) -> BodyRanges:
    """Ranges from ranges, one fixed `Body`, config-style keys, or None (native)."""
    if body is None:
        return BodyRanges()
    if isinstance(body, BodyRanges):
        return body
    if isinstance(body, Body):
        return BodyRanges.fixed(body)
    return BodyRanges.from_mapping(body)


class _ScaledMotor:
    """A Box2D revolute joint whose `maxMotorTorque`, as gymnasium's step sets it, is scaled (motor strength)."""

    __slots__ = ("joint", "scale")

    def __init__(self, joint, scale: float) -> None:
        object.__setattr__(self, "joint", joint)
        object.__setattr__(self, "scale", float(scale))

    def __getattr__(self, name):
        return getattr(self.joint, name)

    def __setattr__(self, name, value) -> None:
        if name == "maxMotorTorque":
            value = float(value) * self.scale
        setattr(self.joint, name, value)


def _box_half_extents(fixture) -> tuple[float, float]:
    vertices = np.asarray(fixture.shape.vertices, dtype=np.float64)
    return float(np.abs(vertices[:, 0]).max()), float(np.abs(vertices[:, 1]).max())


def _lowest_point(body) -> float:
    return min(body.GetWorldPoint(v).y for f in body.fixtures for v in f.shape.vertices)


def _rebuild_legs(walker, length: Sequence[float], width: Sequence[float]) -> None:
    """Replace the four leg bodies by scaled copies, jointed like the native ones (see the module docstring)."""
    from Box2D.b2 import fixtureDef, polygonShape, revoluteJointDef

    world, hull = walker.world, walker.hull
    old_legs, old_joints = list(walker.legs), list(walker.joints)
    native_foot = min(_lowest_point(old_legs[1]), _lowest_point(old_legs[3]))

    def rot(angle):
        return np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])

    def lowest(centre, angle, hw, hh):  # the lowest corner of a box
        return centre[1] - abs(np.cos(angle)) * hh - abs(np.sin(angle)) * hw

    # Place the new segments from the hull down, each at its old angle, joint anchors coinciding.
    placements, half = [], []
    for side in (0, 1):
        top = np.array(hull.position) + rot(hull.angle) @ np.array(old_joints[2 * side].GetLocalAnchorA())  # the hip
        for k in (2 * side, 2 * side + 1):
            old = old_legs[k]
            hw, hh = _box_half_extents(old.fixtures[0])
            hw, hh = hw * width[k], hh * length[k]
            centre = top - rot(old.angle) @ np.array([0.0, hh])
            placements.append((centre, old.angle))
            half.append((hw, hh))
            top = centre - rot(old.angle) @ np.array([0.0, hh])
    new_foot = min(lowest(*placements[k], *half[k]) for k in (1, 3))
    lift = native_foot - new_foot  # the rebuilt feet start as low as the native ones
    hull.position = (hull.position.x, hull.position.y + lift)
    velocity = tuple(hull.linearVelocity)

    legs = []
    for k, ((centre, angle), (hw, hh)) in enumerate(zip(placements, half)):
        old = old_legs[k]
        fixture = old.fixtures[0]
        leg = world.CreateDynamicBody(
            position=(float(centre[0]), float(centre[1] + lift)), angle=float(angle),
            fixtures=fixtureDef(shape=polygonShape(box=(hw, hh)), density=fixture.density, friction=fixture.friction,
                                restitution=fixture.restitution, categoryBits=fixture.filterData.categoryBits,
                                maskBits=fixture.filterData.maskBits))
        leg.color1, leg.color2 = getattr(old, "color1", None), getattr(old, "color2", None)
        leg.ground_contact = False
        leg.linearVelocity = velocity
        legs.append(leg)

    joints = []
    for k, old in enumerate(old_joints):
        parent = hull if k % 2 == 0 else legs[k - 1]
        anchor_a = old.GetLocalAnchorA() if k % 2 == 0 else (0.0, -half[k - 1][1])
        joints.append(revoluteJointDef(
            bodyA=parent, bodyB=legs[k], localAnchorA=tuple(anchor_a), localAnchorB=(0.0, half[k][1]),
            referenceAngle=old.GetReferenceAngle(), enableMotor=old.motorEnabled, enableLimit=old.limitEnabled,
            maxMotorTorque=old.GetMaxMotorTorque(), motorSpeed=old.motorSpeed, lowerAngle=old.lowerLimit,
            upperAngle=old.upperLimit))
    for old in old_legs:
        world.DestroyBody(old)  # also destroys the old joints
    walker.legs = legs
    walker.joints = [world.CreateJoint(j) for j in joints]
    walker.drawlist = walker.terrain + walker.legs + [walker.hull]


# Observation entries that get noise: everything continuous (the two contact flags stay 0 / 1).
_NOISY = np.setdiff1d(np.arange(24), np.asarray(LEG_CONTACT))


class PerturbedWalker:
    """A gymnasium `BipedalWalker` whose body is drawn from `ranges` at every reset (or given to `reset`).

    Same `reset` / `step` / `render` / `close` as the walker; `reset` adds `info["body"]` (`Body.as_dict`) and
    `body` is the current episode's body. Both return the clean observation; `seen` is the same observation with
    the body's noise (what the networks get).
    """

    def __init__(self, walker, ranges: BodyRanges) -> None:
        self.walker = walker
        self.ranges = ranges
        self.body = Body()
        self._rng = np.random.default_rng()
        self._noise_rng = np.random.default_rng()
        self._delayed: deque = deque()
        self._t = 0
        self.seen: np.ndarray | None = None
        """The last observation as the networks see it (with the body's observation noise); `reset` and `step`
        return the clean one."""

    def reset(self, seed: int | None = None, body: Body | None = None):
        obs, info = self.walker.reset(seed=seed)
        if seed is not None:
            self._rng = np.random.default_rng([int(seed) % 2**63, BODY_STREAM])
        drawn = self.ranges.sample(self._rng)
        self._noise_rng = np.random.default_rng(self._rng.integers(2**63))
        self.body = body if body is not None else drawn
        obs = self._apply(obs)
        self._delayed = deque([np.zeros(len(AGENTS), dtype=np.float32)] * self.body.action_delay)
        self._t = 0
        self.seen = self._observe(obs)
        return obs, {**info, "body": self.body.as_dict()}

    def _apply(self, obs: np.ndarray) -> np.ndarray:
        walker, body = self.walker, self.body
        if body.resized:
            _rebuild_legs(walker, body.length, body.width)
        if body.friction != 1.0:
            # A contact's friction is sqrt(f_terrain * f_leg) (Box2D's b2MixFriction): scaling the terrain's by
            # the square scales the contact's by the scale itself.
            for piece in walker.terrain:
                for fixture in piece.fixtures:
                    fixture.friction *= body.friction ** 2
            for contact in walker.world.contacts:  # made at reset, before the scale: mix them again
                contact.ResetFriction()
        if body.hull_mass != 1.0:
            for fixture in walker.hull.fixtures:
                fixture.density *= body.hull_mass
            walker.hull.ResetMassData()
        if any(s != 1.0 for s in body.strength):
            walker.joints = [_ScaledMotor(j, s) for j, s in zip(walker.joints, body.strength)]
        if body.resized:  # the first observation of the rebuilt body, as gymnasium's reset makes its own
            obs = walker.step(np.zeros(len(AGENTS), dtype=np.float32))[0]
        return obs

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        if self.body.obs_noise > 0:
            obs = obs.copy()
            obs[_NOISY] += self._noise_rng.normal(0.0, self.body.obs_noise, len(_NOISY)).astype(obs.dtype)
        return obs

    def step(self, action):
        action = np.asarray(action, dtype=np.float32)
        if self.body.action_delay:
            self._delayed.append(action.copy())
            action = self._delayed.popleft()
        if self._t == self.body.push_step and self.body.push_impulse:
            hull = self.walker.hull
            hull.ApplyLinearImpulse((self.body.push_impulse, 0.0), hull.worldCenter, True)
        self._t += 1
        obs, reward, terminated, truncated, info = self.walker.step(action)
        self.seen = self._observe(obs)
        return obs, reward, terminated, truncated, info

    def render(self):
        return self.walker.render()

    def close(self) -> None:
        self.walker.close()

    def __getattr__(self, name):  # hull, legs, joints, game_over, ...: the walker's
        if name == "walker":  # not set yet (copy / pickle probe a bare instance)
            raise AttributeError(name)
        return getattr(self.walker, name)


def seen(walker, obs: np.ndarray) -> np.ndarray:
    """What the networks see of `obs`, the clean observation `walker` just returned: its noisy copy for a
    `PerturbedWalker` with observation noise, else `obs` itself."""
    return walker.seen if isinstance(walker, PerturbedWalker) else obs


def make_walker(ranges: BodyRanges, **walker_kwargs):
    """A `Walker` (gymnasium's BipedalWalker with the project's faster, bitwise-equal step; `walker_kwargs` go to
    it), wrapped in a `PerturbedWalker` unless `ranges` is native (then the plain one)."""
    from .walker import Walker

    walker = Walker(**walker_kwargs)
    return walker if ranges.is_native else PerturbedWalker(walker, ranges)


__all__ = ["BODY_STREAM", "Body", "BodyRanges", "MAX_BODY_SCALE", "MIN_HULL_MASS_SCALE", "PerturbedWalker",
           "SCALE_BOUNDS", "SEGMENTS", "field_values", "make_walker", "resolve_body_ranges", "seen"]
