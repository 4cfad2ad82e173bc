"""Trials: a trained stack driving the robot from one start, judged by a goal, run over any executor.

A :class:`Trial` names everything one closed-loop run needs (a stack file, a world
description, the simulator, a start, a seed, a tick count and a goal); :func:`run_trial`
turns it into a plain JSON-able record. :func:`run_trials` runs many over a
:class:`concurrent.futures.Executor` (a spawn-context process pool by default, one
worker per core) or as Ray tasks, and returns the records in trial order. Workers
build their own worlds (a DART world does not pickle) and cache the stacks they load,
so only the small trial records travel. A record depends on the trial alone: any
worker count and either engine give the same records, bit for bit.

:func:`demonstrate` does the same for the scripted teacher: one task per (behavior,
demonstration index), each seeded from the experiment's seed exactly as
:meth:`hpsl.teacher.Teacher.demonstrations` seeds its own serial run.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import math
import os
import sys
import threading
import time
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import attrs
import numpy as np

from hpsl.layers.messages import UNDECIDED

__all__ = [
    "Goal", "Trial", "UNDECIDED", "STOP_WINDOW", "STOP_DISTANCE", "run_trial", "run_trials",
    "demonstrate", "draw_starts", "make_world", "judge", "context_segments", "map_tasks", "ENGINES",
]

Printer = Callable[[str], None]

ENGINES = ("process", "ray")
SIMS = ("dart", "fake")
#: A trial "stopped at the goal" when the last ``STOP_WINDOW`` ticks moved it less than
#: ``STOP_DISTANCE`` m (path length, so pacing to and fro does not count as standing).
STOP_WINDOW = 40
STOP_DISTANCE = 0.1
#: The dominant context of a tick whose top two responsibilities are this close
#: (:func:`hpsl.layers.messages.dominant_context`, as ``RunResult.dominant``).
UNDECIDED_MARGIN = 1e-6
#: Re-entering the start region counts as an arrival once the robot has been this far
#: (m) from its start position, so wobbling over the edge of the start region is not one.
LEAVE_DISTANCE = 1.0


def _names(value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        return (value,)
    return tuple(str(v) for v in value)


@attrs.frozen
class Goal:
    """Where a trial should end: ``region``, after entering each of ``via`` in order,
    without entering any of ``avoid`` before it.

    Serve's lap from the kitchen is ``Goal("2", via=("8",))``: the robot must leave 2,
    pass the TV side of the table (8) and come back to 2. An *arrival* at a region is
    a tick > 0 at which the robot is in it and was not at the tick before (it entered
    from outside), so a trial that starts in its goal region must leave it and come
    back; re-entering the start region counts only once the robot has been
    ``LEAVE_DISTANCE`` from its start (wobbling over its edge is no arrival).
    """

    region: str = attrs.field(converter=str)
    via: tuple[str, ...] = attrs.field(default=(), converter=_names)
    avoid: tuple[str, ...] = attrs.field(default=(), converter=_names)

    def to_json(self) -> dict[str, Any]:
        return {"region": self.region, "via": list(self.via), "avoid": list(self.avoid)}

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> "Goal":
        return cls(obj["region"], via=obj.get("via", ()), avoid=obj.get("avoid", ()))

    def check(self, description: Any) -> None:
        """Raise ``KeyError`` naming a region the world does not have."""
        for name in (self.region, *self.via, *self.avoid):
            description.region(name)


def _start(value: Any) -> str | tuple[float, float, float]:
    if isinstance(value, str):
        return value
    pose = tuple(float(v) for v in value)
    if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
        raise ValueError(f"a start is an area name or a pose (x, y, yaw), got {value!r}")
    return pose


def _world(value: Any) -> Mapping[str, Any]:
    if callable(getattr(value, "to_json", None)):  # a WorldDescription: send its JSON
        return value.to_json()
    if not isinstance(value, Mapping):
        raise TypeError(f"world must be a WorldDescription or its JSON (a dict), got {type(value).__name__}")
    return value


def _goal(_inst: Any, attr: Any, value: Any) -> None:
    if value is not None and not isinstance(value, Goal):
        raise TypeError(f"goal must be a Goal or None, got {type(value).__name__}")


def _positive(_inst: Any, attr: Any, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{attr.name} must be a positive int, got {value!r}")


def _sim(_inst: Any, attr: Any, value: Any) -> None:
    if value not in SIMS:
        raise ValueError(f"sim must be one of {SIMS}, got {value!r}")


@attrs.frozen(eq=False)
class Trial:
    """One closed-loop run to make and judge.

    Attributes
    ----------
    stack
        Path of a trained stack written by :meth:`hpsl.stack.Stack.save`.
    world
        The world description as JSON (:meth:`WorldDescription.to_json`; a description
        given is stored as its JSON).
    start
        An area (start or region name of the world) or an explicit pose ``(x, y, yaw)``.
    seed
        Seeds the world's sensor noise and the stack's run.
    ticks
        Control steps (20 Hz for the apartment's robot).
    goal
        How the trial is judged; ``None``: only the regions it entered are recorded.
    sim
        ``"dart"`` or ``"fake"``.
    case
        A label the experiment groups trials by (it is copied into the record).
    path_every
        Keep every ``path_every``-th pose of the path in the record.
    """

    stack: str = attrs.field(converter=str)
    world: Mapping[str, Any] = attrs.field(converter=_world)
    start: Any = attrs.field(converter=_start)
    seed: int = attrs.field(converter=int)
    ticks: int = attrs.field(validator=_positive)
    goal: Goal | None = attrs.field(default=None, validator=_goal)
    sim: str = attrs.field(default="dart", validator=_sim)
    case: str = attrs.field(default="", converter=str)
    path_every: int = attrs.field(default=10, validator=_positive)


# ----------------------------------------------------------------------------- worlds

_DESCRIPTIONS: dict[str, Any] = {}  # descriptions are immutable: one cache per process
_LOCAL = threading.local()  # a stack holds the state of the run it is in: one cache per thread


def _description(world: Mapping[str, Any]) -> Any:
    from hpsl.worlds.description import WorldDescription

    key = json.dumps(world, sort_keys=True)
    if key not in _DESCRIPTIONS:
        _DESCRIPTIONS[key] = WorldDescription.from_json(world)
    return _DESCRIPTIONS[key]


def make_world(sim: str, description: Any, seed: int) -> Any:
    """A fresh environment: :class:`~hpsl.worlds.dart.DartWorld` or :class:`~hpsl.worlds.FakeWorld`."""
    if sim == "dart":
        from hpsl.worlds.dart import DartWorld
        return DartWorld(description, seed=seed)
    if sim == "fake":
        from hpsl.worlds import FakeWorld
        return FakeWorld(description, seed=seed)
    raise ValueError(f"sim must be one of {SIMS}, got {sim!r}")


def _stack(path: str) -> Any:
    from hpsl.stack import Stack

    stacks = getattr(_LOCAL, "stacks", None)
    if stacks is None:
        stacks = _LOCAL.stacks = {}
    # keyed by content: a run folder written again holds a new stack under the same name
    key = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    if key not in stacks:
        stacks[key] = Stack.load(path)
    return stacks[key]


# ----------------------------------------------------------------------------- judging

def _float(x: Any) -> float:
    return round(float(x), 4)


def context_segments(responsibility: np.ndarray, contexts: Sequence[str]) -> list[list[Any]]:
    """The dominant context per tick as run-length segments ``[name, first_tick, length]``.

    A tick whose two largest responsibilities lie within 1e-6 of each other is
    ``"undecided"`` (at the start of a run every context has 1/K), as in
    :func:`hpsl.layers.messages.dominant_context`.
    """
    from hpsl.layers.messages import dominant_context

    lam = np.asarray(responsibility, dtype=float)
    if lam.ndim != 2 or lam.shape[1] != len(contexts):
        raise ValueError(f"responsibility {lam.shape} does not fit {len(contexts)} contexts")
    names = [dominant_context(contexts, row, UNDECIDED_MARGIN) for row in lam]
    segments: list[list[Any]] = []
    for t, name in enumerate(names):
        if segments and segments[-1][0] == name:
            segments[-1][2] += 1
        else:
            segments.append([name, t, 1])
    return segments


def _arrivals(inside: Sequence[str | None], poses: np.ndarray) -> list[tuple[int, str]]:
    """(tick, region) for each tick > 0 at which the robot enters a region from outside it
    (it was not in that region at the tick before). Entering the region it started in
    again counts only from the first tick it is more than LEAVE_DISTANCE from its start
    on, so wobbling over the edge of the start region is not an arrival there."""
    away = np.flatnonzero(np.linalg.norm(poses[:, :2] - poses[0, :2], axis=1) > LEAVE_DISTANCE)
    left = int(away[0]) if away.size else len(inside)
    return [(t, r) for t, r in enumerate(inside)
            if t > 0 and r is not None and inside[t - 1] != r and (r != inside[0] or t >= left)]


def judge(description: Any, poses: np.ndarray, goal: Goal | None) -> dict[str, Any]:
    """The region-based part of a record from the run's poses (see :func:`run_trial`)."""
    inside = [description.region_at(float(x), float(y)) for x, y, _ in poses]
    first: dict[str, int] = {}
    for t, r in enumerate(inside):
        if r is not None and r not in first:
            first[r] = t
    arrivals = _arrivals(inside, poses)
    out: dict[str, Any] = {
        "regions": [{"region": r, "tick": t} for r, t in sorted(first.items(), key=lambda kv: kv[1])],
        "arrivals": [{"region": r, "tick": t} for t, r in arrivals],
        "end_region": inside[-1],
    }
    steps = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)
    out["travelled"] = _float(steps.sum())
    out["moved_at_end"] = _float(steps[-STOP_WINDOW:].sum())
    if goal is None:
        out.update(goal_reached=None, goal_tick=None, stopped_at_goal=None)
        return out
    tick, need = None, list(goal.via) + [goal.region]
    for t, r in arrivals:
        if r in goal.avoid:
            break
        if r == need[0]:
            need.pop(0)
            if not need:
                tick = t
                break
    reached = tick is not None
    out["goal_reached"] = reached
    out["goal_tick"] = tick
    out["stopped_at_goal"] = bool(reached and inside[-1] == goal.region
                                  and len(poses) > STOP_WINDOW and steps[-STOP_WINDOW:].sum() < STOP_DISTANCE)
    return out


