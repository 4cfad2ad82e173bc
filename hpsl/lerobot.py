"""Demonstrations as a LeRobot-style dataset folder (Parquet frames plus ``meta/``).

:func:`export_lerobot` writes, and :func:`import_lerobot` reads back exactly (every
float bit, labels, step labels, layout, rate, poses, timestamps, world, start and
seed), the layout of LeRobot's datasets (codebase ``v2.1``)::

    FOLDER/meta/info.json            fps, features, counts, paths; "hpsl": the event layout
    FOLDER/meta/tasks.jsonl          one line per task (a behavior label)
    FOLDER/meta/episodes.jsonl       one line per episode: index, tasks, length; "hpsl": what
                                     it has, its world, start, start pose and seed
    FOLDER/meta/episodes_stats.jsonl one line per episode: min/max/mean/std/count per feature
    FOLDER/meta/stats.json           the same over all frames
    FOLDER/data/chunk-000/episode_000000.parquet  one row per frame

A frame ``t`` of an episode holds ``observation.state`` (the observation ``y_t``),
``observation.previous_action`` (``u_{t-1}``, the command that led to it: with the
state, hpsl's event), ``action`` (``u_t``, the command that follows, as LeRobot's
policies expect; on an episode's last frame, which no command follows, ``u_{t-1}``
again), ``timestamp`` (seconds: the recorded time where the demonstration has one,
else ``frame_index / fps``), ``frame_index``, ``episode_index``, ``index`` (over the
dataset), ``task_index`` and, where the demonstrations have them, ``step_label`` and
``observation.pose`` (the robot's true ``x, y, heading``; empty rows in an episode
without poses). Floats are float64, so nothing is rounded. One dataset has one frame
rate and one event layout (LeRobot's rule); demonstrations that differ are refused.

Reading uses pyarrow (installed with rerun-sdk) and never executes code from the
folder: only regular files are read, each within the load cap of hpsl's files
(:func:`hpsl.psl._io.load_cap`), the JSON through :func:`hpsl._files.loads_json`, and
every column's type, length and values are checked. Datasets written before poses
were exported load with those fields ``None``.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from hpsl._files import loads_json, read_bytes
from hpsl.errors import FileFormatError, require

__all__ = ["CODEBASE_VERSION", "export_lerobot", "import_lerobot"]

CODEBASE_VERSION = "v2.1"
CHUNKS_SIZE = 1000
DATA_PATH = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
_FLOATS = ("observation.state", "observation.previous_action", "action")
POSE = "observation.pose"
POSE_NAMES = ("x", "y", "heading")
_INTS = ("frame_index", "episode_index", "index", "task_index")


def _pyarrow() -> tuple[Any, Any]:
    pa = require("pyarrow", "pyarrow", "LeRobot-style datasets (it comes with rerun-sdk)")
    import pyarrow.parquet as pq

    return pa, pq


def _stats(values: np.ndarray) -> dict[str, Any]:
    """min/max/mean/std/count per dimension of ``(T, D)`` values (JSON lists)."""
    return {"min": values.min(axis=0).tolist(), "max": values.max(axis=0).tolist(),
            "mean": values.mean(axis=0).tolist(), "std": values.std(axis=0).tolist(),
            "count": [int(values.shape[0])]}


def _frames(demo: Any, episode: int, first_index: int, task: int) -> dict[str, np.ndarray]:
    n, k = len(demo), demo.layout.n_action
    previous = np.asarray(demo.events[:, :k], dtype=np.float64)
    action = np.concatenate([previous[1:], previous[-1:]], axis=0)
    return {"observation.state": np.asarray(demo.events[:, k:], dtype=np.float64),
            "observation.previous_action": previous, "action": action,
            "timestamp": np.array(demo.times, dtype=np.float64),
            "frame_index": np.arange(n, dtype=np.int64),
            "episode_index": np.full(n, episode, dtype=np.int64),
            "index": np.arange(first_index, first_index + n, dtype=np.int64),
            "task_index": np.full(n, task, dtype=np.int64)}


def export_lerobot(demos: Iterable[Any], folder: str | os.PathLike, *, robot_type: str | None = None) -> Path:
    """Write ``demos`` (:class:`hpsl.demos.Demonstration`) as a LeRobot-style dataset in ``folder``.

    ``folder`` must not exist or be empty; it appears whole or not at all (written
    beside it, then renamed). ``robot_type`` goes into ``info.json``. Returns ``folder``.

    Raises
    ------
    ValueError
        No demonstrations, or demonstrations with different layouts or rates.
    FileExistsError
        ``folder`` holds files already (nothing is overwritten).
    """
    from hpsl.demos import Demonstration

    pa, pq = _pyarrow()
    demos = list(demos)
    if not demos:
        raise ValueError("export_lerobot needs at least one demonstration")
    for i, d in enumerate(demos):
        if not isinstance(d, Demonstration):
            raise TypeError(f"item {i} is a {type(d).__name__}, not a Demonstration")
    layout, rate = demos[0].layout, demos[0].rate
    for i, d in enumerate(demos):
        if d.layout != layout:
            raise ValueError(f"demonstration {i} ({d.label!r}) has another event layout than demonstration 0; "
                             "a LeRobot dataset has one feature set: export them separately")
        if d.rate != rate:
            raise ValueError(f"demonstration {i} ({d.label!r}) is at {d.rate:g} Hz, demonstration 0 at {rate:g} Hz; "
                             "a LeRobot dataset has one frame rate: export them separately")
    folder = Path(folder)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise FileExistsError(f"{folder} exists and is not an empty folder; name a new one (nothing was written)")
    folder.parent.mkdir(parents=True, exist_ok=True)
    tasks: list[str] = []
    for d in demos:
        if d.label not in tasks:
            tasks.append(d.label)
    labelled = any(d.step_labels is not None for d in demos)
    k = layout.n_action
    features: dict[str, Any] = {
        "observation.state": {"dtype": "float64", "shape": [layout.dim - k], "names": list(layout.names[k:])},
        "observation.previous_action": {"dtype": "float64", "shape": [k], "names": list(layout.names[:k])},
        "action": {"dtype": "float64", "shape": [k], "names": list(layout.names[:k])},
        "timestamp": {"dtype": "float64", "shape": [1], "names": None},
        **{name: {"dtype": "int64", "shape": [1], "names": None} for name in _INTS},
    }
    if labelled:
        features["step_label"] = {"dtype": "string", "shape": [1], "names": None}
    posed = any(d.poses is not None for d in demos)
    if posed:
        features[POSE] = {"dtype": "float64", "shape": [3], "names": list(POSE_NAMES)}
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
    try:
        (tmp / "meta").mkdir()
        episodes, episode_stats, index = [], [], 0
        for e, d in enumerate(demos):
            columns = _frames(d, e, index, tasks.index(d.label))
            arrays = {}
            for name, values in columns.items():
                if values.ndim == 2:
                    arrays[name] = pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1), pa.float64()),
                                                                     values.shape[1])
                else:
                    arrays[name] = pa.array(values)
            if labelled:
                arrays["step_label"] = pa.array(list(d.step_labels) if d.step_labels is not None else [None] * len(d),
                                                pa.string())
            if posed:
                # an episode without poses: empty rows, as a plain list column (pyarrow before 26 cannot
                # read back a fixed-size list column of nulls from Parquet)
                arrays[POSE] = pa.FixedSizeListArray.from_arrays(pa.array(d.poses.reshape(-1), pa.float64()), 3) \
                    if d.poses is not None else pa.nulls(len(d), pa.list_(pa.float64()))
            path = tmp / DATA_PATH.format(episode_chunk=e // CHUNKS_SIZE, episode_index=e)
            path.parent.mkdir(parents=True, exist_ok=True)
            pq.write_table(pa.table(arrays), path)
            episodes.append({"episode_index": e, "tasks": [d.label], "length": len(d),
                             "hpsl": {"step_labels": d.step_labels is not None, "poses": d.poses is not None,
                                      "timestamps": d.timestamps is not None, **d.metadata()}})
            stats = {name: _stats(columns[name].reshape(len(d), -1)) for name in (*_FLOATS, "timestamp", *_INTS)}
            if d.poses is not None:
                stats[POSE] = _stats(d.poses)
            episode_stats.append({"episode_index": e, "stats": stats})
            index += len(d)
        every = {name: np.concatenate([_frames(d, e, 0, 0)[name].reshape(len(d), -1) for e, d in enumerate(demos)])
                 for name in (*_FLOATS, "timestamp")}
        if posed:  # over the frames that have a pose
            every[POSE] = np.concatenate([d.poses for d in demos if d.poses is not None])
        info = {"codebase_version": CODEBASE_VERSION, "robot_type": robot_type,
                "total_episodes": len(demos), "total_frames": index, "total_tasks": len(tasks),
                "total_videos": 0, "total_chunks": (len(demos) - 1) // CHUNKS_SIZE + 1,
                "chunks_size": CHUNKS_SIZE, "fps": rate, "splits": {"train": f"0:{len(demos)}"},
                "data_path": DATA_PATH, "video_path": None, "features": features,
                "hpsl": {"layout": layout.to_json(), "rate": rate,
                         "event": "observation.previous_action then observation.state"}}
        _write_json(tmp / "meta" / "info.json", info)
        _write_lines(tmp / "meta" / "tasks.jsonl", [{"task_index": i, "task": t} for i, t in enumerate(tasks)])
        _write_lines(tmp / "meta" / "episodes.jsonl", episodes)
        _write_lines(tmp / "meta" / "episodes_stats.jsonl", episode_stats)
        _write_json(tmp / "meta" / "stats.json", {name: _stats(v) for name, v in every.items()})
        if folder.exists():
            folder.rmdir()  # empty (checked above)
        os.replace(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return folder


def _write_json(path: Path, obj: Any) -> None:
    path.write_text(json.dumps(obj, indent=2, allow_nan=False) + "\n", encoding="utf-8")


def _write_lines(path: Path, rows: list[Any]) -> None:
    path.write_text("".join(json.dumps(r, allow_nan=False) + "\n" for r in rows), encoding="utf-8")


def _read(path: Path) -> bytes:
    from hpsl.psl._io import load_cap

    if not path.exists():
        raise FileFormatError(f"{path} is missing: not a LeRobot-style dataset folder")
    return read_bytes(path, load_cap(), "file of a LeRobot-style dataset")


def _read_json(path: Path) -> Any:
    return loads_json(_read(path), str(path))


def _read_lines(path: Path) -> list[Any]:
    data = _read(path)
    try:
        lines = data.decode("utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise FileFormatError(f"{path} is not UTF-8 text: {exc}") from None
    return [loads_json(line, f"{path} line {k + 1}") for k, line in enumerate(lines) if line.strip()]


def _read_table(path: Path, pq: Any) -> Any:
    import pyarrow as pa

    data = _read(path)
    try:
        return pq.read_table(pa.BufferReader(data))
    except (pa.ArrowException, OSError, ValueError, TypeError, KeyError, IndexError, NotImplementedError,
            MemoryError) as exc:
        raise FileFormatError(f"{path} is not a readable Parquet file: {type(exc).__name__}: {exc}") from None


def import_lerobot(folder: str | os.PathLike) -> list[Any]:
    """Read a dataset written by :func:`export_lerobot` back into demonstrations, exactly.

    Raises
    ------
    FileNotFoundError
        ``folder`` does not exist.
    hpsl.errors.FileFormatError
        A file is missing, malformed or inconsistent with ``meta/info.json``, or the
        dataset was not written by hpsl (it has no event layout to rebuild events from).
    """
    from hpsl.demos import Demonstration, metadata_from_json
    from hpsl.psl._io import MALFORMED
    from hpsl.robots.base import EventLayout

    pa, pq = _pyarrow()
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(2, "No such dataset folder", str(folder))
    info = _read_json(folder / "meta" / "info.json")
    try:
        if not isinstance(info, dict) or not isinstance(info.get("hpsl"), dict):
            raise ValueError("meta/info.json has no 'hpsl' entry (the event layout): this dataset was not "
                             "written by hpsl.lerobot.export_lerobot, so its events cannot be rebuilt")
        layout = EventLayout.from_json(info["hpsl"]["layout"])
        rate = info["hpsl"]["rate"]
        tasks = {}
        for row in _read_lines(folder / "meta" / "tasks.jsonl"):
            if not isinstance(row, dict) or not isinstance(row.get("task_index"), int) \
                    or not isinstance(row.get("task"), str):
                raise ValueError(f"tasks.jsonl: each line needs a whole task_index and a text task, got {row!r}")
            tasks[row["task_index"]] = row["task"]
        episodes = _read_lines(folder / "meta" / "episodes.jsonl")
        template = info.get("data_path", DATA_PATH)
        if not isinstance(template, str):
            raise ValueError(f"data_path must be a string, got {template!r}")
        import string

        fields = {f for _, f, _, _ in string.Formatter().parse(template) if f is not None}
        if not fields <= {"episode_chunk", "episode_index"}:  # no attribute or item look-ups
            raise ValueError(f"data_path {template!r} may name only {{episode_chunk}} and {{episode_index}}")
        if info.get("total_episodes") != len(episodes):
            raise ValueError(f"info.json says {info.get('total_episodes')!r} episodes, episodes.jsonl lists {len(episodes)}")
        chunk = info.get("chunks_size", CHUNKS_SIZE)
        if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
            raise ValueError(f"chunks_size must be a positive whole number, got {chunk!r}")
        k, out, index = layout.n_action, [], 0
        for e, entry in enumerate(episodes):
            if not isinstance(entry, dict):
                raise ValueError(f"episodes.jsonl line {e} is not an object")
            if entry.get("episode_index") != e:
                raise ValueError(f"episodes.jsonl line {e} is episode {entry.get('episode_index')!r}, expected {e}")
            path = folder / template.format(episode_chunk=e // chunk, episode_index=e)
            if folder.resolve() not in path.resolve().parents:
                raise ValueError(f"data_path {template!r} leads out of the dataset folder")
            if not path.exists():
                raise ValueError(f"episode {e}: {path.relative_to(folder)} is missing")
            table = _read_table(path, pq)
            n = entry.get("length")
            if table.num_rows != n:
                raise ValueError(f"episode {e}: {table.num_rows} frames, episodes.jsonl says {n!r}")
            state = _matrix(table, "observation.state", n, layout.dim - k, e)
            previous = _matrix(table, "observation.previous_action", n, k, e)
            for name, want in (("episode_index", np.full(n, e)), ("frame_index", np.arange(n)),
                               ("index", np.arange(index, index + n))):
                got = _column(table, name, e)
                if not np.array_equal(got, want):
                    raise ValueError(f"episode {e}: column {name!r} does not count as it must")
            task_ids = set(_column(table, "task_index", e).tolist())
            if len(task_ids) != 1 or next(iter(task_ids)) not in tasks:
                raise ValueError(f"episode {e}: task_index {sorted(task_ids)} is not one task of tasks.jsonl")
            label = tasks[next(iter(task_ids))]
            if entry.get("tasks") != [label]:
                raise ValueError(f"episode {e}: episodes.jsonl names tasks {entry.get('tasks')!r}, the frames {label!r}")
            mine = entry.get("hpsl", {})
            if not isinstance(mine, dict):
                raise ValueError(f"episode {e}: the 'hpsl' entry of episodes.jsonl is not an object")
            flags = {}
            for name in ("step_labels", "poses", "timestamps"):  # poses and timestamps: absent before they were
                flags[name] = mine.get(name, False)
                if not isinstance(flags[name], bool):
                    raise ValueError(f"episode {e}: 'hpsl' '{name}' must be true or false, got {flags[name]!r}")
            steps = None
            if flags["step_labels"]:
                if "step_label" not in table.column_names:
                    raise ValueError(f"episode {e}: the step_label column is missing")
                steps = table.column("step_label").to_pylist()
                if any(not isinstance(s, str) for s in steps):
                    raise ValueError(f"episode {e}: step_label holds empty entries")
            poses = _matrix(table, POSE, n, 3, e) if flags["poses"] else None
            timestamps = _column(table, "timestamp", e) if flags["timestamps"] else None
            if timestamps is not None and timestamps.dtype != np.float64:
                raise ValueError(f"episode {e}: column 'timestamp' must be float64, got {timestamps.dtype}")
            try:
                out.append(Demonstration(label=label, events=np.concatenate([previous, state], axis=1),
                                         layout=layout, rate=rate, step_labels=steps, poses=poses,
                                         timestamps=timestamps, **metadata_from_json(mine)))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"episode {e}: {exc}") from exc
            index += n
        if info.get("total_frames") != index:
            raise ValueError(f"info.json says {info.get('total_frames')!r} frames, the episodes hold {index}")
    except FileFormatError:
        raise
    except (*MALFORMED, OSError, pa.ArrowException) as exc:
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        raise FileFormatError(f"{folder}: inconsistent LeRobot-style dataset: {message}") from exc
    return out


def _column(table: Any, name: str, episode: int) -> np.ndarray:
    if name not in table.column_names:
        raise ValueError(f"episode {episode}: column {name!r} is missing")
    return np.asarray(table.column(name).to_numpy())


def _matrix(table: Any, name: str, n: int, width: int, episode: int) -> np.ndarray:
    """A fixed-size float64 list column as an ``(n, width)`` array, checked."""
    if name not in table.column_names:
        raise ValueError(f"episode {episode}: column {name!r} is missing")
    column = table.column(name).combine_chunks()
    import pyarrow as pa

    if not (pa.types.is_fixed_size_list(column.type) or pa.types.is_list(column.type)) \
            or column.type.value_type != pa.float64():
        raise ValueError(f"episode {episode}: column {name!r} must hold float64 lists, got {column.type}")
    if column.null_count:
        raise ValueError(f"episode {episode}: column {name!r} has empty rows")
    if pa.types.is_list(column.type) and np.any(np.asarray(column.value_lengths()) != width):
        raise ValueError(f"episode {episode}: column {name!r} rows must hold {width} numbers each")
    values = np.asarray(column.flatten().to_numpy(zero_copy_only=False), dtype=np.float64)
    if values.size != n * width:
        raise ValueError(f"episode {episode}: column {name!r} holds {values.size} numbers, expected {n} x {width}")
    values = values.reshape(n, width)
    if not np.all(np.isfinite(values)):
        raise ValueError(f"episode {episode}: column {name!r} holds NaN or inf")
    return values

