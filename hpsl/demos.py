"""Demonstrations: recorded event streams with their behavior label, saved losslessly.

A :class:`Demonstration` holds the events and, where whoever recorded it knew them
(the teacher and ``hpsl teleop`` do), where the robot was: its true pose ``(x, y,
heading)`` and the simulated time at every event, the world's name, the start it was
asked for and the pose it started at, and the seed of its random stream.

On disk a set of demonstrations is one ``.npz`` written by :mod:`hpsl.psl._io` (kind
``"Demonstrations"``, version 2; no pickle, atomic write). Its JSON header holds, per
demonstration ``i``: ``label``, ``rate`` (Hz), ``layout`` (the :class:`EventLayout`
as JSON: names, units, n_action, eps), whether it has step labels, poses and
timestamps (``true``/``false``), and ``world``, ``start``, ``start_pose`` (three
numbers), ``seed`` and ``spawn_key`` (``null`` or ``[]`` where unknown). The arrays are
``events_<i>`` (T, D) float64 and, if present, ``step_labels_<i>`` (T,) unicode (step
labels hold no control characters), ``poses_<i>`` (T, 3) float64 and
``timestamps_<i>`` (T,) float64; no other arrays. Floats are stored as float64 (the
header's through Python's shortest round-trip text), so a round trip is bit-exact.
Loading checks every array's dtype and shape and every header field's type. Version 1
files (written before poses were recorded) load with those fields ``None``.
"""

from __future__ import annotations

import math
import re
import os
import unicodedata
from pathlib import Path
from typing import Any, Iterable, Sequence

import attrs
import numpy as np

from hpsl.errors import FileFormatError
from hpsl.psl._io import MALFORMED, load_arrays, save_arrays
from hpsl.robots.base import EventLayout

KIND = "Demonstrations"
VERSION = 2
#: The versions :func:`load_demonstrations` reads (1: before poses, timestamps, world, start, seed).
VERSIONS = (1, 2)


def _events(value: Any) -> np.ndarray:
    arr = np.array(value, dtype=np.float64)  # a private copy: the record is frozen
    arr.setflags(write=False)
    return arr


def _rate(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(value)) or float(value) <= 0:
        raise ValueError(f"a demonstration rate must be a positive number of Hz, got {value!r}")
    return float(value)


def _step_labels(value: Any) -> tuple[str, ...] | None:
    if value is None:
        return None
    labels = tuple(str(x) for x in value)
    for i, label in enumerate(labels):
        # Control characters have no place in a behavior name, and numpy's unicode
        # arrays drop trailing NULs, so such a label would not survive a save.
        if any(unicodedata.category(c) == "Cc" for c in label):
            raise ValueError(f"step label {i} ({label!r}) holds a control character")
    return labels


def _optional_array(what: str, shape_tail: tuple[int, ...]):
    def convert(value: Any) -> np.ndarray | None:
        if value is None:
            return None
        arr = np.array(value, dtype=np.float64)  # a private copy: the record is frozen
        if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
            want = "(T,)" if not shape_tail else f"(T, {', '.join(map(str, shape_tail))})"
            raise ValueError(f"{what} must be a {want} array or None, got shape {arr.shape}")
        arr.setflags(write=False)
        return arr
    return convert


def _name(what: str):
    def convert(value: Any) -> str | None:
        if value is None:
            return None
        if not isinstance(value, str) or not value:
            raise ValueError(f"{what} must be a non-empty string or None, got {value!r}")
        if any(unicodedata.category(c) == "Cc" for c in value):
            raise ValueError(f"{what} {value!r} holds a control character")
        return value
    return convert


def _start_pose(value: Any) -> tuple[float, float, float] | None:
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 3 \
            or any(isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) for v in value):
        raise ValueError(f"start_pose must be three numbers (x, y, heading) or None, got {value!r}")
    pose = tuple(float(v) for v in value)
    if not all(math.isfinite(v) for v in pose):
        raise ValueError(f"start_pose must be finite, got {pose}")
    return pose  # type: ignore[return-value]


