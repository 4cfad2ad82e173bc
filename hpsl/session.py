"""Running a stack a tick at a time: a :class:`Session` owns one run of a :class:`hpsl.Stack`.

:meth:`hpsl.Stack.start` begins a run whose loop is someone else's (a robot driver, a
simulator of your own, a Gymnasium loop): each :meth:`Session.step` takes one
sensory-motor event and returns the command the stack decided::

    with stack.start(layout=world.layout, dt=world.dt, seed=0) as session:
        event = world.reset(seed=0)
        for _ in range(200):
            command = session.step(event, pose=world.pose)
            event = world.step(command)
        result = session.result()          # the same RunResult as Stack.run gives

:meth:`hpsl.Stack.run` is exactly this loop over a source (one code path: a run by hand
and ``Stack.run`` on the same source and seed are the same run, bit for bit). The stack
keeps the layers' states and the bus, the session the run's bookkeeping: the tick, the
sinks, what the run keeps (:class:`RunResult`, :class:`RunSummary`) and the last tick's
state (:attr:`Session.last`, a :class:`Tick`). A stack runs one session at a time:
starting another (or calling ``Stack.run``) closes the one before.
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Mapping, Sequence

import attrs
import numpy as np

from hpsl.bus import Bus, LayerError, Message, MessageSink, Topic, as_input
from hpsl.errors import HpslError
from hpsl.layers.base import RunInfo
from hpsl.layers.messages import LaserScan, Responsibility, RobotEvent, RobotPose

__all__ = ["KEEPS", "RunResult", "RunSummary", "Session", "SessionError", "Tick"]


class SessionError(HpslError, RuntimeError):
    """A session that cannot step: its stack is untrained, or the session is closed, has
    failed, or was superseded by a later run of the same stack."""


@attrs.frozen(eq=False)
class Tick:
    """The state of a stack after one tick of a :class:`Session`, as :meth:`hpsl.Stack.run` records it.

    Attributes
    ----------
    tick
        The tick's number (0 for the first).
    time
        Simulation time (s) of the tick's event.
    event
        The event stepped, ``(u_{t-1}, y_t)``.
    command
        The command decided at this tick (what :meth:`Session.step` returned), ``None``
        when the stack sends none.
    chosen
        Which module's command was sent (the arbiter's choice, e.g. ``"inverse"`` or
        ``"fallback"``); ``""`` when the command's publisher does not say, ``None``
        without a command.
    trust
        Trust of the observation layer's prediction (0: it had none).
    prediction
        The predicted next event ``ê_{t+1}``, ``None`` without a prediction.
    responsibility
        Context layer name to its ``λ`` over :attr:`contexts`.
    contexts
        Context layer name to its context names.
    dominant
        Context layer name to its dominant context (``"undecided"`` on a tie), as
        :meth:`RunResult.dominant` has it.
    pose
        The robot's pose ``(x, y, θ)`` when one was given, else ``None``.
    bumped
        Whether the robot bumped into something at this tick.
    messages
        Topic name to the latest message on it: this tick's, or a slower layer's from
        the last tick it ran (``message.tick`` says which).
    """

    tick: int
    time: float
    event: np.ndarray
    command: np.ndarray | None
    chosen: str | None
    trust: float
    prediction: np.ndarray | None
    responsibility: Mapping[str, np.ndarray]
    contexts: Mapping[str, tuple[str, ...]]
    dominant: Mapping[str, str]
    pose: np.ndarray | None
    bumped: bool
    messages: Mapping[str, Message]


def _real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def check_info(layout: Any, dt: Any, laser_angles: Any) -> None:
    """``ValueError``/``TypeError`` for a run description that cannot be right."""
    if layout is not None and not (isinstance(getattr(layout, "dim", None), int)
                                   and isinstance(getattr(layout, "names", None), (tuple, list))):
        raise TypeError(f"layout must be an hpsl.robots.EventLayout (or None), got {type(layout).__name__}")
    if dt is not None and not (_real(dt) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds (or None), got {dt!r}")
    if laser_angles is not None:
        angles = np.asarray(laser_angles)
        if angles.dtype.kind not in "iuf" or angles.ndim != 1 or not np.all(np.isfinite(angles)):
            raise ValueError(f"laser_angles must be a 1-D array of finite angles (rad), got {laser_angles!r}")


class Session:
    """One run of a stack, stepped by the caller: an event in, the command out.

    Made by :meth:`hpsl.Stack.start` (see there for the parameters), which resets the
    stack's states (reseeded with ``seed``), starts every node and sink; a context
    manager (``with stack.start() as session``) closes it.

    Attributes
    ----------
    stack
        The stack this session runs.
    keep
        ``"all"`` or ``"summary"`` (see :meth:`result`).
    layout
        The events' :class:`hpsl.robots.EventLayout`, or ``None``.
    """

    def __init__(self, stack: Any, *, seed: int | None = None, sinks: Sequence[MessageSink] = (),
                 keep: str = "all", layout: Any = None, dt: float | None = None, laser_angles: Any = None,
                 world: Any = None):
        if keep not in KEEPS:
            raise ValueError(f"keep must be one of {KEEPS}, got {keep!r}")
        if seed is not None and not (isinstance(seed, numbers.Integral) and not isinstance(seed, (bool, np.bool_))
                                     and seed >= 0):
            raise ValueError(f"seed must be a non-negative int or None, got {seed!r}")
        check_info(layout, dt, laser_angles)
        sinks = list(sinks)
        for sink in sinks:
            if not callable(getattr(sink, "on_message", None)):
                raise TypeError(f"{sink!r} is not a sink (it has no on_message(topic, message))")
        untrained = [name for name, state in stack._states.items() if getattr(state, "trained", True) is False]
        if untrained:
            which = "" if len(untrained) == len(stack._states) else f" (untrained: {', '.join(map(repr, untrained))})"
            raise SessionError(f"the stack has not been trained{which}; call stack.train(demonstrations) first "
                               "or Stack.load a trained stack")
        self.stack = stack
        self.keep = keep
        self.layout = layout
        self._closed: str | None = None  # why it cannot step any more
        self._tick = 0
        self._final: dict[str, Message] | None = None
        self._last: Tick | None = None
        # one session at a time: the states and the bus are the stack's. The stack holds the
        # open one, so that one left unclosed still has its sinks closed when the next starts.
        previous = stack._session
        if previous is not None and previous._closed is None:
            previous._close("superseded: a later stack.start() or stack.run() of the same stack took over its states")
        info = RunInfo(layout=layout, dt=dt, laser_angles=laser_angles, world=world, wiring_dot=stack.to_dot())
        self.info = info
        stack.reset(seed)
        for node in stack.nodes:
            node.start(stack._states[node.name], info)
        bus = stack.bus
        bus.clear()  # messages and sinks belong to one run
        for sink in sinks:
            bus.add_sink(sink)
            if callable(getattr(sink, "start", None)):
                try:
                    sink.start(info)
                except Exception as exc:  # as for on_message: report, disable, run on
                    bus.disable_sink(sink, exc)
        self._bus = bus
        self._collector = _Collector(stack, keep == "all", info.world)
        self._beams = _laser_dims(layout, info.laser_angles)
        self._dim = None if layout is None else layout.dim
        self._dt = info.dt or 1.0
        self._order = [stack[name] for name in stack.wiring.order if name != stack.source.name]
        self._declared = {node.name: {t.name: t for t in node.outputs} for node in self._order}
        self._reads = {node.name: [(i.topic.name, i.delayed) for i in map(as_input, node.inputs)]
                       for node in self._order}
        stack._session = self

    # ------------------------------------------------------------------ stepping
    @property
    def tick(self) -> int:
        """Ticks stepped so far (the number the next tick will have)."""
        return self._tick

    @property
    def closed(self) -> bool:
        """Whether the session can step no more (closed, failed or superseded)."""
        return self._closed is not None

    def check_event(self, event: Any) -> np.ndarray:
        """``event`` as a float vector, or ``TypeError``/``ValueError`` saying what is wrong with it.

        An event is one 1-D vector of real numbers, ``D`` long (the layout's ``dim``; without a
        layout, as long as the first event of the session), all finite.
        """
        arr = np.asarray(event)
        if arr.dtype.kind not in "iuf":
            raise TypeError(f"an event is a vector of real numbers, got {type(event).__name__} of dtype {arr.dtype}")
        dim = self._dim
        if arr.ndim != 1 or (dim is not None and arr.shape[0] != dim) or arr.size == 0:
            want = f"{dim} numbers" if dim is not None else "numbers"
            names = self.layout.names if self.layout is not None else None
            where = (f" (the layout: {', '.join(names[:3])}{', ...' if len(names) > 3 else ''})"
                     if names is not None else " (as long as the session's first event)" if dim is not None else "")
            raise ValueError(f"an event is a 1-D vector of {want}{where}, got shape {arr.shape}")
        arr = np.asarray(arr, dtype=float)
        if not np.all(np.isfinite(arr)):
            bad = np.flatnonzero(~np.isfinite(arr))
            raise ValueError(f"the event holds NaN or inf at index {', '.join(map(str, bad[:5]))}"
                             f"{', ...' if len(bad) > 5 else ''}")
        return arr

    def step(self, event: Any, *, pose: Any = None, bumped: bool = False, time: float | None = None
             ) -> np.ndarray | None:
        """Run one tick on ``event`` and return the command the stack decided.

        Parameters
        ----------
        event
            The sensory-motor event ``(u_{t-1}, y_t)``: the action applied since the last
            tick, then the observation it led to (the layout's ``names``), as an
            :class:`hpsl.robots.Environment`'s ``reset``/``step`` return it.
        pose
            The robot's pose ``(x, y, θ)``, for the path, the regions and the viewer
            (``None``: no pose this tick).
        bumped
            The robot bumped into something (counted in :attr:`RunResult.bumps`).
        time
            Simulation time (s) of the event; default ``tick · dt``.

        Returns
        -------
        numpy.ndarray or None
            The command to apply until the next tick (read-only; ``None`` when the stack
            sends none: no command topic, or nothing decided yet). The rest of the tick's
            state is :attr:`last`.

        Raises
        ------
        TypeError, ValueError
            A bad event, pose or time; nothing ran, the session can step on.
        SessionError
            The session is closed, failed or superseded.
        hpsl.bus.LayerError
            A node failed (the message names it and the tick); the session is then closed.
        """
        if self._closed is not None:
            raise SessionError(f"this session cannot step: it is {self._closed} (after {self._tick} ticks); "
                               "start a new one with stack.start()")
        arr = self.check_event(event)
        if pose is not None:
            pose_arr = np.asarray(pose)
            if pose_arr.dtype.kind not in "iuf" or pose_arr.shape != (3,) or not np.all(np.isfinite(pose_arr)):
                raise ValueError(f"pose must be 3 finite numbers (x, y, θ) or None, got {pose!r}")
        if time is not None and not (_real(time) and math.isfinite(time)):
            raise ValueError(f"time must be a finite number of seconds or None, got {time!r}")
        return self._advance(arr, pose, bumped, time)

    def _advance(self, arr: np.ndarray, pose: Any, bumped: bool, time: float | None) -> np.ndarray | None:
        """The tick itself, on a checked event (:meth:`step`; :meth:`hpsl.Stack.run` checks its
        source's event with :meth:`check_event` and comes here directly)."""
        if self._closed is not None:
            raise SessionError(f"this session cannot step: it is {self._closed} (after {self._tick} ticks); "
                               "start a new one with stack.start()")
        tick = self._tick
        bus, stack = self._bus, self.stack
        if self._dim is None:
            self._dim = arr.shape[0]
        self._last = None
        try:
            self._publish_source(tick, arr, pose, bumped, time)
            for node in self._order:
                if tick % node.period:
                    continue
                inputs = {name: bus.read(name, delayed=late) for name, late in self._reads[node.name]}
                try:
                    out = node.step(stack._states[node.name], tick, inputs)
                except Exception as exc:
                    raise LayerError(
                        f"{node.name!r} ({type(node).__name__}) failed at tick {tick}: "
                        f"{type(exc).__name__}: {exc}") from exc
                self._publish_outputs(node, self._declared[node.name], tick, out)
            self._collector.take(tick, bus)
        except BaseException as exc:
            self._close(f"failed at tick {tick} ({type(exc).__name__}: {exc})")
            raise
        bus.end_tick()
        self._tick = tick + 1
        if stack.command_topic is None:
            return None
        command = bus.read(stack.command_topic)
        return None if command is None else command.command

    def _publish_source(self, tick: int, event: np.ndarray, pose: Any, bumped: bool, time: float | None) -> None:
        bus, source = self._bus, self.stack.source
        name = source.name
        t = float(tick * self._dt if time is None else time)
        bus.publish(source.event_topic, RobotEvent(tick=tick, source=name, event=event, time=t))
        if pose is not None:
            bus.publish(source.pose_topic, RobotPose(tick=tick, source=name, pose=pose, bumped=bool(bumped)))
        if self._beams is not None:
            bus.publish(source.scan_topic, LaserScan(tick=tick, source=name, ranges=event[self._beams],
                                                     angles=self.info.laser_angles))

    def _publish_outputs(self, node: Any, declared: Mapping[str, Topic], tick: int, out: Any) -> None:
        bus = self._bus
        if not isinstance(out, Mapping):
            raise LayerError(f"{node.name!r} returned {type(out).__name__} from step(); expected a mapping topic -> message")
        for topic, message in out.items():
            if topic not in declared:
                raise LayerError(f"{node.name!r} published on {topic!r}, which it did not declare (declared: {sorted(declared)})")
            if not isinstance(message, Message) or message.tick != tick or message.source != node.name:
                raise LayerError(
                    f"{node.name!r} published {message!r} on {topic!r}: a message must carry tick={tick} "
                    f"and source={node.name!r}")
            try:
                bus.publish(declared[topic], message)
            except TypeError as exc:
                raise LayerError(f"{node.name!r}: {exc}") from exc

    # ------------------------------------------------------------------ what the run did
    def _messages(self) -> dict[str, Message]:
        """The last completed tick's messages (what delayed readers see next tick)."""
        if self._final is not None:
            return self._final
        bus = self._bus
        return {name: m for name in bus.topics if (m := bus.read(name, delayed=True)) is not None}

    @property
    def last(self) -> Tick:
        """The state after the last tick stepped (a :class:`Tick`), also once the session is closed.

        Raises
        ------
        SessionError
            No tick has been stepped yet.
        """
        if self._last is not None:
            return self._last
        if self._tick == 0:
            raise SessionError("no tick has been stepped yet: session.last needs a session.step(event) first")
        from hpsl.layers.messages import dominant_context

        messages = self._messages()
        stack, collector = self.stack, self._collector
        event = messages[stack.source.event_topic.name]
        prediction = messages.get(collector.prediction) if collector.prediction is not None else None
        command = messages.get(stack.command_topic) if stack.command_topic is not None else None
        pose = messages.get(stack.source.pose_topic.name)
        lam = {layer: m for layer, topic in collector.contexts.items() if (m := messages.get(topic)) is not None}
        self._last = Tick(
            tick=self._tick - 1, time=event.time, event=event.event,
            command=None if command is None else command.command,
            chosen=None if command is None else command.chosen,
            trust=0.0 if prediction is None else float(prediction.trust),
            prediction=None if prediction is None else prediction.event,
            responsibility={k: m.lam for k, m in lam.items()}, contexts={k: m.contexts for k, m in lam.items()},
            dominant={k: dominant_context(m.contexts, m.lam) for k, m in lam.items()},
            pose=None if pose is None or pose.tick != self._tick - 1 else pose.pose,
            bumped=bool(pose is not None and pose.tick == self._tick - 1 and pose.bumped),
            messages=messages)
        return self._last

    def result(self) -> "RunResult":
        """What the run did so far, as :meth:`hpsl.Stack.run` returns it (the session may go on).

        With ``keep="all"`` every tick's event, trust, command, ``λ`` and pose; with
        ``keep="summary"`` only the :class:`RunSummary`, whose memory does not grow with
        the run. Raises :class:`SessionError` before the first tick.
        """
        if self._tick == 0:
            raise SessionError("no tick has been stepped yet: a result needs at least one session.step(event)")
        return self._collector.result()

    # ------------------------------------------------------------------ ending
    def close(self) -> None:
        """End the run: close the sinks (a file sink writes out what it holds). Closing twice is fine."""
        if self._closed is None:
            self._close("closed")

    def _close(self, why: str) -> None:
        if self._closed is not None:
            return
        self._closed = why
        if self._tick:
            # the last completed tick (also when one failed half way), readable as session.last
            # after the bus has moved on to another run
            self._final = self._messages()
        if self.stack._session is self:
            self.stack._session = None  # a closed session is the caller's to keep or drop
        self._bus.close_sinks()

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "open" if self._closed is None else self._closed.split(" (")[0].split(":")[0]
        return f"Session(tick={self._tick}, keep={self.keep!r}, {state})"


#: What :meth:`hpsl.Stack.run` and a :class:`Session` keep: every tick (``"all"``) or only a :class:`RunSummary`.
KEEPS = ("all", "summary")
#: A :class:`RunSummary`'s path holds every ``SUMMARY_PATH_EVERY``-th pose (and the last),
#: every other one of those once it holds ``SUMMARY_PATH_POINTS``, and so on: at most
#: that many poses however long the run.
SUMMARY_PATH_EVERY = 20
SUMMARY_PATH_POINTS = 500



def _segments(value: Any) -> tuple[tuple[Any, int, int], ...]:
    return tuple((v, int(first), int(length)) for v, first, length in value)


@attrs.frozen(eq=False)
class RunSummary:
    """What a run did, in memory that does not grow with its length.

    :meth:`Stack.run` streams it in both of its ``keep`` modes; with
    ``keep="summary"`` it is all the result holds. Runs of equal values are kept as
    segments ``(value, first tick, number of ticks)``, so a million-tick run that
    changes context a few hundred times keeps a few hundred entries, and the path is
    thinned to at most ``SUMMARY_PATH_POINTS`` poses: the summary grows with the
    number of changes (region entries, context switches), not with the ticks.

    Attributes
    ----------
    ticks
        Ticks run.
    bumps
        Ticks at which the robot bumped into something.
    coverage
        Share of ticks with trust > 0 (the observation layer had a prediction).
    mean_trust
        Mean trust of the observation layer's prediction (0 without one).
    travelled
        Length (m) of the robot's path, 0 without poses.
    first_pose, last_pose
        The robot's pose at the first and the last tick (``None`` without poses).
    path
        ``(n, 3)`` every :data:`SUMMARY_PATH_EVERY`-th pose and the last, or ``None``;
        in a run of more than ``SUMMARY_PATH_POINTS`` such poses, every ``2^j``-th of
        them (``path_every`` says which ticks), so it never holds more.
    path_every
        The ticks ``path`` holds are the multiples of this (and the last tick).
    regions
        Segments of the named region of the world the robot is in (``None``: none),
        for a source with a world description; empty otherwise.
    dominant
        Context layer name to the segments of its dominant context
        (:func:`hpsl.layers.messages.dominant_context`, as :meth:`RunResult.dominant`).
    """

    ticks: int
    bumps: int
    coverage: float
    mean_trust: float
    travelled: float
    first_pose: np.ndarray | None
    last_pose: np.ndarray | None
    path: np.ndarray | None
    path_every: int
    regions: tuple[tuple[str | None, int, int], ...] = attrs.field(converter=_segments)
    dominant: Mapping[str, tuple[tuple[str, int, int], ...]] = attrs.field(
        converter=lambda d: {k: _segments(v) for k, v in d.items()})

    def visited(self) -> list[str]:
        """Named regions entered, in order (the start region first), no repeats in a row."""
        seen: list[str] = []
        for region, _first, _n in self.regions:
            if region is not None and (not seen or seen[-1] != region):
                seen.append(region)
        return seen

    def end_region(self) -> str | None:
        """The region the robot is in at the last tick."""
        return self.regions[-1][0] if self.regions else None

    def most_dominant(self, layer: str) -> str:
        """The context of ``layer`` dominant on the most ticks (the first such one on a tie)."""
        ticks: dict[str, int] = {}
        for name, _first, n in self.dominant[layer]:
            ticks[name] = ticks.get(name, 0) + n
        return max(ticks, key=lambda k: ticks[k])


@attrs.frozen(eq=False)
class RunResult:
    """What a run produced: one row per tick (``keep="all"``), and a :class:`RunSummary`.

    Attributes
    ----------
    events
        (ticks, D) observed events.
    trust
        (ticks,) trust of the observation layer's prediction.
    commands
        (ticks, n_action) commands sent, or ``None`` without a command topic.
    responsibility
        Context layer name to (ticks, K) ``λ``.
    contexts
        Context layer name to its context names (the columns of ``responsibility``).
    poses
        (ticks, 3) robot poses, or ``None`` when the source has none.
    bumps
        Number of ticks at which the robot bumped into something.
    summary
        The run's :class:`RunSummary`. With ``keep="summary"`` it is all there is:
        ``events``, ``trust`` and ``poses`` are ``None``, ``commands`` too, and
        ``responsibility`` is empty.
    """

    events: np.ndarray | None
    trust: np.ndarray | None
    commands: np.ndarray | None
    responsibility: Mapping[str, np.ndarray]
    contexts: Mapping[str, tuple[str, ...]]
    poses: np.ndarray | None
    bumps: int
    summary: RunSummary | None = None

    def dominant(self, layer: str) -> list[str]:
        """The dominant context of ``layer`` at each tick (``"undecided"`` where the top two tie)."""
        from hpsl.layers.messages import dominant_context

        if self.events is None and self.summary is not None:  # keep="summary": expand its segments
            return [name for name, _first, n in self.summary.dominant[layer] for _ in range(n)]
        names = self.contexts[layer]
        return [dominant_context(names, lam) for lam in self.responsibility[layer]]



def _laser_dims(layout: Any, angles: Any) -> np.ndarray | None:
    if layout is None or angles is None:
        return None
    beams = np.array([i for i, n in enumerate(layout.names) if n.startswith("laser")], dtype=int)
    return beams if len(beams) == len(np.atleast_1d(angles)) and len(beams) else None


class _RunLength:
    """Segments ``[value, first tick, ticks]`` of a per-tick value, grown on change only."""

    def __init__(self) -> None:
        self.segments: list[list[Any]] = []

    def add(self, tick: int, value: Any) -> None:
        if self.segments and self.segments[-1][0] == value:
            self.segments[-1][2] += 1
        else:
            self.segments.append([value, tick, 1])


class _Collector:
    """Keeps the per-tick figures of :class:`RunResult` (when ``keep_all``) and streams its
    :class:`RunSummary` (reads the bus after each tick)."""

    def __init__(self, stack: Any, keep_all: bool = True, world: Any = None):
        self.stack = stack
        self.keep_all = keep_all
        self.world = world if callable(getattr(world, "region_at", None)) else None
        self.event_topic = stack.source.event_topic.name
        self.pose_topic = stack.source.pose_topic.name
        self.prediction = next((t.name for n in stack.layers for t in n.outputs if t.name.endswith("/prediction")), None)
        # layer name -> its Responsibility topic
        self.contexts = {n.name: t.name for n in stack.layers for t in n.outputs if t.message_type is Responsibility}
        self.events: list[np.ndarray] = []
        self.trust: list[float] = []
        self.commands: list[np.ndarray] = []
        self.lam: dict[str, list[np.ndarray]] = {c: [] for c in self.contexts}
        self.names: dict[str, tuple[str, ...]] = {}
        self.poses: list[np.ndarray] = []
        self.bumps = 0
        # the summary, streamed
        self.n = 0
        self.trust_sum = 0.0
        self.trusted = 0
        self.travelled = 0.0
        self.first_pose: np.ndarray | None = None
        self.last_pose: np.ndarray | None = None
        self.path: list[np.ndarray] = []
        self.path_every = SUMMARY_PATH_EVERY
        self.regions = _RunLength()
        self.dominant = {c: _RunLength() for c in self.contexts}

    def take(self, tick: int, bus: Bus) -> None:
        from hpsl.layers.messages import dominant_context

        self.n += 1
        if self.keep_all:
            self.events.append(bus.read(self.event_topic).event)
        trust = 0.0  # no prediction: trust 0
        if self.prediction is not None and (p := bus.read(self.prediction)) is not None:
            trust = float(p.trust)
            self.trust_sum += trust
            self.trusted += trust > 0
        if self.keep_all:
            self.trust.append(trust)
        if self.keep_all and self.stack.command_topic and (c := bus.read(self.stack.command_topic)) is not None:
            self.commands.append(c.command)
        pose = bus.read(self.pose_topic)
        if pose is not None:
            xy = np.array(pose.pose, dtype=float)
            if self.keep_all:
                self.poses.append(pose.pose)
            self.bumps += int(pose.bumped)
            if self.last_pose is None:
                self.first_pose = xy
            else:
                self.travelled += float(np.hypot(xy[0] - self.last_pose[0], xy[1] - self.last_pose[1]))
            self.last_pose = xy
            if tick % self.path_every == 0:
                self.path.append(xy)
                if len(self.path) >= SUMMARY_PATH_POINTS:  # thin out: memory stays bounded
                    self.path = self.path[::2]
                    self.path_every *= 2
            if self.world is not None:
                self.regions.add(tick, self.world.region_at(float(xy[0]), float(xy[1])))
        for name, topic in self.contexts.items():
            msg = bus.read(topic)
            if msg is not None:
                if self.keep_all:
                    self.lam[name].append(msg.lam)
                self.names[name] = msg.contexts
                self.dominant[name].add(tick, dominant_context(msg.contexts, msg.lam))

    def summary(self) -> RunSummary:
        path = list(self.path)
        if self.last_pose is not None and (not path or path[-1] is not self.last_pose):
            path.append(self.last_pose)
        n = max(self.n, 1)
        return RunSummary(ticks=self.n, bumps=self.bumps, coverage=self.trusted / n,
                          mean_trust=self.trust_sum / n, travelled=self.travelled,
                          first_pose=self.first_pose, last_pose=self.last_pose,
                          path=np.array(path) if path else None, path_every=self.path_every,
                          regions=self.regions.segments,
                          dominant={k: v.segments for k, v in self.dominant.items() if v.segments})

    def result(self) -> RunResult:
        summary = self.summary()
        if not self.keep_all:
            return RunResult(events=None, trust=None, commands=None, responsibility={},
                             contexts=dict(self.names), poses=None, bumps=self.bumps, summary=summary)
        return RunResult(
            events=np.array(self.events), trust=np.array(self.trust, dtype=float),
            commands=np.array(self.commands) if self.commands else None,
            responsibility={k: np.array(v) for k, v in self.lam.items() if v},
            contexts=dict(self.names),
            poses=np.array(self.poses) if self.poses else None, bumps=self.bumps, summary=summary)