def run_trial(trial: Trial, sinks: Sequence[Any] = (), result: list | None = None) -> dict[str, Any]:
    """Run one trial and return its record (plain JSON types, no wall time).

    The record holds the trial's own fields (``case``, ``stack`` as the file's name,
    ``sim``, ``start``, ``start_pose``, ``seed``, ``ticks``, ``goal``) and what happened:
    ``regions`` (each region entered, with its first tick; the start region at tick 0),
    ``arrivals`` (every entry into a region from outside it, in order; the start region
    only once the robot has been 1 m from its start; see :class:`Goal`), ``end_region``,
    ``goal_reached`` / ``goal_tick`` (see :class:`Goal`), ``stopped_at_goal`` (the goal
    was reached, the robot is in the goal region at the last tick and moved less than
    0.1 m along its path over the last 40 ticks), ``bumps``, ``coverage`` (share of
    ticks with trust > 0), ``depth`` (the stack's layers), ``travelled`` and ``moved_at_end`` (m), ``contexts`` (the
    dominant context of each context layer as ``[name, first_tick, length]`` segments)
    and ``path`` (every ``path_every``-th pose, and the last).

    ``sinks`` go to :meth:`hpsl.stack.Stack.run` (a rerun recording); when ``result`` is a
    list the :class:`~hpsl.stack.RunResult` is appended to it.
    """
    description = _description(trial.world)
    if trial.goal is not None:
        trial.goal.check(description)
    start_pose = description.resolve_start(trial.start)
    stack = _stack(trial.stack)
    world = make_world(trial.sim, description, trial.seed)
    res = stack.run(world, ticks=trial.ticks, seed=trial.seed, start=trial.start, sinks=sinks)
    if result is not None:
        result.append(res)
    poses = np.asarray(res.poses, dtype=float)
    keep = list(range(0, len(poses), trial.path_every))
    if keep[-1] != len(poses) - 1:
        keep.append(len(poses) - 1)
    record: dict[str, Any] = {
        "case": trial.case,
        "stack": Path(trial.stack).name,
        "sim": trial.sim,
        "start": trial.start if isinstance(trial.start, str) else [_float(v) for v in trial.start],
        "start_pose": [_float(v) for v in start_pose],
        "seed": trial.seed,
        "ticks": trial.ticks,
        "goal": None if trial.goal is None else trial.goal.to_json(),
    }
    record.update(judge(description, poses, trial.goal))
    record["depth"] = len(stack.layers)
    record["bumps"] = int(res.bumps)
    record["coverage"] = _float(np.mean(np.asarray(res.trust) > 0))
    record["contexts"] = {layer: context_segments(lam, res.contexts[layer])
                          for layer, lam in res.responsibility.items()}
    record["path"] = [[_float(v) for v in poses[t]] for t in keep]
    return record