#: Seeds are whole numbers below this (a seed must fit a JSON header exactly).
SEED_LIMIT = 2 ** 64


def _whole(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= int(value) < SEED_LIMIT:
        raise ValueError(f"{what} must be a whole number in [0, 2**64), got {value!r}")
    return int(value)


def _seed(value: Any) -> int | None:
    return None if value is None else _whole(value, "seed")


def _spawn_key(value: Any) -> tuple[int, ...]:
    if value is None:
        return ()
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ValueError(f"spawn_key must be a sequence of whole numbers, got {value!r}")
    return tuple(_whole(v, "a spawn_key entry") for v in value)


@attrs.frozen(eq=False)
class Demonstration:
    """One demonstration: events ``(u_{t-1}, y_t)`` recorded at a fixed rate.

    Parameters
    ----------
    label
        The behavior demonstrated; used as the context name when training.
    events
        ``(T, D)`` float array, one event per row (copied, read-only).
    layout
        What each of the ``D`` dimensions means.
    rate
        Events per second (Hz).
    step_labels
        The behavior in charge at each step (ground truth for recognition), or ``None``.
    poses
        ``(T, 3)``: the robot's true pose ``(x, y, heading)`` (metres, radians) at each
        event, or ``None`` (copied, read-only).
    timestamps
        ``(T,)``: the simulated time of each event in seconds from the start, strictly
        increasing, or ``None`` (then event ``t`` is at ``t / rate``).
    world
        The name of the world description it was recorded in (``"apartment"``), or ``None``.
    start
        The start or region name it was asked to start from, or ``None`` (a pose was given).
    start_pose
        ``(x, y, heading)`` the robot was put at (after the teacher's start jitter), or ``None``.
    seed, spawn_key
        The demonstration's random stream is ``numpy.random.SeedSequence(seed,
        spawn_key=spawn_key)``: with ``spawn_key == ()``,
        ``Teacher(env).demonstrate(behavior, start, seed=seed)`` records it again. For
        ``hpsl teleop`` ``seed`` seeds the sensor noise. ``None``: not known.
    """

    label: str
    events: np.ndarray = attrs.field(converter=_events)
    layout: EventLayout
    rate: float = attrs.field(converter=_rate)
    step_labels: tuple[str, ...] | None = attrs.field(default=None, converter=_step_labels)
    poses: np.ndarray | None = attrs.field(default=None, kw_only=True, converter=_optional_array("poses", (3,)))
    timestamps: np.ndarray | None = attrs.field(default=None, kw_only=True, converter=_optional_array("timestamps", ()))
    world: str | None = attrs.field(default=None, kw_only=True, converter=_name("world"))
    start: str | None = attrs.field(default=None, kw_only=True, converter=_name("start"))
    start_pose: tuple[float, float, float] | None = attrs.field(default=None, kw_only=True, converter=_start_pose)
    seed: int | None = attrs.field(default=None, kw_only=True, converter=_seed)
    spawn_key: tuple[int, ...] = attrs.field(default=(), kw_only=True, converter=_spawn_key)

    def __attrs_post_init__(self) -> None:
        if not isinstance(self.label, str) or not self.label:
            raise ValueError(f"a demonstration label must be a non-empty string, got "
                             f"{self.label!r}")
        if not isinstance(self.layout, EventLayout):
            raise TypeError(f"layout must be an EventLayout, got {type(self.layout).__name__}")
        ev = self.events
        if ev.ndim != 2 or ev.shape[0] == 0:
            raise ValueError(f"demonstration {self.label!r}: events must be a non-empty (T, D) "
                             f"array, got shape {ev.shape}")
        if ev.shape[1] != self.layout.dim:
            raise ValueError(f"demonstration {self.label!r}: events have {ev.shape[1]} dimensions "
                             f"but the layout has {self.layout.dim}")
        if not np.all(np.isfinite(ev)):
            raise ValueError(f"demonstration {self.label!r}: events hold NaN or inf")
        if self.step_labels is not None and len(self.step_labels) != ev.shape[0]:
            raise ValueError(f"demonstration {self.label!r}: {len(self.step_labels)} step labels "
                             f"for {ev.shape[0]} events")
        if self.poses is not None:
            if self.poses.shape[0] != ev.shape[0]:
                raise ValueError(f"demonstration {self.label!r}: {self.poses.shape[0]} poses for {ev.shape[0]} events")
            if not np.all(np.isfinite(self.poses)):
                raise ValueError(f"demonstration {self.label!r}: poses hold NaN or inf")
        ts = self.timestamps
        if ts is not None:
            if ts.shape[0] != ev.shape[0]:
                raise ValueError(f"demonstration {self.label!r}: {ts.shape[0]} timestamps for {ev.shape[0]} events")
            if not np.all(np.isfinite(ts)):
                raise ValueError(f"demonstration {self.label!r}: timestamps hold NaN or inf")
            if ts.shape[0] > 1 and not np.all(np.diff(ts) > 0):
                raise ValueError(f"demonstration {self.label!r}: timestamps must increase strictly")
        if self.seed is None and self.spawn_key:
            raise ValueError(f"demonstration {self.label!r}: a spawn_key needs a seed")

    def __len__(self) -> int:
        return int(self.events.shape[0])

    @property
    def duration(self) -> float:
        """Seconds covered by the events."""
        return len(self) / self.rate

    @property
    def actions(self) -> np.ndarray:
        """``(T, n_action)``: the action part ``u_{t-1}`` of each event."""
        return self.events[:, self.layout.action]

    @property
    def observations(self) -> np.ndarray:
        """``(T, D - n_action)``: the observation part ``y_t`` of each event."""
        return self.events[:, self.layout.sensors]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Demonstration):
            return NotImplemented
        return (self.label == other.label and self.layout == other.layout
                and self.rate == other.rate and self.step_labels == other.step_labels
                and self.events.shape == other.events.shape
                and bool(np.array_equal(self.events, other.events))
                and _same(self.poses, other.poses) and _same(self.timestamps, other.timestamps)
                and (self.world, self.start, self.start_pose, self.seed, self.spawn_key)
                == (other.world, other.start, other.start_pose, other.seed, other.spawn_key))

    __hash__ = None  # type: ignore[assignment]

    @property
    def times(self) -> np.ndarray:
        """``(T,)`` seconds from the start: the recorded timestamps, else ``t / rate``."""
        if self.timestamps is not None:
            return self.timestamps
        return np.arange(len(self), dtype=np.float64) / self.rate

    def metadata(self) -> dict[str, Any]:
        """Where and how it was recorded, as JSON: world, start, start_pose, seed, spawn_key."""
        return {"world": self.world, "start": self.start,
                "start_pose": None if self.start_pose is None else list(self.start_pose),
                "seed": self.seed, "spawn_key": list(self.spawn_key)}


