"""A bus sink that streams a run to rerun: a live viewer or an ``.rrd`` file.

Everything goes on two timelines, ``tick`` (sequence) and ``sim_time`` (seconds of
simulated time). Entities:

``event/<dim>/observed``, ``event/<dim>/predicted``
    The observed event ``e_t`` and the prediction of it made at ``t-1``, per
    dimension (named by the source's :class:`~hpsl.robots.EventLayout`).
``prediction/error``, ``prediction/trust``, ``prediction/hypothesis``, ``library/size``
    From the observation layer.
``match/<layer>/<context>``, ``responsibility/<layer>/<context>``
    Bottom-up matches and ``λ`` per context; ``responsibility/<layer>/dominant``
    is a text event each time the dominant context (or the predicted next one) changes.
``state/<layer>``, ``state/driving``
    State lanes: the dominant context of each layer and the module that drives, with
    fixed colours (a static ``StateConfiguration``): a context in the colour of its
    ``λ`` and match lines (:mod:`hpsl.viz.colors`).
``command/<module>/<dim>``, ``command/<module>/chosen``, ``forward/<module>/error``
    Commands, the arbiter's choice when it changes, the forward model's RMS miss.
``world/robot``, ``world/heading``, ``world/path``, ``world/scan``, ``world/bumps``
    With a robot: pose, heading arrow, the path so far, the laser scan (world
    frame) and bumps, in a 2D view. ``world/path`` holds one strip per batch (the
    poses new since the previous batch, joined to it by its last point); the
    default blueprint shows all strips whatever the time cursor (the whole path).

Scalars and points are buffered and sent with ``send_columns`` every
``flush_every`` ticks and at :meth:`close`; only the rare text events are logged
row by row. The sink holds its own :class:`rerun.RecordingStream`, never the
global recording. Messages of other classes are logged generically: every
numeric attrs field as a scalar under ``<topic>/<field>``.

rerun is imported when a sink is created, not when hpsl is imported.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import attrs
import numpy as np

from hpsl.bus import Message, Topic
from hpsl.viz import colors as _colors
from hpsl.errors import require
from hpsl.layers.base import RunInfo
from hpsl.layers.messages import (UNDECIDED, Command, ContextMatch, EventPrediction, ExpectedObservation,
                                  LaserScan, Responsibility, RobotEvent, RobotPose)

__all__ = ["RerunSink", "default_blueprint", "log_map"]


def _rerun() -> Any:
    return require("rerun", "rerun-sdk", "streaming a run to rerun")


#: One fixed colour per context, in the order a sink first meets the context names: the same
#: behavior has the same colour in the responsibility and match plots and the state lanes.
PALETTE = _colors.PALETTE


_BLUEPRINT_STREAMS: dict[str, Any] = {}
_BLUEPRINT_LOCK = __import__("threading").Lock()


def _send_blueprint(recording: Any, blueprint: Any) -> None:
    """Send ``blueprint`` as ``recording``'s default layout.

    rerun-sdk's ``send_blueprint`` makes a new blueprint stream at every call, and a
    stream made from Python is never freed (its two threads keep running): about
    1.5 MB per sink over a sweep (``benchmarks/bench_sink_memory.py``). So one blueprint
    stream per application id is kept and reused; if this rerun-sdk lacks the calls
    that needs, the public ``send_blueprint`` is used.
    """
    try:
        import rerun_bindings as bindings
        from rerun.recording_stream import RecordingStream, get_application_id

        app = get_application_id(recording=recording)
        with _BLUEPRINT_LOCK:
            stream = _BLUEPRINT_STREAMS.get(app)
            if stream is None:
                stream = RecordingStream._from_native(bindings.new_blueprint(
                    application_id=app, make_default=False, make_thread_default=False, default_enabled=True))
                _BLUEPRINT_STREAMS[app] = stream
            memory = stream.memory_recording()
            stream.set_time("blueprint", sequence=0)
            blueprint.to_blueprint()._log_to_stream(stream)
            bindings.send_blueprint(memory.storage, True, True, recording=recording.to_native())
    except (ImportError, AttributeError, TypeError):
        recording.send_blueprint(blueprint, make_active=True, make_default=True)


def default_blueprint(action_names: tuple[str, ...] | None = None) -> Any:
    """The default layout: "which behavior and why" at a glance.

    Left: the map (walls, areas, the robot with its heading, laser scan and path), the
    context changes as text, the stack's wiring as a graph. Right, top down: the dominant
    context of each layer and the module that drives, as state lanes; ``λ`` per context
    beside the bottom-up match per context (the evidence λ is computed from), both on
    [0, 1] with one fixed colour per behavior; prediction error and trust, each on its own
    axis; the commands sent beside the speed and turn rate observed vs predicted and the
    nearest laser range observed vs predicted. ``action_names`` are the event dimensions
    that are commands (the layout's first ``n_action`` names; ``None``: ``v`` and ``omega``).
    The hypothesis index and the library size are recorded but not shown (the entity
    panel has them); so are the laser beams one by one.
    """
    rrb = _rerun().blueprint
    actions = tuple(action_names) if action_names else ("v", "omega")
    unit = rrb.ScalarAxis(range=(0.0, 1.0), zoom_lock=True)
    path_ranges = [rrb.VisibleTimeRanges(
        [rrb.VisibleTimeRange(timeline, start=rrb.TimeRangeBoundary.infinite(),
                              end=rrb.TimeRangeBoundary.infinite())
         for timeline in ("tick", "sim_time")])]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                # world/path arrives one piece per batch: show every piece whatever the time cursor,
                # so the whole path is there when a recording opens (at its first tick); live, it
                # is the path so far
                rrb.Spatial2DView(name="Map: robot, heading, laser scan, path", origin="/world",
                                  overrides={"world/path": path_ranges}),
                rrb.Horizontal(
                    rrb.TextLogView(name="Context changes", origin="/responsibility"),
                    rrb.GraphView(name="Wiring (data flows left to right)", origin="/stack/graph"),
                    column_shares=[1, 1],
                ),
                row_shares=[3, 1],
            ),
            rrb.Vertical(
                rrb.StateTimelineView(name="Which behavior (dominant context) and which module drives",
                                      origin="/state"),
                rrb.Horizontal(
                    rrb.TimeSeriesView(name="Responsibility λ per context", origin="/responsibility",
                                       axis_y=unit),
                    rrb.TimeSeriesView(name="Bottom-up match per context (the evidence for λ)",
                                       origin="/match", axis_y=unit),
                ),
                rrb.Horizontal(
                    rrb.TimeSeriesView(name="Prediction error", origin="/prediction",
                                       contents="/prediction/error"),
                    rrb.TimeSeriesView(name="Trust", origin="/prediction", contents="/prediction/trust",
                                       axis_y=unit),
                ),
                rrb.Horizontal(
                    rrb.TimeSeriesView(name="Commands sent (arbiter)", origin="/command/arbiter"),
                    rrb.TimeSeriesView(name=f"{', '.join(actions)}: observed, predicted", origin="/event",
                                       contents=[f"/event/{a}/**" for a in actions]),
                    rrb.TimeSeriesView(name="Nearest laser range (m): observed, predicted", origin="/laser"),
                ),
                row_shares=[2, 5, 3, 3],
            ),
            column_shares=[2, 3],
        ),
        collapse_panels=True,
    )


def wiring_graph(dot: str) -> tuple[list[str], list[str], list[tuple[str, str]], np.ndarray]:
    """Nodes, their labels, the edges and a left-to-right layout of a stack's DOT text.

    A node's column is its longest path from the source over same-tick edges (the
    delayed ``(t-1)`` edges, drawn dashed in DOT, close loops and do not count), so the
    data flows left to right: robot, observation layer, context layer and modules, arbiter.
    """
    import re

    nodes, labels, edges, delayed = [], [], [], set()
    for line in dot.splitlines():
        edge = re.match(r'\s*"([^"]+)"\s*->\s*"([^"]+)"(.*)', line)
        if edge:
            edges.append((edge[1], edge[2]))
            if "dashed" in edge[3] or "(t-1)" in edge[3]:
                delayed.add((edge[1], edge[2]))
            continue
        node = re.match(r'\s*"([^"]+)"\s*\[label="([^"]*)"', line)
        if node:
            nodes.append(node[1])
            labels.append(node[2].replace("\\n", "\n").split("\n")[0])
    column = {n: 0 for n in nodes}
    for _ in nodes:  # longest path over same-tick edges (the graph without them is acyclic)
        for a, b in edges:
            if (a, b) not in delayed and a in column and b in column:
                column[b] = max(column[b], column[a] + 1)
    rows: dict[int, int] = {}
    positions = []
    for n in nodes:
        row = rows.get(column[n], 0)
        rows[column[n]] = row + 1
        positions.append((200.0 * column[n], 90.0 * row))
    return nodes, labels, edges, np.array(positions, dtype=float).reshape(-1, 2)


def log_map(recording: Any, world: Any) -> None:
    """The world's boxes as outlines (``world/map/boxes``) and its named areas as labelled
    rectangles (``world/map/areas``), static, on ``recording``."""
    rr = _rerun()
    colors = {"wall": (150, 150, 150), "furniture": (170, 120, 60), "object": (60, 140, 200)}
    outlines, outline_colors = [], []
    for box in getattr(world, "boxes", ()):
        c, s = np.cos(box.yaw), np.sin(box.yaw)
        hx, hy = box.size[0] / 2, box.size[1] / 2
        local = np.array([(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy)])
        outlines.append(local @ np.array([[c, s], [-s, c]]) + np.asarray(box.center))
        outline_colors.append(colors.get(box.kind, (150, 150, 150)))
    if outlines:
        recording.log("world/map/boxes", rr.LineStrips2D(outlines, colors=outline_colors), static=True)
    regions = tuple(getattr(world, "regions", ()))
    if regions:
        mins = np.array([r.min for r in regions], dtype=float)
        sizes = np.array([r.max for r in regions], dtype=float) - mins
        labels = [f"{r.name} {r.label}".strip() for r in regions]
        recording.log("world/map/areas", rr.Boxes2D(mins=mins, sizes=sizes, labels=labels, colors=(90, 170, 90)),
                      static=True)


class _Series:
    """Buffered rows of one entity: ticks and values (scalars or point batches)."""

    __slots__ = ("ticks", "values")

    def __init__(self) -> None:
        self.ticks: list[int] = []
        self.values: list[Any] = []


class _Rows:
    """Buffered vectors whose components go to one scalar entity each (e.g. an event per dimension)."""

    __slots__ = ("entities", "ticks", "rows")

    def __init__(self, entities: tuple[str, ...]) -> None:
        self.entities = entities
        self.ticks: list[int] = []
        self.rows: list[np.ndarray] = []


class RerunSink:
    """Stream every message of a run to rerun.

    Parameters
    ----------
    path
        Write an ``.rrd`` file here (parent folders are created).
    spawn
        Start a local viewer and stream to it.
    connect
        Stream to a running viewer at this gRPC URL (``rerun+http://127.0.0.1:9876/proxy``).
    recording
        An explicit :class:`rerun.RecordingStream` you configured yourself (then
        ``path``/``spawn``/``connect`` must be left out).
    application_id, recording_id
        Identify the recording (a fixed ``recording_id`` makes files comparable).
    name
        The recording's name in the viewer's list of recordings (default: the file's
        name, else the application id), instead of a bare id.
    flush_every
        Ticks between ``send_columns`` batches. ``None``: 1000 for a file or an
        explicit recording (each batch costs one call per entity, about 70 for the
        default stack, so fewer batches cost less; see ``benchmarks/bench_logging.py``),
        50 for a live viewer (2.5 s at 20 Hz, so the viewer stays nearly current).
    blueprint
        Send :func:`default_blueprint` as the default layout.
    """

    def __init__(self, path: str | Path | None = None, *, spawn: bool = False, connect: str | None = None,
                 recording: Any = None, application_id: str = "hpsl", recording_id: str | None = None,
                 name: str | None = None, flush_every: int | None = None, blueprint: bool = True):
        rr = _rerun()
        targets = sum(x is not None and x is not False for x in (path, connect, recording)) + bool(spawn)
        if targets != 1:
            raise ValueError("give exactly one of path=, spawn=True, connect= or recording=")
        if flush_every is None:
            flush_every = 50 if (spawn or connect is not None) else 1000
        if not isinstance(flush_every, int) or flush_every < 1:
            raise ValueError(f"flush_every must be a positive int, got {flush_every!r}")
        self._rr = rr
        self.flush_every = flush_every
        # the layout is sent when the run starts: its views name the run's command dimensions
        self._blueprint_due = bool(blueprint)
        self.path: Path | None = None
        self._owns_recording = recording is None
        if recording is not None:
            self.recording = recording
        else:
            self.recording = rr.RecordingStream(application_id, recording_id=recording_id)
            if path is not None:
                self.path = Path(path)
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self.recording.save(self.path)
            elif spawn:
                self.recording.spawn()
            else:
                self.recording.connect_grpc(connect)
        if name is None and recording is None:
            name = self.path.stem if self.path is not None else application_id
        if name is not None:
            self.recording.send_recording_name(str(name))
        self._names: tuple[str, ...] | None = None
        self._dt = 1.0
        self._times: dict[int, float] = {}
        self._scalars: dict[str, _Series] = defaultdict(_Series)
        self._vectors: dict[tuple, _Rows] = {}
        self._points: dict[str, _Series] = defaultdict(_Series)
        self._path_xy: list[np.ndarray] = []  # poses not yet sent
        self._path_tail: np.ndarray | None = None  # the last path point sent
        self._pose: np.ndarray | None = None
        self._last_text: dict[str, str] = {}
        self._state: dict[str, str] = {}
        self._colors = _colors.BehaviorColors()
        self._lanes: dict[str, tuple[str, ...]] = {}  # state lane -> the values its colours were sent for
        self._styled: set[str] = set()
        self._laser: np.ndarray | None = None
        self._last_flush = 0
        self._closed = False

    # ------------------------------------------------------------------ sink protocol
    def start(self, info: RunInfo) -> None:
        """Take the dimension names and the control period from the run (called by the stack)."""
        self._check_open()
        layout = info.layout
        self._names = tuple(layout.names) if layout is not None else None
        self._dt = float(info.dt) if info.dt else 1.0
        actions = tuple(layout.names[:layout.n_action]) if layout is not None else None
        if self._names is not None:
            laser = [k for k, n in enumerate(self._names) if n.startswith("laser")]
            self._laser = np.array(laser, dtype=int) if laser else None
        self._send_blueprint(actions)
        if info.wiring_dot:
            self.recording.log("stack/wiring", self._rr.TextDocument(info.wiring_dot), static=True)
            self._log_graph(info.wiring_dot)
        if info.world is not None:
            self._log_map(info.world)
        # how the moving parts of the map look (static: every tick's positions take them)
        rr = self._rr
        self.recording.log("world/robot", rr.Points2D.from_fields(radii=[0.2], colors=[(255, 255, 255)]),
                           static=True)
        self.recording.log("world/heading", rr.Arrows2D.from_fields(colors=[(255, 200, 0)], radii=[0.05]),
                           static=True)
        self.recording.log("world/scan", rr.Points2D.from_fields(radii=[0.04], colors=[(255, 60, 60)]),
                           static=True)
        # the command dimensions: observed light, predicted in a strong colour, one pair per dimension
        pairs = (((210, 210, 210), (255, 127, 14)), ((23, 190, 207), (227, 119, 194)))
        for k, name in enumerate(actions or ()):
            observed, predicted = pairs[k % len(pairs)]
            self._style(f"event/{name}/observed", observed, f"{name} observed")
            self._style(f"event/{name}/predicted", predicted, f"{name} predicted")
        self._style("laser/nearest/observed", (200, 200, 200), "observed")
        self._style("laser/nearest/predicted", (255, 127, 14), "predicted")

    def _send_blueprint(self, actions: tuple[str, ...] | None = None) -> None:
        if self._blueprint_due:
            self._blueprint_due = False
            _send_blueprint(self.recording, default_blueprint(actions))

    def _log_graph(self, dot: str) -> None:
        """The wiring as a graph (rerun's graph view), laid out left to right."""
        rr = self._rr
        nodes, labels, edges, positions = wiring_graph(dot)
        if not nodes:
            return
        self.recording.log("stack/graph", rr.GraphNodes(nodes, labels=labels, positions=positions,
                                                        show_labels=True), static=True)
        self.recording.log("stack/graph", rr.GraphEdges(edges, graph_type="directed"), static=True)

    def _color(self, context: str) -> tuple[int, int, int]:
        return self._colors(context)

    def _lane_colors(self, entity: str, values: tuple[str, ...], colors: list[tuple[int, int, int]]) -> None:
        """Fix the colour of each value of the state lane ``entity`` (static; re-sent when a value is new)."""
        if self._lanes.get(entity) == values:
            return
        self._lanes[entity] = values
        self.recording.log(entity, self._rr.StateConfiguration(values=list(values), colors=colors), static=True)

    def _style(self, entity: str, color: tuple[int, int, int], name: str) -> None:
        """A series' fixed colour and legend name (static, once per entity)."""
        if entity not in self._styled:
            self._styled.add(entity)
            self.recording.log(entity, self._rr.SeriesLines(colors=[color], names=[name]), static=True)

    def _log_map(self, world: Any) -> None:
        log_map(self.recording, world)

    def on_message(self, topic: Topic, message: Message) -> None:
        if self._closed:
            self._check_open()
        handler = self._handlers.get(type(message))
        if handler is None:
            self._generic(topic, message)
        else:
            handler(self, message)
        if message.tick - self._last_flush >= self.flush_every:
            self.flush()
            self._last_flush = message.tick

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("this RerunSink is closed (a sink records one run; make a new one for the next)")

    def close(self) -> None:
        """Send what is buffered and finish the recording."""
        if self._closed:
            return
        self._closed = True
        self._send_blueprint()  # a sink that was never started still gets its layout
        self.flush()
        self.recording.flush()
        if self.path is not None:
            self.recording.disconnect()  # closes the file so that it can be read at once
        # Drop what the closed sink holds. rerun-sdk never frees a RecordingStream made
        # from Python by itself (its batcher and stream threads keep running, about 2 MB
        # per sink in benchmarks/bench_sink_memory.py), so a stream this sink made is let
        # go and rerun asked to clean up streams nothing refers to any more. A stream
        # the caller passed in stays theirs.
        for buffer in (self._scalars, self._vectors, self._points, self._path_xy, self._times):
            buffer.clear()
        if self._owns_recording:
            self.recording = None
            try:
                from rerun_bindings import flush_and_cleanup_orphaned_recordings
            except ImportError:  # an older or newer rerun-sdk without it: nothing more to do
                return
            flush_and_cleanup_orphaned_recordings()

    # ------------------------------------------------------------------ handlers
    def _dim(self, d: int) -> str:
        return self._names[d] if self._names is not None and d < len(self._names) else f"d{d}"

    def _scalar(self, entity: str, tick: int, value: float) -> None:
        series = self._scalars[entity]
        series.ticks.append(tick)
        series.values.append(float(value))

    def _vector(self, key: tuple, entities, tick: int, values: np.ndarray) -> None:
        """Buffer one row of a vector; ``entities()`` names its components (called once per key)."""
        buf = self._vectors.get(key)
        if buf is None:
            buf = self._vectors[key] = _Rows(tuple(entities()))
        buf.ticks.append(tick)
        buf.rows.append(values)

    def _text(self, entity: str, tick: int, text: str, level: str = "INFO") -> None:
        if self._last_text.get(entity) == text:
            return
        self._last_text[entity] = text
        rec = self.recording
        rec.set_time("tick", sequence=tick)
        rec.set_time("sim_time", duration=self._time(tick))
        rec.log(entity, self._rr.TextLog(text, level=level))

    def _dims(self, n: int, what: str, prefix: str = "event") -> list[str]:
        return [f"{prefix}/{self._dim(d)}/{what}" if what else f"{prefix}/{self._dim(d)}" for d in range(n)]

    def _on_event(self, m: RobotEvent) -> None:
        self._times[m.tick] = m.time
        n = len(m.event)
        self._vector(("observed", n), lambda: self._dims(n, "observed"), m.tick, m.event)
        if self._laser is not None and self._laser.max() < n:
            self._scalar("laser/nearest/observed", m.tick, float(np.min(np.asarray(m.event)[self._laser])))

    def _on_prediction(self, m: EventPrediction) -> None:
        if m.event is not None:
            n = len(m.event)
            self._vector(("predicted", n), lambda: self._dims(n, "predicted"), m.tick + 1, m.event)
            if self._laser is not None and self._laser.max() < n:
                self._scalar("laser/nearest/predicted", m.tick + 1, float(np.min(np.asarray(m.event)[self._laser])))
        if m.error is not None:
            self._scalar("prediction/error", m.tick, m.error)
        self._scalar("prediction/trust", m.tick, m.trust)
        if m.hypothesis is not None:
            self._scalar("prediction/hypothesis", m.tick, m.hypothesis)
        self._scalar("library/size", m.tick, m.library_size)

    def _context_series(self, prefix: str, source: str, contexts: tuple[str, ...]) -> list[str]:
        entities = [f"{prefix}/{source}/{c}" for c in contexts]
        for entity, c in zip(entities, contexts):
            self._style(entity, self._color(c), c)
        return entities

    def _on_match(self, m: ContextMatch) -> None:
        self._vector(("match", m.source, m.contexts), lambda: self._context_series("match", m.source, m.contexts),
                     m.tick, m.match)

    def _on_responsibility(self, m: Responsibility) -> None:
        self._vector(("responsibility", m.source, m.contexts),
                     lambda: self._context_series("responsibility", m.source, m.contexts), m.tick, m.lam)
        if m.dominant:
            text = f"{m.source}: {m.dominant}"
            if m.predicted_next:
                text += f" (next: {m.predicted_next})"
            self._text(f"responsibility/{m.source}/dominant", m.tick, text)
            lane = f"state/{m.source}"
            self._lane_colors(lane, (*m.contexts, UNDECIDED),
                              [self._color(c) for c in m.contexts] + [_colors.UNDECIDED_COLOR])
            self._state_change(lane, m.tick, m.dominant)

    def _on_command(self, m: Command) -> None:
        n = len(m.command)
        self._vector(("command", m.source, n), lambda: self._dims(n, "", f"command/{m.source}"), m.tick, m.command)
        if m.chosen:
            # which module drives: a state lane, and a DEBUG text kept apart from the context changes
            self._text(f"command/{m.source}/chosen", m.tick, f"{m.source}: {m.chosen}", level="DEBUG")
            lane = "state/driving" if m.source == "arbiter" else f"state/driving_{m.source}"
            known = self._lanes.get(lane, ())
            if m.chosen not in known:
                values = (*known, m.chosen)
                self._lane_colors(lane, values, [_colors.module_color(v) for v in values])
            self._state_change(lane, m.tick, m.chosen)

    def _state_change(self, entity: str, tick: int, state: str) -> None:
        if self._state.get(entity) == state:
            return
        self._state[entity] = state
        rec = self.recording
        rec.set_time("tick", sequence=tick)
        rec.set_time("sim_time", duration=self._time(tick))
        rec.log(entity, self._rr.StateChange(state=[state]))

    def _on_expected(self, m: ExpectedObservation) -> None:
        if m.error is not None and m.error.size:
            self._scalar(f"forward/{m.source}/error", m.tick, float(np.sqrt(np.mean(m.error ** 2))))

    def _on_pose(self, m: RobotPose) -> None:
        self._pose = np.asarray(m.pose, dtype=float)
        xy = self._pose[:2]
        self._path_xy.append(xy.copy())
        heading = 0.5 * np.array([np.cos(self._pose[2]), np.sin(self._pose[2])])
        for name, value in (("world/robot", xy[None, :]), ("world/heading", np.concatenate([xy, heading])[None, :])):
            series = self._points[name]
            series.ticks.append(m.tick)
            series.values.append(value)
        if m.bumped:
            rec = self.recording
            rec.set_time("tick", sequence=m.tick)
            rec.set_time("sim_time", duration=self._time(m.tick))
            rec.log("world/bumps", self._rr.TextLog(f"bump at x={xy[0]:.2f}, y={xy[1]:.2f}", level="WARN"))

    def _on_scan(self, m: LaserScan) -> None:
        if self._pose is None:
            return
        x, y, theta = self._pose
        a = theta + np.asarray(m.angles)
        r = np.asarray(m.ranges)
        points = np.column_stack([x + r * np.cos(a), y + r * np.sin(a)])
        series = self._points["world/scan"]
        series.ticks.append(m.tick)
        series.values.append(points)

    def _generic(self, topic: Topic, m: Message) -> None:
        for field in attrs.fields(type(m)):
            if field.name in ("tick", "source"):
                continue
            value = getattr(m, field.name)
            if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
                self._scalar(f"{topic.name}/{field.name}", m.tick, value)

    _handlers = {
        RobotEvent: _on_event, EventPrediction: _on_prediction, ContextMatch: _on_match,
        Responsibility: _on_responsibility, Command: _on_command, ExpectedObservation: _on_expected,
        RobotPose: _on_pose, LaserScan: _on_scan,
    }

    # ------------------------------------------------------------------ batching
    def _time(self, tick: int) -> float:
        if tick in self._times:
            return self._times[tick]
        if tick - 1 in self._times:  # a prediction for the tick not yet observed
            return self._times[tick - 1] + self._dt
        return tick * self._dt

    def _indexes(self, ticks: list[int]) -> list[Any]:
        rr = self._rr
        return [rr.TimeColumn("tick", sequence=np.asarray(ticks, dtype=np.int64)),
                rr.TimeColumn("sim_time", duration=np.array([self._time(t) for t in ticks], dtype=np.float64))]

    def flush(self) -> None:
        """Send every buffered series with one ``send_columns`` call per entity."""
        rr, rec = self._rr, self.recording
        for buf in self._vectors.values():
            if not buf.ticks:
                continue
            indexes = self._indexes(buf.ticks)
            table = np.asarray(buf.rows, dtype=np.float64)
            for j, entity in enumerate(buf.entities):
                rr.send_columns(entity, indexes=indexes, columns=rr.Scalars.columns(scalars=table[:, j]), recording=rec)
            buf.ticks, buf.rows = [], []
        for entity, series in self._scalars.items():
            if series.ticks:
                rr.send_columns(entity, indexes=self._indexes(series.ticks),
                                columns=rr.Scalars.columns(scalars=np.asarray(series.values)), recording=rec)
                series.ticks, series.values = [], []
        for entity, series in self._points.items():
            if not series.ticks:
                continue
            lengths = [len(v) for v in series.values]
            flat = np.concatenate(series.values, axis=0)
            if entity == "world/heading":  # rows (x, y, dx, dy)
                columns = rr.Arrows2D.columns(origins=flat[:, :2], vectors=flat[:, 2:]).partition(lengths)
            else:
                columns = rr.Points2D.columns(positions=flat).partition(lengths)
            rr.send_columns(entity, indexes=self._indexes(series.ticks), columns=columns, recording=rec)
            series.ticks, series.values = [], []
        if self._path_xy:
            # Only the new stretch of the path, starting at the last point already sent so that
            # the pieces join: re-sending the whole path at every flush made a recording grow with
            # the square of its length. The blueprint shows every piece.
            piece = self._path_xy if self._path_tail is None else [self._path_tail, *self._path_xy]
            last = max(self._times) if self._times else 0
            rec.set_time("tick", sequence=last)
            rec.set_time("sim_time", duration=self._time(last))
            rec.log("world/path", rr.LineStrips2D([np.asarray(piece)], colors=[(80, 200, 255)], radii=[0.03]))
            self._path_tail = self._path_xy[-1]
            self._path_xy = []
        if len(self._times) > 2:
            # every buffered tick is sent: only the latest times are still needed (the
            # current tick's, which also times a prediction of the next), so the map stays
            # two entries long however long the run (it kept every tick's: benchmarks/soak.py)
            last = max(self._times)
            self._times = {t: v for t, v in self._times.items() if t >= last - 1}