# ----------------------------------------------------------------------------- starts

def _areas(description: Any, region: Any) -> list[Any]:
    from hpsl.worlds.description import Region

    if isinstance(region, (str, Region)):
        region = [region]
    areas = [r if isinstance(r, Region) else description.region(r) for r in region]
    if not areas:
        raise ValueError("draw_starts needs at least one region")
    return areas


def _region_distance(region: Any, x: float, y: float) -> float:
    """Distance (m) from ``(x, y)`` to the rectangle of ``region`` (0 inside)."""
    dx = max(region.min[0] - x, 0.0, x - region.max[0])
    dy = max(region.min[1] - y, 0.0, y - region.max[1])
    return math.hypot(dx, dy)


def draw_starts(description: Any, region: Any, n: int, seed: int, *, heading: float | None = None,
                jitter: float = 0.3, radius: float = 0.3, height: float = 1.0, clearance: float = 0.1,
                exclude: Sequence[str] = (), keep_away: Sequence[tuple[str, float]] = ()
                ) -> list[tuple[float, float, float]]:
    """``n`` start poses drawn uniformly in the free part of ``region``.

    ``region`` is a region name of the world, a :class:`~hpsl.worlds.description.Region`,
    or a sequence of those (drawn uniformly over their union, by area). A point is
    free when a disc of ``radius + clearance`` (the robot's radius, default the
    Kompai-like 0.3 m, and 0.1 m to spare: a robot placed touching a wall turns into it
    and stays stuck) there overlaps no wall or furniture up to ``height``, and it lies
    in none of the regions ``exclude`` and at least ``distance`` (m) from each
    ``(region, distance)`` of ``keep_away``. The heading is uniform in (-pi, pi], or ``heading`` with Gaussian
    ``jitter`` (rad) when given. Same seed, same poses.
    """
    from hpsl.worlds.geometry import BoxSet, disc_overlaps

    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a positive int, got {n!r}")
    if not (radius > 0 and clearance >= 0):
        raise ValueError(f"radius must be > 0 and clearance >= 0, got {radius!r}, {clearance!r}")
    areas = _areas(description, region)
    avoid = [description.region(e) for e in exclude]
    away = [(description.region(name), float(dist)) for name, dist in keep_away]
    sizes = np.array([(a.max[0] - a.min[0]) * (a.max[1] - a.min[1]) for a in areas])
    boxes = BoxSet.of(description.boxes)
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    poses: list[tuple[float, float, float]] = []
    tries = 0
    while len(poses) < n:
        tries += 1
        if tries > 1000 * n:
            raise ValueError(f"{[a.name for a in areas]} have too little free space for {n} starts")
        area = areas[int(rng.choice(len(areas), p=sizes / sizes.sum()))] if len(areas) > 1 else areas[0]
        x, y = rng.uniform(area.min, area.max)
        yaw = rng.uniform(-math.pi, math.pi) if heading is None else heading + rng.normal(0.0, jitter)
        if disc_overlaps(boxes, (x, y), radius + clearance, 0.0, height):
            continue
        if any(a.contains(x, y) for a in avoid):
            continue
        if any(_region_distance(r, x, y) < dist for r, dist in away):
            continue
        poses.append((_float(x), _float(y), _float(math.atan2(math.sin(yaw), math.cos(yaw)))))
    return poses