#: The fields of :meth:`Demonstration.metadata`, as a demonstrations file's header and a
#: LeRobot-style dataset's ``episodes.jsonl`` hold them.
METADATA = ("world", "start", "start_pose", "seed", "spawn_key")


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and bool(np.array_equal(a, b))


def is_change(event: np.ndarray, last: np.ndarray, n_action: int, widths: np.ndarray) -> bool:
    """Whether ``event`` is a new event after ``last`` (SPEC section 6, event timing): its
    action (the first ``n_action`` values) differs, or an observation value is farther
    than its width from ``last``'s."""
    return not np.array_equal(event[:n_action], last[:n_action]) or \
        bool(np.any(np.abs(event[n_action:] - last[n_action:]) > widths[n_action:]))


def events_on_change(demo: Demonstration, eps: Sequence[float] | None = None, *,
                     keep_last: bool = False) -> Demonstration:
    """Keep an event only when the action changes or the observation leaves the cone of
    the last kept event (SPEC section 6, event timing); the first event is always kept.

    ``eps`` are the half-widths per dimension (default the layout's suggested widths).
    With ``keep_last`` the demonstration's last event is kept too, so that a behavior
    that ends standing still still teaches "stopped => stopped" at its goal, while the
    teacher's hesitations along the way shrink to one event each.
    The result keeps the nominal ``rate`` of the stream it was taken from, and the poses
    and timestamps of the events kept (so their times stay true).
    """
    widths = np.asarray(demo.layout.eps if eps is None else eps, dtype=float)
    if widths.shape != (demo.layout.dim,):
        raise ValueError(f"eps must have {demo.layout.dim} widths, got shape {widths.shape}")
    ev = demo.events
    n_action = demo.layout.n_action
    keep = [0]
    for t in range(1, len(ev)):
        if is_change(ev[t], ev[keep[-1]], n_action, widths):
            keep.append(t)
    if keep_last and keep[-1] != len(ev) - 1:
        keep.append(len(ev) - 1)
    labels = None if demo.step_labels is None else [demo.step_labels[t] for t in keep]
    # any demonstration-like record will do (hpsl.testing's scripted ones have no poses)
    poses, times = getattr(demo, "poses", None), getattr(demo, "timestamps", None)
    return Demonstration(label=demo.label, events=ev[keep], layout=demo.layout, rate=demo.rate,
                         step_labels=labels, poses=None if poses is None else np.asarray(poses)[keep],
                         timestamps=None if times is None else np.asarray(times)[keep],
                         **{name: getattr(demo, name) for name in METADATA if hasattr(demo, name)})


