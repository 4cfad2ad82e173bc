"""LeRobot-style export and import of demonstrations: a lossless round trip, bad folders named."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hpsl.demos import Demonstration
from hpsl.errors import FileFormatError
from hpsl.robots.base import EventLayout

pa = pytest.importorskip("pyarrow")
import pyarrow.parquet as pq  # noqa: E402

from hpsl.lerobot import export_lerobot, import_lerobot  # noqa: E402

LAYOUT = EventLayout(names=("v", "omega", "laser_0", "laser_1", "laser_2"), units=("m/s", "rad/s", "m", "m", "m"),
                     n_action=2, eps=(0.1, 0.1, 0.8, 0.8, 0.8))


def _demos():
    rng = np.random.default_rng(7)
    # values no float32 holds: a float32 store would change them
    return [Demonstration("ToTV", rng.normal(size=(25, 5)) / 3.0, LAYOUT, 20.0, step_labels=["ToTV"] * 5 + ["Wake"] * 20),
            Demonstration("Serve", rng.normal(size=(9, 5)) * 1e-7 + 1.0, LAYOUT, 20.0),
            Demonstration("ToTV", np.full((3, 5), 0.1), LAYOUT, 20.0)]


def test_round_trip_is_exact_and_the_layout_is_lerobots(tmp_path):
    demos = _demos()
    folder = export_lerobot(demos, tmp_path / "ds", robot_type="kompai")
    back = import_lerobot(folder)
    assert back == demos  # labels, step labels, layout, rate and every float bit
    import hpsl.demos

    assert hpsl.demos.import_lerobot(hpsl.demos.export_lerobot(demos, tmp_path / "via-demos")) == demos
    info = json.loads((folder / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v2.1" and info["fps"] == 20.0 and info["robot_type"] == "kompai"
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (3, 37, 2)
    assert info["features"]["observation.state"]["names"] == ["laser_0", "laser_1", "laser_2"]
    tasks = [json.loads(line) for line in (folder / "meta" / "tasks.jsonl").read_text().splitlines()]
    assert tasks == [{"task_index": 0, "task": "ToTV"}, {"task_index": 1, "task": "Serve"}]
    episodes = [json.loads(line) for line in (folder / "meta" / "episodes.jsonl").read_text().splitlines()]
    assert [(e["episode_index"], e["tasks"], e["length"]) for e in episodes] == [(0, ["ToTV"], 25), (1, ["Serve"], 9),
                                                                                  (2, ["ToTV"], 3)]
    table = pq.read_table(folder / "data" / "chunk-000" / "episode_000001.parquet")
    assert table.column("index").to_pylist() == list(range(25, 34))
    assert table.column("task_index").to_pylist() == [1] * 9
    assert np.allclose(table.column("timestamp").to_numpy(), np.arange(9) / 20.0)
    action = np.array(table.column("action").to_pylist())  # u_t: the next frame's u_{t-1}, the last repeated
    assert np.array_equal(action[:-1], demos[1].events[1:, :2]) and np.array_equal(action[-1], demos[1].events[-1, :2])
    assert table.column("step_label").to_pylist() == [None] * 9
    stats = json.loads((folder / "meta" / "stats.json").read_text())
    every = np.concatenate([d.events[:, 2:] for d in demos])
    assert np.allclose(stats["observation.state"]["mean"], every.mean(axis=0))
    assert stats["observation.state"]["count"] == [37]
    per_episode = [json.loads(line) for line in (folder / "meta" / "episodes_stats.jsonl").read_text().splitlines()]
    assert np.allclose(per_episode[0]["stats"]["observation.previous_action"]["max"], demos[0].events[:, :2].max(axis=0))


def test_export_refuses_what_one_dataset_cannot_hold(tmp_path):
    demos = _demos()
    other = EventLayout(names=("v", "omega", "ir"), units=("m/s", "rad/s", "1"), n_action=2, eps=(0.1, 0.1, 0.1))
    with pytest.raises(ValueError, match="demonstration 1 .* another event layout"):
        export_lerobot([demos[0], Demonstration("x", np.zeros((2, 3)), other, 20.0)], tmp_path / "a")
    with pytest.raises(ValueError, match="at 10 Hz"):
        export_lerobot([demos[0], Demonstration("x", np.zeros((2, 5)), LAYOUT, 10.0)], tmp_path / "a")
    with pytest.raises(ValueError, match="at least one"):
        export_lerobot([], tmp_path / "a")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("mine")
    with pytest.raises(FileExistsError, match="not an empty folder"):
        export_lerobot(demos, tmp_path / "full")
    assert (tmp_path / "full" / "keep.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full"]  # no half-written folder left
    (tmp_path / "empty").mkdir()
    assert import_lerobot(export_lerobot(demos, tmp_path / "empty")) == demos


def test_import_names_what_is_wrong(tmp_path):
    with pytest.raises(FileNotFoundError):
        import_lerobot(tmp_path / "nope")
    folder = export_lerobot(_demos(), tmp_path / "ds")
    (folder / "data" / "chunk-000" / "episode_000002.parquet").unlink()
    with pytest.raises(FileFormatError, match="episode 2: data/chunk-000/episode_000002.parquet is missing"):
        import_lerobot(folder)
    folder = export_lerobot(_demos(), tmp_path / "ds2")
    info = json.loads((folder / "meta" / "info.json").read_text())
    del info["hpsl"]
    (folder / "meta" / "info.json").write_text(json.dumps(info))
    with pytest.raises(FileFormatError, match="not written by hpsl"):
        import_lerobot(folder)
    folder = export_lerobot(_demos(), tmp_path / "ds3")
    path = folder / "data" / "chunk-000" / "episode_000000.parquet"
    table = pq.read_table(path)
    state = np.array(table.column("observation.state").to_pylist(), dtype=np.float32)
    table = table.set_column(table.column_names.index("observation.state"), "observation.state",
                             pa.array(state.tolist(), pa.list_(pa.float32())))
    pq.write_table(table, path)
    with pytest.raises(FileFormatError, match="'observation.state' must hold float64 lists"):
        import_lerobot(folder)
    (folder / "meta" / "info.json").write_text("{not json")
    with pytest.raises(FileFormatError, match="info.json is not valid JSON"):
        import_lerobot(folder)


# ------------------------------------------------------------------ poses, timestamps, world, start, seed
def _posed():
    rng = np.random.default_rng(8)
    demos = _demos()
    return [Demonstration("ToTV", demos[0].events, LAYOUT, 20.0, step_labels=demos[0].step_labels,
                          poses=rng.normal(size=(25, 3)) / 7.0, timestamps=0.05 * np.arange(25) + 1e-9 * rng.random(25),
                          world="apartment", start="2", start_pose=(1 / 3, 2 / 3, -0.1), seed=123, spawn_key=(4,)),
            demos[1],  # no poses: empty pose rows
            Demonstration("Serve", np.full((2, 5), 0.3), LAYOUT, 20.0, poses=np.ones((2, 3)), world="apartment",
                          seed=0)]


def test_poses_timestamps_and_where_it_started_round_trip_exactly(tmp_path):
    demos = _posed()
    folder = export_lerobot(demos, tmp_path / "ds")
    back = import_lerobot(folder)
    assert back == demos and back[0].poses.tobytes() == demos[0].poses.tobytes()
    assert back[0].timestamps.tobytes() == demos[0].timestamps.tobytes()
    assert back[1].poses is None and back[1].timestamps is None and back[1].world is None
    assert back[2].timestamps is None and (back[2].world, back[2].start, back[2].seed) == ("apartment", None, 0)
    info = json.loads((folder / "meta" / "info.json").read_text())
    assert info["features"]["observation.pose"] == {"dtype": "float64", "shape": [3], "names": ["x", "y", "heading"]}
    table = pq.read_table(folder / "data" / "chunk-000" / "episode_000000.parquet")
    assert np.array_equal(np.array(table.column("observation.pose").to_pylist()), demos[0].poses)
    assert np.array_equal(table.column("timestamp").to_numpy(), demos[0].timestamps)  # the recorded times
    empty = pq.read_table(folder / "data" / "chunk-000" / "episode_000001.parquet")
    assert empty.column("observation.pose").null_count == 9
    assert np.array_equal(empty.column("timestamp").to_numpy(), np.arange(9) / 20.0)
    episodes = [json.loads(line) for line in (folder / "meta" / "episodes.jsonl").read_text().splitlines()]
    assert episodes[0]["hpsl"] == {"step_labels": True, "poses": True, "timestamps": True, "world": "apartment",
                                   "start": "2", "start_pose": [1 / 3, 2 / 3, -0.1], "seed": 123, "spawn_key": [4]}
    per_episode = [json.loads(line) for line in (folder / "meta" / "episodes_stats.jsonl").read_text().splitlines()]
    assert np.allclose(per_episode[0]["stats"]["observation.pose"]["mean"], demos[0].poses.mean(axis=0))
    assert "observation.pose" not in per_episode[1]["stats"]
    stats = json.loads((folder / "meta" / "stats.json").read_text())
    assert stats["observation.pose"]["count"] == [27]


def test_a_dataset_from_before_poses_imports_with_them_absent():
    """tests/data/lerobot-v1 was written by hpsl at ce080ba (before poses, timestamps and seeds were exported)."""
    from pathlib import Path

    from hpsl.robots import KheperaLike

    rng = np.random.default_rng(11)
    layout = KheperaLike().layout
    expected = [Demonstration("Load", rng.normal(size=(6, layout.dim)), layout, 10.0,
                              step_labels=["load"] * 3 + ["corridor"] * 3),
                Demonstration("Unload", rng.normal(size=(4, layout.dim)), layout, 10.0)]
    assert import_lerobot(Path(__file__).parent / "data" / "lerobot-v1") == expected


def _edit(folder, name, change):
    path = folder / "meta" / name
    if name.endswith(".jsonl"):
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        change(rows)
        path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    else:
        obj = json.loads(path.read_text())
        change(obj)
        path.write_text(json.dumps(obj))


@pytest.mark.parametrize("name, change, message", [
    ("episodes.jsonl", lambda rows: rows[0]["hpsl"].update(poses="yes"), r"episode 0: 'hpsl' 'poses' must be true or false"),
    ("episodes.jsonl", lambda rows: rows[1]["hpsl"].update(poses=True), r"episode 1: column 'observation.pose' has empty rows"),
    ("episodes.jsonl", lambda rows: rows[0]["hpsl"].update(seed=-3), r"episode 0: seed must be a whole number"),
    ("episodes.jsonl", lambda rows: rows[0]["hpsl"].update(start_pose=[1, 2]), r"episode 0: start_pose must be three"),
    ("episodes.jsonl", lambda rows: rows[0].update(hpsl=[1]), r"episode 0: the 'hpsl' entry of episodes.jsonl"),
    ("episodes.jsonl", lambda rows: rows.__setitem__(0, 5), r"episodes.jsonl line 0 is not an object"),
    ("info.json", lambda info: info.update(data_path="{episode_index.__class__}"), r"may name only"),
    ("info.json", lambda info: info.update(data_path="../{episode_index}.parquet"), r"leads out of the dataset"),
    ("info.json", lambda info: info.update(chunks_size=0), r"chunks_size must be a positive whole number"),
    ("tasks.jsonl", lambda rows: rows[0].update(task=None), r"tasks.jsonl: each line needs"),
])
def test_bad_poses_or_metadata_in_a_dataset_are_named(tmp_path, name, change, message):
    folder = export_lerobot(_posed(), tmp_path / "ds")
    _edit(folder, name, change)
    with pytest.raises(FileFormatError, match=message):
        import_lerobot(folder)


def test_bad_parquet_and_json_are_file_format_errors(tmp_path):
    folder = export_lerobot(_posed(), tmp_path / "ds")
    path = folder / "data" / "chunk-000" / "episode_000000.parquet"
    table = pq.read_table(path)
    times = table.column("timestamp").to_numpy().copy()
    times[3] = times[2]
    pq.write_table(table.set_column(table.column_names.index("timestamp"), "timestamp", pa.array(times)), path)
    with pytest.raises(FileFormatError, match="episode 0: demonstration .ToTV.: timestamps must increase strictly"):
        import_lerobot(folder)
    path.write_bytes(b"PAR1 not really")
    with pytest.raises(FileFormatError, match="episode_000000.parquet is not a readable Parquet file"):
        import_lerobot(folder)
    path.unlink()
    path.mkdir()
    with pytest.raises(FileFormatError, match="is a directory"):
        import_lerobot(folder)
    (folder / "meta" / "info.json").write_text('{"hpsl": ' + "[" * 100 + "]" * 100 + "}")
    with pytest.raises(FileFormatError, match="nested deeper than 64 levels"):
        import_lerobot(folder)


def test_mutated_dataset_files_load_or_are_file_format_errors(tmp_path):
    from hpsl._mutate import byte_mutant

    original = export_lerobot(_posed(), tmp_path / "ds")
    files = sorted(p.relative_to(original) for p in original.rglob("*") if p.is_file())
    rng = np.random.default_rng(4)
    escaped, refused = [], 0
    for i in range(60):
        target = tmp_path / f"m{i}"
        import shutil

        shutil.copytree(original, target)
        victim = target / files[i % len(files)]
        victim.write_bytes(byte_mutant(victim.read_bytes(), rng))
        try:
            import_lerobot(target)
        except FileFormatError:
            refused += 1
        except Exception as exc:  # noqa: BLE001 - what the fuzz looks for
            escaped.append(f"mutant {i} ({victim.name}): {type(exc).__name__}: {exc}"[:300])
        shutil.rmtree(target)
    assert not escaped, "\n".join(escaped)
    assert refused > 20
