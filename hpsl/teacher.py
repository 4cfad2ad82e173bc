"""A scripted teacher: drives a robot through a behavior like a person with a joypad would.

A :class:`Behavior` is a script of segments (go to a place, turn, wait, drive
straight, place or remove an object), each labelled with the skill it belongs to. The
:class:`Teacher` plays the script on any environment built on a world description
(:class:`~hpsl.worlds.fake.FakeWorld` or :class:`~hpsl.worlds.dart.DartWorld`): it plans
routes on a grid graph of the free space (:class:`~hpsl.worlds.planning.GridPlanner`),
follows them with a pure-pursuit steering law, and adds the imperfections of a human
driver (:class:`Imperfection`): slowly drifting speed errors, joypad-quantized speeds,
hesitations and a reaction delay. It records every event with the skill label of the
segment that produced it and returns a :class:`~hpsl.demos.Demonstration`.

The behaviors of Paper VII on the apartment are in :func:`apartment_behaviors`; the
load-transport-unload skills of Paper IV on the corridor world in :func:`corridor_tasks`.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Sequence, Union

import attrs
import numpy as np

from hpsl.demos import Demonstration
from hpsl.errors import HpslError
from hpsl.worlds.description import Box
from hpsl.worlds.planning import GridPlanner

Target = Union[str, tuple]


class TeacherFailed(HpslError, RuntimeError):
    """The teacher could not finish a segment (no route, or out of time)."""


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


# -- script segments -----------------------------------------------------------------------
@attrs.frozen
class GoTo:
    """Drive along a planned route to a region's centre or a point ``(x, y)``.

    ``pace`` is the cruise speed as a share of the robot's top speed; ``heading``, if
    given, is an absolute heading to turn to on arrival; ``tolerance`` (metres, default
    half the robot radius) how close counts as arrived.
    """

    target: Target
    label: str
    pace: float = 0.5
    heading: float | None = None
    tolerance: float | None = None


@attrs.frozen
class Turn:
    """Turn on the spot to an absolute ``heading``, or ``by`` radians (positive: left)."""

    label: str
    heading: float | None = None
    by: float | None = None
    pace: float = 0.5

    def __attrs_post_init__(self) -> None:
        if (self.heading is None) == (self.by is None):
            raise ValueError("Turn needs exactly one of heading= or by=")


@attrs.frozen
class Wait:
    """Stand still for ``seconds``."""

    seconds: float
    label: str


@attrs.frozen
class Straight:
    """Drive straight ``distance`` metres (negative: backwards), holding the heading.

    With ``push`` naming a placed object, the object is kept at its distance in front
    of the robot as it advances: the teacher's stand-in for the robot pushing it.
    """

    distance: float
    label: str
    pace: float = 0.3
    push: str | None = None


@attrs.frozen
class Place:
    """The teacher puts a box (name, footprint ``size``) at ``offset`` in the robot frame
    (``(forward, left)`` metres from the robot's centre)."""

    name: str
    size: tuple[float, float, float]
    offset: tuple[float, float]
    label: str


@attrs.frozen
class Remove:
    """The teacher takes a placed box away (e.g. loads it onto the robot)."""

    name: str
    label: str


Segment = Union[GoTo, Turn, Wait, Straight, Place, Remove]


@attrs.frozen
class Behavior:
    """A demonstrable behavior: a script, where it may start, and objects it needs.

    Parameters
    ----------
    name
        The demonstration label (the context name when training).
    script
        The segments, in order.
    starts
        Start or region names of the world to start from (cycled over demonstrations).
    objects
        Boxes placed in the world before the demonstration starts.
    """

    name: str
    script: tuple[Segment, ...] = attrs.field(converter=tuple)
    starts: tuple[str, ...] = attrs.field(converter=tuple)
    objects: tuple[Box, ...] = attrs.field(converter=tuple, default=())

    def __attrs_post_init__(self) -> None:
        if not self.script:
            raise ValueError(f"behavior {self.name!r} has an empty script")
        if not self.starts:
            raise ValueError(f"behavior {self.name!r} lists no starts")


@attrs.frozen
class Imperfection:
    """How far the teacher is from a perfect driver. All zero: a perfect one.

    Parameters
    ----------
    speed_noise
        Standard deviation of the slowly drifting relative error on the forward speed.
    turn_noise
        Standard deviation of the drifting turn-rate error, as a share of the top rate.
    drift
        Per-step correlation of those errors (close to 1: slow drift).
    levels
        Joypad resolution: speeds are rounded to ``1/levels`` of the top speed and turn
        rate (0: no rounding).
    hesitation_rate
        Expected hesitations (full stops) per second of driving.
    hesitation
        ``(shortest, longest)`` hesitation in seconds.
    reaction_delay
        Seconds between the robot being somewhere and the teacher reacting to it.
    start_jitter
        Standard deviation of the start heading around the nominal one (radians).
    """

    speed_noise: float = 0.12
    turn_noise: float = 0.05
    drift: float = 0.95
    levels: int = 20
    hesitation_rate: float = 0.03
    hesitation: tuple[float, float] = (0.3, 1.2)
    reaction_delay: float = 0.15
    start_jitter: float = 0.3

    @classmethod
    def none(cls) -> "Imperfection":
        """A perfect teacher (no noise, no rounding, no hesitation, no delay)."""
        return cls(speed_noise=0.0, turn_noise=0.0, levels=0, hesitation_rate=0.0,
                   reaction_delay=0.0, start_jitter=0.0)


class _Recorder:
    """Steps the environment with human imperfection and records labelled events."""

    def __init__(self, env: Any, imperfection: Imperfection, rng: np.random.Generator,
                 first_event: np.ndarray, first_label: str) -> None:
        self.env, self.imp, self.rng = env, imperfection, rng
        self.events = [first_event]
        self.labels = [first_label]
        self.poses = [env.pose]
        self.times = [env.time]
        delay = int(round(imperfection.reaction_delay / env.dt))
        self.seen = deque([env.pose], maxlen=delay + 1)  # what the teacher perceives
        self.err_v = 0.0
        self.err_w = 0.0
        self.pause_left = 0

    @property
    def pose(self) -> np.ndarray:
        """The pose as the teacher perceives it: ``reaction_delay`` seconds old."""
        return self.seen[0]

    def step(self, v: float, omega: float, label: str, imperfect: bool = True,
             turn_error: float = 1.0) -> np.ndarray:
        robot, imp = self.env.robot, self.imp
        if imperfect:
            a = imp.drift
            scale = math.sqrt(1 - a * a)
            self.err_v = a * self.err_v + scale * self.rng.normal(0.0, imp.speed_noise)
            self.err_w = a * self.err_w + scale * self.rng.normal(0.0, imp.turn_noise)
            if self.pause_left == 0 and (v != 0 or omega != 0) and imp.hesitation_rate > 0 \
                    and self.rng.random() < imp.hesitation_rate * self.env.dt:
                lo, hi = imp.hesitation
                self.pause_left = int(round(self.rng.uniform(lo, hi) / self.env.dt))
            if self.pause_left > 0:
                self.pause_left -= 1
                v, omega = 0.0, 0.0
            elif v != 0 or omega != 0:
                v = v * (1.0 + self.err_v)
                omega = omega + self.err_w * robot.max_turn * turn_error
        if imp.levels:
            qv, qw = robot.max_speed / imp.levels, robot.max_turn / imp.levels
            v, omega = qv * round(v / qv), qw * round(omega / qw)
        event = self.env.step(robot.from_unicycle(v, omega))
        self.events.append(event)
        self.labels.append(label)
        self.poses.append(self.env.pose)
        self.times.append(self.env.time)
        self.seen.append(self.poses[-1])
        return event


#: Heading-hold gain (1/s) of the teacher in :class:`Straight` segments.
_STRAIGHT_GAIN = 2.0


class Teacher:
    """Plays :class:`Behavior` scripts on an environment and records demonstrations.

    Parameters
    ----------
    env
        A :class:`~hpsl.worlds.fake.FakeWorld` or :class:`~hpsl.worlds.dart.DartWorld`
        (anything with the Environment interface plus ``robot``, ``description``,
        ``objects``, ``place_object`` and ``remove_object``).
    imperfection
        The human-like errors to add (default :class:`Imperfection`).
    seed
        Seeds the teacher's own randomness (starts, errors, hesitations) and the
        environment's sensor noise.
    """

    def __init__(self, env: Any, imperfection: Imperfection | None = None,
                 seed: int | None = None) -> None:
        for needed in ("robot", "description", "objects", "place_object", "remove_object"):
            if not hasattr(env, needed):
                raise TypeError(f"the teacher needs an environment with {needed!r} "
                                f"(FakeWorld or DartWorld), got {type(env).__name__}")
        self.env = env
        self.imperfection = imperfection if imperfection is not None else Imperfection()
        self._seeds = np.random.SeedSequence(seed)
        self._planners: dict[tuple, GridPlanner] = {}
        #: true poses ``(T, 3)`` along the last demonstration, one per event
        self.last_poses: np.ndarray | None = None

    # -- public ---------------------------------------------------------------------------
    def demonstrate(self, behavior: Behavior, start: Any = None,
                    seed: int | None = None) -> Demonstration:
        """Record one demonstration of ``behavior``.

        ``start`` is a start or region name of the world, a pose, or ``None`` for the
        behavior's first start; names are varied by the imperfection's start jitter
        (a random free point of a region, the heading jittered). ``seed`` makes this
        one demonstration reproducible on its own; without it the teacher's seed
        stream continues. Objects left in the world by an earlier demonstration are
        removed first, then the behavior's own objects placed.

        The demonstration records the true pose and the time of every event, the
        world's name, the start asked for (a name; ``None`` for a pose), the pose it
        started at, and its random stream as ``seed`` and ``spawn_key`` (``None`` when
        the teacher was made without a seed).
        """
        ss = np.random.SeedSequence(seed) if seed is not None else self._seeds.spawn(1)[0]
        rng = np.random.default_rng(ss)
        env = self.env
        for obj in list(env.objects):
            env.remove_object(obj.name)
        pose = self._start_pose(behavior.starts[0] if start is None else start, rng,
                                tuple(behavior.objects))
        # Move the robot to its start first: the behavior's objects may stand where the
        # last demonstration left it, and an object may not be placed onto the robot.
        env.reset(start=pose)
        for obj in behavior.objects:
            env.place_object(obj)
        first = env.reset(seed=int(rng.integers(2 ** 32)), start=pose)
        rec = _Recorder(env, self.imperfection, rng, first, behavior.script[0].label)
        for segment in behavior.script:
            self._play(segment, rec)
        self.last_poses = np.array(rec.poses)
        asked = behavior.starts[0] if start is None else start
        entropy = ss.entropy  # an int for a teacher or demonstration seeded with one
        seeded = isinstance(entropy, (int, np.integer)) and 0 <= entropy < 2 ** 64
        return Demonstration(label=behavior.name, events=np.array(rec.events),
                             layout=env.layout, rate=1.0 / env.dt, step_labels=rec.labels,
                             poses=self.last_poses, timestamps=np.array(rec.times),
                             world=env.description.name, start=asked if isinstance(asked, str) else None,
                             start_pose=pose, seed=int(entropy) if seeded else None,
                             spawn_key=ss.spawn_key if seeded else ())

    def demonstrations(self, behavior: Behavior, n: int = 10,
                       seed: int | None = None) -> list[Demonstration]:
        """``n`` demonstrations cycling over the behavior's starts, each start varied."""
        seeds = np.random.SeedSequence(seed).spawn(n) if seed is not None \
            else self._seeds.spawn(n)
        return [self.demonstrate(behavior, start=behavior.starts[k % len(behavior.starts)],
                                 seed=int(s.generate_state(1)[0])) for k, s in enumerate(seeds)]

    def planner(self, objects: tuple[Box, ...] | None = None) -> GridPlanner:
        """The route planner for the world with ``objects`` (default: the objects placed
        now), cached."""
        key = tuple(self.env.objects) if objects is None else objects
        if key not in self._planners:
            r = self.env.robot
            if len(self._planners) >= 4:  # objects move between demonstrations: keep a few
                self._planners.pop(next(iter(self._planners)))
            self._planners[key] = GridPlanner(self.env.description, r.radius, r.height,
                                              extra_boxes=key)
        return self._planners[key]

    # -- starts ---------------------------------------------------------------------------
    def _start_pose(self, start: Any, rng: np.random.Generator,
                    objects: tuple[Box, ...]) -> np.ndarray:
        desc = self.env.description
        if not isinstance(start, str):
            return desc.resolve_start(start)
        jitter = self.imperfection.start_jitter
        names = {s.name for s in desc.starts}
        base = desc.resolve_start(start)
        if start in names:
            heading = base[2]
        else:
            heading = rng.uniform(-math.pi, math.pi)
        if jitter == 0:
            return np.array([base[0], base[1], heading])
        region = next((r for r in desc.regions if r.name == start), None)
        planner = self.planner(objects)
        for _ in range(200):
            if region is not None:
                xy = rng.uniform(region.min, region.max)
            else:
                xy = base[:2] + rng.normal(0.0, self.env.robot.radius / 4, size=2)
            if planner.is_free(xy):
                return np.array([xy[0], xy[1], heading + rng.normal(0.0, jitter)])
        raise TeacherFailed(f"no free start pose found around {start!r}")

    # -- segments -------------------------------------------------------------------------
    def _play(self, seg: Segment, rec: _Recorder) -> None:
        if isinstance(seg, GoTo):
            self._go_to(seg, rec)
            if seg.heading is not None:
                self._turn_to(seg.heading, seg.pace, seg.label, rec)
        elif isinstance(seg, Turn):
            target = seg.heading if seg.heading is not None else rec.env.pose[2] + seg.by
            self._turn_to(target, seg.pace, seg.label, rec)
        elif isinstance(seg, Wait):
            for _ in range(int(round(seg.seconds / rec.env.dt))):
                rec.step(0.0, 0.0, seg.label, imperfect=False)
        elif isinstance(seg, Straight):
            self._straight(seg, rec)
        elif isinstance(seg, Place):
            x, y, th = rec.env.pose
            c, s = math.cos(th), math.sin(th)
            fx, fy = seg.offset
            rec.env.place_object(Box(seg.name, (x + c * fx - s * fy, y + s * fx + c * fy),
                                     seg.size, yaw=th, kind="object"))
        elif isinstance(seg, Remove):
            rec.env.remove_object(seg.name)
        else:  # pragma: no cover - guarded by the Segment union
            raise TypeError(f"unknown segment {seg!r}")

    def _target(self, target: Target) -> np.ndarray:
        if isinstance(target, str):
            return np.array(self.env.description.region(target).center)
        xy = np.asarray(target, dtype=float)
        if xy.shape != (2,):
            raise ValueError(f"a GoTo target is a region name or (x, y), got {target!r}")
        return xy

    def _go_to(self, seg: GoTo, rec: _Recorder) -> None:
        env, robot = self.env, self.env.robot
        goal = self._target(seg.target)
        tol = seg.tolerance if seg.tolerance is not None else robot.radius / 2
        lookahead = 1.5 * robot.radius
        cruise = seg.pace * robot.max_speed
        turn = 0.7 * robot.max_turn
        planner = self.planner()
        route = self._route(rec.pose, goal)
        length = float(np.sum(np.linalg.norm(np.diff(np.vstack([rec.pose[:2], route]), axis=0),
                                             axis=1)))
        budget = int((3.0 * length / cruise + 20.0) / env.dt)
        idx, stuck = 0, 0
        for _ in range(budget):
            x, y, th = rec.pose
            here = np.array([x, y])
            if np.linalg.norm(env.pose[:2] - goal) < tol and np.linalg.norm(here - goal) < tol:
                return
            # progress along the route: nearest of the next few waypoints
            window = route[idx:idx + 12]
            idx += int(np.argmin(np.linalg.norm(window - here, axis=1)))
            # aim at the farthest route point within the look-ahead that can be driven to
            # in a straight line: no cutting corners into door frames
            ahead = idx
            while ahead < len(route) - 1 and np.linalg.norm(route[ahead + 1] - here) < lookahead \
                    and planner.segment_free(here, route[ahead + 1]):
                ahead += 1
            aim = route[ahead]
            err = _wrap(math.atan2(aim[1] - y, aim[0] - x) - th)
            dist = float(np.linalg.norm(goal - here))
            if abs(err) > 0.9:
                v, w = 0.0, math.copysign(turn, err)   # face the route before driving
            else:
                slow = min(1.0, max(0.25, dist / (3 * robot.radius)))
                v = cruise * slow * max(0.3, math.cos(err))
                w = float(np.clip(2.0 * err, -turn, turn))
            rec.step(v, w, seg.label)
            stuck = stuck + 1 if env.bumped else 0
            if stuck >= 5:  # a person backs off a little and re-plans after scraping a wall
                for _ in range(int(0.5 / env.dt)):
                    rec.step(-0.3 * robot.max_speed, 0.0, seg.label, imperfect=False)
                route, idx, stuck = self._route(env.pose, goal), 0, 0
        raise TeacherFailed(f"the teacher did not reach {seg.target!r} within "
                            f"{budget * env.dt:.0f} s (at {env.pose[:2].round(3).tolist()})")

    def _route(self, pose: np.ndarray, goal: np.ndarray) -> np.ndarray:
        try:
            return self.planner().route(pose, goal)
        except ValueError as exc:
            raise TeacherFailed(str(exc)) from exc

    def _turn_to(self, heading: float, pace: float, label: str, rec: _Recorder) -> None:
        robot = self.env.robot
        top = pace * robot.max_turn
        for _ in range(int((2 * math.pi / top + 10.0) / self.env.dt)):
            err = _wrap(heading - rec.pose[2])
            if abs(err) < 0.06 and abs(_wrap(heading - self.env.pose[2])) < 0.1:
                return
            w = math.copysign(min(top, max(0.15 * robot.max_turn, 2.0 * abs(err))), err)
            rec.step(0.0, w, label)
        raise TeacherFailed(f"the teacher could not turn to heading {heading:.2f}")

    def _straight(self, seg: Straight, rec: _Recorder) -> None:
        env = self.env
        start = env.pose[:2].copy()
        speed = math.copysign(seg.pace * env.robot.max_speed, seg.distance)
        pushed = None
        if seg.push is not None:
            pushed = next((b for b in env.objects if b.name == seg.push), None)
            if pushed is None:
                raise TeacherFailed(f"cannot push {seg.push!r}: no such object placed")
            x, y, th = env.pose
            rel = np.array(pushed.center) - np.array([x, y])
            gap = float(rel @ np.array([math.cos(th), math.sin(th)]))
        heading = float(env.pose[2])
        for _ in range(int((3.0 * abs(seg.distance) / abs(speed) + 5.0) / env.dt)):
            if np.linalg.norm(env.pose[:2] - start) >= abs(seg.distance):
                return
            # A person driving straight steers back towards the heading they set off
            # with, and their turn error shrinks with the pace (as their speed error
            # does): the full turn-rate error of free driving let a short push swing
            # the parcel off the pile.
            steer = _STRAIGHT_GAIN * _wrap(heading - rec.pose[2])
            rec.step(speed, steer, seg.label, turn_error=seg.pace)
            if pushed is not None:
                x, y, th = env.pose
                pushed = attrs.evolve(pushed, center=(x + gap * math.cos(th),
                                                      y + gap * math.sin(th)), yaw=th)
                env.place_object(pushed)
        raise TeacherFailed(f"the teacher could not drive {seg.distance} m straight")


# -- the behaviors of the papers ------------------------------------------------------------
def apartment_behaviors() -> dict[str, Behavior]:
    """Paper VII's behaviors on :func:`hpsl.worlds.apartment` (SPEC section 6).

    ToTV from areas 2, 4, 5 and 6 to the TV (1); Wake from the bed (3) out to the
    corridor (5); ToKitchen from the hallway room (7), left into the corridor, right
    towards the kitchen, turning around to stop in 2; Serve from 2 clockwise around the
    table, slowly past each chair, through 8 and back to 2, turning to stop. The behaviors
    with a goal (ToTV, ToKitchen, Serve) end standing still there for a second, so
    that stopping at the goal is demonstrated; Wake hands over in the corridor. Serve
    turns to face south before it stops: it starts facing north in the kitchen, and an
    end that looked like its own start (as ToKitchen's end does, by design) would make a
    lap and its start the same situation to a reactive learner (measured in the fake
    world, 10 clamped runs from 2: ending north, half the runs never left; ending east,
    9 of 10 laps but 2 stops; ending south, 9 laps and 8 stops).
    """
    half_pi = math.pi / 2
    return {
        "ToTV": Behavior("ToTV", [GoTo("1", "ToTV"), Wait(1.0, "ToTV")],
                         starts=("2", "4", "5", "6")),
        "Wake": Behavior("Wake", [GoTo("6", "Wake", tolerance=0.3), GoTo("5", "Wake")],
                         starts=("3",)),
        "ToKitchen": Behavior("ToKitchen", [GoTo("6", "ToKitchen", tolerance=0.3),
                                            GoTo("5", "ToKitchen", tolerance=0.3),
                                            GoTo("2", "ToKitchen"),
                                            Turn("ToKitchen", heading=half_pi), Wait(1.0, "ToKitchen")],
                              starts=("7",)),
        "Serve": Behavior("Serve", [GoTo((7.6, 2.3), "Serve", pace=0.3, tolerance=0.3),
                                    GoTo((7.6, 5.6), "Serve", pace=0.25, tolerance=0.3),
                                    GoTo("8", "Serve", pace=0.25, tolerance=0.3),
                                    GoTo((10.4, 5.6), "Serve", pace=0.25, tolerance=0.3),
                                    GoTo((10.4, 2.3), "Serve", pace=0.25, tolerance=0.3),
                                    GoTo("2", "Serve", pace=0.3),
                                    Turn("Serve", heading=-half_pi), Wait(1.0, "Serve")],
                          starts=("2",)),
    }


def apartment_routines() -> dict[str, Behavior]:
    """Two routines made of :func:`apartment_behaviors`, each step labelled with the
    behavior in charge, both from the bed (3) and sharing their first behavior:

    - ``Breakfast``: Wake -> ToKitchen -> Serve -> ToTV (out to the corridor, on to the
      kitchen, the lap round the table, then to the TV);
    - ``News``: Wake -> ToTV (out to the corridor, then straight to the TV).

    At the corridor only the routine says what comes next. ToKitchen starts there
    (its first two legs, hallway room to junction to corridor, are Wake's road already).
    """
    b = apartment_behaviors()
    wake, to_tv, serve = b["Wake"].script, b["ToTV"].script, b["Serve"].script
    to_kitchen = b["ToKitchen"].script[2:]  # from the corridor on
    return {
        "Breakfast": Behavior("Breakfast", [*wake, *to_kitchen, *serve, *to_tv], starts=("3",)),
        "News": Behavior("News", [*wake, *to_tv], starts=("3",)),
    }


#: Footprint of the wooden cylinder of Paper IV (as a box) and where it waits to be loaded.
PARCEL_SIZE = (0.03, 0.03, 0.04)
PARCEL_AT_LOAD = Box("parcel", (0.07, 1.11), PARCEL_SIZE, kind="object")


def corridor_tasks() -> dict[str, Behavior]:
    """Paper IV's skills on :func:`hpsl.worlds.corridor` with a Khepera-like robot.

    Load: up the corridor to the parcel, wait while the teacher loads it (removes it
    from the floor), turn around. Corridor: along the corridor and round the corner
    to the unloading bay. Unload: into the corner, wait while the teacher puts the
    parcel to the robot's right, turn to it, push it about 10 cm, back away and turn to
    go for another. LoadTransportUnload: the three in a row, its step labels naming
    the skill in charge (the responsibility template of Paper V).
    """
    load = (GoTo("load", "load", pace=0.6),
            Wait(1.5, "load"), Remove("parcel", "load"), Wait(1.0, "load"),
            Turn("load", heading=-math.pi / 2))
    corr = (GoTo("start", "corridor", pace=0.6, tolerance=0.03),
            GoTo("turn", "corridor", pace=0.5, tolerance=0.03),
            GoTo((0.85, 0.07), "corridor", pace=0.6, tolerance=0.03))
    unload = (GoTo("unload", "unload", pace=0.5, heading=0.0),
              Wait(1.5, "unload"),
              Place("parcel", PARCEL_SIZE, (0.0, -0.06), "unload"),
              Wait(1.0, "unload"),
              Turn("unload", heading=-math.pi / 2),
              Straight(0.1, "unload", pace=0.4, push="parcel"),
              Straight(-0.05, "unload", pace=0.4),
              Turn("unload", heading=math.pi))
    return {
        "Load": Behavior("Load", load, starts=("start",), objects=(PARCEL_AT_LOAD,)),
        "Corridor": Behavior("Corridor", corr, starts=("back",)),
        "Unload": Behavior("Unload", unload, starts=("east",)),
        "LoadTransportUnload": Behavior("LoadTransportUnload", load + corr + unload,
                                        starts=("start",), objects=(PARCEL_AT_LOAD,)),
    }


def record(env: Any, behaviors: Sequence[Behavior], n: int = 10, seed: int | None = 0,
           imperfection: Imperfection | None = None) -> list[Demonstration]:
    """``n`` demonstrations of each behavior, seeded, in behavior order."""
    teacher = Teacher(env, imperfection=imperfection, seed=seed)
    out: list[Demonstration] = []
    for b in behaviors:
        out.extend(teacher.demonstrations(b, n=n))
    return out