def save_demonstrations(path: str | os.PathLike, demos: Iterable[Demonstration]) -> Path:
    """Write demonstrations to one ``.npz`` file (format in the module docstring)."""
    demos = list(demos)
    if not demos:
        raise ValueError("save_demonstrations needs at least one demonstration")
    meta: dict[str, Any] = {"count": len(demos), "demonstrations": []}
    arrays: dict[str, np.ndarray] = {}
    for i, d in enumerate(demos):
        if not isinstance(d, Demonstration):
            raise TypeError(f"item {i} is a {type(d).__name__}, not a Demonstration")
        meta["demonstrations"].append({"label": d.label, "rate": float(d.rate),
                                       "layout": d.layout.to_json(),
                                       "step_labels": d.step_labels is not None,
                                       "poses": d.poses is not None, "timestamps": d.timestamps is not None,
                                       **d.metadata()})
        arrays[f"events_{i}"] = np.asarray(d.events, dtype=np.float64)
        if d.step_labels is not None:
            arrays[f"step_labels_{i}"] = np.array(d.step_labels, dtype=np.str_)
        if d.poses is not None:
            arrays[f"poses_{i}"] = np.asarray(d.poses, dtype=np.float64)
        if d.timestamps is not None:
            arrays[f"timestamps_{i}"] = np.asarray(d.timestamps, dtype=np.float64)
    return save_arrays(path, KIND, VERSION, meta, arrays)


def rescue_demonstrations(path: str | os.PathLike, demos: Iterable[Demonstration]) -> Path | None:
    """Save ``demos`` that could not be written to ``path`` somewhere else; the file or ``None``.

    Tries ``<stem>-unsaved-<date-time>.npz`` beside ``path``, then in the temporary
    folder: recorded demonstrations are not lost to a full disk or a folder that
    became read-only while the teacher (or a person) was driving.
    """
    import tempfile
    import time

    path = Path(path)
    demos = list(demos)
    name = f"{path.stem}-unsaved-{time.strftime('%Y%m%d-%H%M%S')}.npz"
    for folder in (path.parent, Path(tempfile.gettempdir())):
        try:
            return save_demonstrations(folder / name, demos)
        except OSError:
            continue
    return None