# ----------------------------------------------------------------------------- executors

def _trial_task(trial: Trial) -> dict[str, Any]:
    return run_trial(trial)


_TEACHERS: dict[tuple, Any] = {}  # the worker's teacher on its world (see _demo_task)


def _demo_task(task: tuple) -> dict[str, Any]:
    """One teacher demonstration in a worker: (sim, world json, behavior, start, seed, world seed)."""
    from hpsl.teacher import Teacher, apartment_behaviors

    sim, world, behavior_name, start, demo_seed, world_seed, behaviors = task
    behavior = (behaviors or apartment_behaviors())[behavior_name]
    # One world and teacher per process and world, reused: a demonstration given its seed
    # does not depend on what the world did before (the teacher clears its objects and
    # reseeds the noise), and building a DART world and a route planner costs 50 ms.
    key = (sim, json.dumps(world, sort_keys=True), world_seed)
    teacher = _TEACHERS.get(key)
    if teacher is None:
        _TEACHERS.clear()
        teacher = _TEACHERS[key] = Teacher(make_world(sim, _description(world), world_seed), seed=world_seed)
    d = teacher.demonstrate(behavior, start=start, seed=demo_seed)
    return {f.name: getattr(d, f.name) for f in attrs.fields(type(d))}  # every field, poses and seed too


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _check_workers(workers: Any) -> int:
    if workers is None:
        return default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive int, got {workers!r}")
    return workers