def load_demonstrations(path: str | os.PathLike) -> list[Demonstration]:
    """Read demonstrations written by :func:`save_demonstrations`.

    Raises
    ------
    FileNotFoundError
        No such file.
    FileFormatError
        The file is corrupt, of another kind, or its content is inconsistent.
    """
    meta, arrays = load_arrays(path, KIND, VERSIONS,
                               allowed=re.compile(r"(events|step_labels|poses|timestamps)_\d+"))
    try:
        if not isinstance(meta, dict) or not isinstance(meta.get("demonstrations"), list):
            raise ValueError("the header has no list of demonstrations")
        entries, count = meta["demonstrations"], meta.get("count")
        if isinstance(count, bool) or not isinstance(count, int):
            raise ValueError(f"count must be a whole number, got {count!r}")
        if len(entries) != count:
            raise ValueError(f"header lists {len(entries)} demonstrations but count is {count}")
        expected = set()
        out = []
        for i, entry in enumerate(entries):
            if not isinstance(entry, dict) or not isinstance(entry.get("step_labels"), bool):
                raise ValueError(f"demonstration {i}: the header entry needs a true/false "
                                 "'step_labels'")
            events = _stored(arrays, f"events_{i}", "f", 2)
            expected.add(f"events_{i}")
            labels = None
            if entry["step_labels"]:
                labels = _stored(arrays, f"step_labels_{i}", "U", 1).tolist()
                expected.add(f"step_labels_{i}")
            optional = {}
            for name, ndim in (("poses", 2), ("timestamps", 1)):
                flag = entry.get(name, False)  # absent in version 1 files
                if not isinstance(flag, bool):
                    raise ValueError(f"demonstration {i}: '{name}' must be true or false, got {flag!r}")
                if flag:
                    optional[name] = _stored(arrays, f"{name}_{i}", "f", ndim)
                    expected.add(f"{name}_{i}")
            try:
                out.append(Demonstration(label=entry["label"], events=events,
                                         layout=EventLayout.from_json(entry["layout"]),
                                         rate=entry["rate"], step_labels=labels, **optional,
                                         **metadata_from_json(entry)))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"demonstration {i}: {exc}") from exc
        stray = sorted(set(arrays) - expected)
        if stray:
            raise ValueError(f"arrays {stray} belong to no demonstration of the header")
    except MALFORMED as exc:
        raise FileFormatError(f"{path}: inconsistent demonstrations file: {exc}") from exc
    return out


def metadata_from_json(entry: dict[str, Any]) -> dict[str, Any]:
    """The :data:`METADATA` fields of a header entry (absent ones ``None``) as keyword arguments
    of :class:`Demonstration`, which checks their types and values."""
    return {name: entry.get(name) for name in METADATA}


def _stored(arrays: dict[str, np.ndarray], name: str, kind: str, ndim: int) -> np.ndarray:
    """The array ``name`` as saved: numpy dtype kind ``kind`` (float64 for events) and
    ``ndim`` dimensions; anything else means the file was not written by this module."""
    if name not in arrays:
        raise KeyError(f"array {name!r} is missing")
    arr = arrays[name]
    if arr.dtype.kind != kind or (kind == "f" and arr.dtype != np.float64) or arr.ndim != ndim:
        what = "float64" if kind == "f" else "unicode"
        raise ValueError(f"array {name!r} must be {ndim}-D {what}, got {arr.ndim}-D {arr.dtype}")
    return arr


def export_lerobot(demos: Iterable[Demonstration], folder: str | os.PathLike, *,
                   robot_type: str | None = None) -> Path:
    """Write ``demos`` as a LeRobot-style dataset folder (Parquet frames plus ``meta/``).

    See :func:`hpsl.lerobot.export_lerobot` for the layout; :func:`import_lerobot` reads it back exactly.
    """
    from hpsl.lerobot import export_lerobot as export

    return export(demos, folder, robot_type=robot_type)


def import_lerobot(folder: str | os.PathLike) -> list[Demonstration]:
    """Read a dataset folder written by :func:`export_lerobot` (see :func:`hpsl.lerobot.import_lerobot`)."""
    from hpsl.lerobot import import_lerobot as load

    return load(folder)