class _Progress:
    def __init__(self, what: str, total: int, echo: Printer | None, every: int | None):
        self.what, self.total, self.echo = what, total, echo
        self.every = every or max(1, total // 10)
        self.done = 0
        self.t0 = time.perf_counter()

    def tick(self) -> None:
        self.done += 1
        if self.echo is not None and (self.done % self.every == 0 or self.done == self.total):
            self.echo(f"  {self.what} {self.done}/{self.total} done ({time.perf_counter() - self.t0:.1f} s)")
            sys.stdout.flush()


def map_tasks(fn: Callable[[Any], Any], items: Sequence[Any], *, what: str = "tasks",
              executor: Executor | None = None, workers: int | None = None, engine: str = "process",
              progress: Printer | None = print, every: int | None = None) -> list:
    """``[fn(x) for x in items]`` over an executor, a process pool or Ray, in order.

    ``fn`` must be a module-level function (it is sent to the workers by name);
    ``what`` names the tasks in the progress lines.
    """
    items = list(items)
    if not items:
        return []
    return _map(fn, items, executor=executor, workers=workers, engine=engine,
                progress=_Progress(what, len(items), progress, every))


def _map(fn: Callable[[Any], Any], items: list, *, executor: Executor | None, workers: int | None,
         engine: str, progress: _Progress) -> list:
    """``[fn(x) for x in items]`` over the chosen engine, in order, with progress."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if executor is not None and engine != "process":
        raise ValueError("pass either an executor or engine='ray', not both")
    n = _check_workers(workers)
    if engine == "ray":
        return _map_ray(fn, items, n, progress)
    if executor is None and n == 1:
        out = []
        for x in items:  # no pool for one worker: no process start-up in the way
            out.append(fn(x))
            progress.tick()
        return out
    own = executor is None
    if own:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        # spawn: a forked child would inherit DART's and rerun's threads in whatever state
        executor = ProcessPoolExecutor(max_workers=min(n, max(1, len(items))),
                                       mp_context=mp.get_context("spawn"))
    try:
        futures = [executor.submit(fn, x) for x in items]
        from concurrent.futures import as_completed

        for _ in as_completed(futures):
            progress.tick()
        return [f.result() for f in futures]
    finally:
        if own:
            executor.shutdown(wait=True, cancel_futures=True)


def _map_ray(fn: Callable[[Any], Any], items: list, workers: int, progress: _Progress) -> list:
    from hpsl.errors import require

    ray = require("ray", "hpsl[ray]", "running trials as Ray tasks")
    if not ray.is_initialized():
        # RAY_ADDRESS set: join that cluster; otherwise a local one with `workers` CPUs. It stays
        # up for the next phase of the experiment (starting one takes seconds) until exit.
        address = os.environ.get("RAY_ADDRESS")
        kwargs: dict[str, Any] = {"address": address} if address else {"num_cpus": workers}
        ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
        atexit.register(ray.shutdown)
    task = ray.remote(fn)
    refs = [task.remote(x) for x in items]
    pending = list(refs)
    while pending:
        _, pending = ray.wait(pending, num_returns=1)
        progress.tick()
    return ray.get(refs)


def run_trials(trials: Iterable[Trial], executor: Executor | None = None, workers: int | None = None,
               engine: str = "process", progress: Printer | None = print,
               every: int | None = None) -> list[dict[str, Any]]:
    """Run ``trials`` and return their records in trial order.

    Parameters
    ----------
    executor
        Any :class:`concurrent.futures.Executor` (it must be able to send a
        :class:`Trial` to its workers; a process pool pickles it). Default: a process
        pool in the ``spawn`` context with ``workers`` processes; ``workers=1`` runs the
        trials here, one after the other.
    workers
        Default: one per core.
    engine
        ``"process"`` (the executor) or ``"ray"``: Ray tasks, on the cluster named by
        ``RAY_ADDRESS`` or a local one started with ``workers`` CPUs (needs ``hpsl[ray]``);
        a Ray started here stays up until the process exits (or ``ray.shutdown()``), and
        one already initialized is used as it is.
    progress
        Called with one line every ``every`` finished trials (default a tenth), with
        the elapsed time; ``None`` for silence.
    """
    items = list(trials)
    for t in items:
        if not isinstance(t, Trial):
            raise TypeError(f"run_trials takes Trial records, got {type(t).__name__}")
        if not Path(t.stack).is_file():
            raise FileNotFoundError(f"no stack file {t.stack}")
    if not items:
        return []
    return _map(_trial_task, items, executor=executor, workers=workers, engine=engine,
                progress=_Progress("trials", len(items), progress, every))


def demonstrate(behaviors: Mapping[str, Any], n: int, *, seed: int, sim: str = "dart",
                world: Mapping[str, Any] | None = None, executor: Executor | None = None,
                workers: int | None = None, engine: str = "process",
                progress: Printer | None = print) -> list[Any]:
    """``n`` teacher demonstrations of each behavior, one task per demonstration.

    Demonstration ``k`` of the ``b``-th behavior has the seed
    ``SeedSequence(seed).spawn(...)[b * n + k]``, exactly what one
    ``Teacher(world, seed=seed)`` calling ``demonstrations(behavior, n)`` for each behavior
    in turn gives it, so the result is the serial one and does not depend on the
    worker count. Each task builds its own world (seeded with ``seed``) and teacher.
    ``behaviors`` are the :func:`hpsl.teacher.apartment_behaviors` by default names
    (sent by name to the workers when they are those); the world defaults to the apartment.
    """
    from hpsl.demos import Demonstration
    from hpsl.teacher import apartment_behaviors
    from hpsl.worlds.builtin import apartment

    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a positive int, got {n!r}")
    world = apartment().to_json() if world is None else world
    builtin = apartment_behaviors()
    send = None if all(k in builtin and builtin[k] == v for k, v in behaviors.items()) else dict(behaviors)
    children = np.random.SeedSequence(seed).spawn(len(behaviors) * n)
    tasks = []
    for b, (name, behavior) in enumerate(behaviors.items()):
        for k in range(n):
            demo_seed = int(children[b * n + k].generate_state(1)[0])
            start = behavior.starts[k % len(behavior.starts)]
            tasks.append((sim, world, name, start, demo_seed, seed, send))
    raw = _map(_demo_task, tasks, executor=executor, workers=workers, engine=engine,
               progress=_Progress("demonstrations", len(tasks), progress, None))
    return [Demonstration(**r) for r in raw]
