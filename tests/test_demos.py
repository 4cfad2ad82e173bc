"""Demonstrations: validation, exact save/load round trip, clear errors on bad files."""

import numpy as np
import pytest

from hpsl.demos import Demonstration, events_on_change, load_demonstrations, save_demonstrations
from hpsl.errors import FileFormatError
from hpsl.psl._io import save_arrays
from hpsl.robots import KheperaLike, KompaiLike


def _demo(label="ToTV", t=50, seed=0, labels=True):
    rng = np.random.default_rng(seed)
    layout = KompaiLike().layout
    ev = rng.normal(size=(t, layout.dim))
    ev[3, 5] = np.nextafter(1.0, 2.0)  # a value that a text format would round
    steps = tuple("ToTV" if i < t // 2 else "Wake" for i in range(t)) if labels else None
    return Demonstration(label=label, events=ev, layout=layout, rate=20.0, step_labels=steps)


def test_round_trip_is_exact(tmp_path):
    demos = [_demo(), _demo("Wake", 7, seed=1, labels=False),
             Demonstration("Load", np.zeros((3, 10)), KheperaLike().layout, rate=10,
                           step_labels=("load", "load", "é"))]
    path = save_demonstrations(tmp_path / "demos.npz", demos)
    back = load_demonstrations(path)
    assert back == demos
    for a, b in zip(back, demos):
        assert a.events.dtype == np.float64
        assert a.events.tobytes() == b.events.tobytes()
        assert a.layout == b.layout and a.rate == b.rate and a.step_labels == b.step_labels
    assert back[1].step_labels is None


def test_the_record_is_read_only_and_copies_its_input():
    ev = np.zeros((4, 22))
    d = Demonstration("x", ev, KompaiLike().layout, 20.0)
    ev[0, 0] = 5.0
    assert d.events[0, 0] == 0.0
    with pytest.raises(ValueError):
        d.events[0, 0] = 1.0
    assert d.duration == pytest.approx(0.2)
    assert d.actions.shape == (4, 2) and d.observations.shape == (4, 20)


@pytest.mark.parametrize("kwargs, message", [
    (dict(events=np.zeros((0, 22))), "non-empty"),
    (dict(events=np.zeros((5, 3))), "3 dimensions but the layout has 22"),
    (dict(events=np.full((2, 22), np.nan)), "NaN or inf"),
    (dict(rate=0.0), "rate must be a positive"),
    (dict(label=""), "label must be a non-empty string"),
    (dict(step_labels=("a",)), "1 step labels for 5 events"),
])
def test_bad_demonstrations_are_refused(kwargs, message):
    args = dict(label="x", events=np.zeros((5, 22)), layout=KompaiLike().layout, rate=20.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        Demonstration(**args)


def test_bad_files_raise_file_format_error(tmp_path):
    good = save_demonstrations(tmp_path / "d.npz", [_demo()])
    truncated = tmp_path / "t.npz"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(FileFormatError, match="truncated, corrupt"):
        load_demonstrations(truncated)
    other = save_arrays(tmp_path / "o.npz", "FuzzyPSL", 1, {}, {"a": np.zeros(2)})
    with pytest.raises(FileFormatError, match="holds a 'FuzzyPSL'"):
        load_demonstrations(other)
    broken = save_arrays(tmp_path / "b.npz", "Demonstrations", 1,
                         {"count": 1, "demonstrations": [{"label": "x", "rate": 20.0,
                                                          "layout": {}, "step_labels": False}]},
                         {"events_0": np.zeros((2, 22))})
    with pytest.raises(FileFormatError, match="inconsistent demonstrations file"):
        load_demonstrations(broken)
    with pytest.raises(FileNotFoundError):
        load_demonstrations(tmp_path / "missing.npz")


def test_save_refuses_nothing_and_non_demonstrations(tmp_path):
    with pytest.raises(ValueError, match="at least one"):
        save_demonstrations(tmp_path / "x.npz", [])
    with pytest.raises(TypeError, match="not a Demonstration"):
        save_demonstrations(tmp_path / "x.npz", [object()])


def test_events_on_change_drops_repeats_and_small_moves():
    layout = KheperaLike().layout  # eps: 0.016 m/s for wheels, 0.5 for levels
    ev = np.zeros((6, 10))
    ev[2, 2] = 1.0            # observation leaves the cone
    ev[3, 2] = 1.0            # same as kept event: dropped
    ev[4, 2] = 1.0
    ev[4, 0] = 0.01           # action changes (even by less than eps): kept
    ev[5] = ev[4]             # repeat: dropped
    d = Demonstration("x", ev, layout, 10.0, step_labels=list("abcdef"))
    sparse = events_on_change(d)
    np.testing.assert_array_equal(sparse.events, ev[[0, 2, 4]])
    assert sparse.step_labels == ("a", "c", "e") and sparse.rate == 10.0
    # keep_last: the final standstill stays two events long, so "stopped => stopped" is learned
    ending = events_on_change(d, keep_last=True)
    np.testing.assert_array_equal(ending.events, ev[[0, 2, 4, 5]])
    assert ending.step_labels == ("a", "c", "e", "f")
    assert events_on_change(Demonstration("y", ev[:5], layout, 10.0), keep_last=True).events.shape[0] == 3


_ENTRY = {"label": "x", "rate": 20.0, "layout": KompaiLike().layout.to_json(),
          "step_labels": False}


@pytest.mark.parametrize("meta, arrays, message", [
    ({"count": 1, "demonstrations": [dict(_ENTRY, step_labels=True)]},
     {"events_0": np.zeros((2, 22)), "step_labels_0": np.array([1, 2])},
     r"'step_labels_0' must be 1-D unicode, got 1-D int64"),
    ({"count": 1, "demonstrations": [dict(_ENTRY, step_labels=True)]},
     {"events_0": np.zeros((2, 22)), "step_labels_0": np.array([["a", "b"]])},
     r"'step_labels_0' must be 1-D unicode, got 2-D"),
    ({"count": 1, "demonstrations": [_ENTRY]},
     {"events_0": np.zeros((2, 22)) + 1j}, r"'events_0' must be 2-D float64, got 2-D complex"),
    ({"count": 1, "demonstrations": [_ENTRY]},
     {"events_0": np.zeros((2, 22), dtype=np.int8)}, r"'events_0' must be 2-D float64"),
    ({"count": 1, "demonstrations": [_ENTRY]},
     {"events_0": np.zeros((2, 22), dtype=np.float32)}, r"'events_0' must be 2-D float64"),
    ({"count": 1, "demonstrations": [_ENTRY]},
     {"events_0": np.zeros((2, 22, 1))}, r"'events_0' must be 2-D float64, got 3-D"),
    ({"count": 1, "demonstrations": [dict(_ENTRY, step_labels="no")]},
     {"events_0": np.zeros((2, 22))}, r"needs a true/false 'step_labels'"),
    ({"count": 1, "demonstrations": [_ENTRY]},
     {"events_0": np.zeros((2, 22)), "events_1": np.zeros((2, 22))},
     r"\['events_1'\] belong to no demonstration"),
    ({"count": "1", "demonstrations": [_ENTRY]},
     {"events_0": np.zeros((2, 22))}, r"count must be a whole number, got '1'"),
    ({"count": 1, "demonstrations": {"a": 1}}, {}, r"no list of demonstrations"),
    ([1, 2], {}, r"no list of demonstrations"),
])
def test_foreign_arrays_and_headers_are_refused(tmp_path, meta, arrays, message):
    path = save_arrays(tmp_path / "f.npz", "Demonstrations", 1, meta, arrays)
    with pytest.raises(FileFormatError, match=message):
        load_demonstrations(path)


def test_step_labels_with_control_characters_are_refused():
    # numpy's unicode arrays drop a trailing NUL: "a\x00" would load back as "a".
    with pytest.raises(ValueError, match=r"step label 0 .* control character"):
        Demonstration("x", np.zeros((2, 22)), KompaiLike().layout, 20.0,
                      step_labels=["a\x00", "b"])


# ------------------------------------------------------------------ poses, timestamps, world, start, seed
def _posed(label="ToTV", t=6, seed=0):
    rng = np.random.default_rng(seed)
    layout = KheperaLike().layout
    return Demonstration(label, rng.normal(size=(t, layout.dim)), layout, 10.0,
                         poses=rng.normal(size=(t, 3)) / 3.0, timestamps=np.cumsum(rng.uniform(0.05, 0.15, t)),
                         world="corridor", start="start", start_pose=(0.1 / 3.0, 0.2, -1.0),
                         seed=2 ** 64 - 1, spawn_key=(3, 0))


def test_poses_timestamps_and_where_it_started_round_trip_exactly(tmp_path):
    demos = [_posed(), _demo("Wake", 7, seed=1, labels=False), _posed("Load", 3, seed=2)]
    back = load_demonstrations(save_demonstrations(tmp_path / "d.npz", demos))
    assert back == demos
    assert back[0].poses.tobytes() == demos[0].poses.tobytes() and back[0].poses.dtype == np.float64
    assert back[0].timestamps.tobytes() == demos[0].timestamps.tobytes()
    assert (back[0].world, back[0].start, back[0].start_pose, back[0].seed, back[0].spawn_key) == \
        ("corridor", "start", (0.1 / 3.0, 0.2, -1.0), 2 ** 64 - 1, (3, 0))
    # a demonstration without them keeps them absent
    assert (back[1].poses, back[1].timestamps, back[1].world, back[1].start, back[1].start_pose, back[1].seed,
            back[1].spawn_key) == (None, None, None, None, None, None, ())
    np.testing.assert_array_equal(back[1].times, np.arange(7) / 20.0)
    assert back[0].times is back[0].timestamps
    # the record is read-only and a changed field makes another demonstration
    with pytest.raises(ValueError):
        back[0].poses[0, 0] = 1.0
    import attrs

    assert attrs.evolve(back[0], seed=5) != demos[0] and attrs.evolve(back[0], poses=None) != demos[0]


def test_a_file_from_before_poses_loads_with_them_absent():
    """tests/data/demonstrations-v1.npz was written by hpsl at ce080ba (format version 1)."""
    from pathlib import Path

    rng = np.random.default_rng(11)
    layout = KheperaLike().layout
    expected = [Demonstration("Load", rng.normal(size=(6, layout.dim)), layout, 10.0,
                              step_labels=["load"] * 3 + ["corridor"] * 3),
                Demonstration("Unload", rng.normal(size=(4, layout.dim)), layout, 10.0)]
    back = load_demonstrations(Path(__file__).parent / "data" / "demonstrations-v1.npz")
    assert back == expected and all(d.poses is None and d.seed is None and d.world is None for d in back)


@pytest.mark.parametrize("kwargs, message", [
    (dict(poses=np.zeros((4, 3))), "4 poses for 5 events"),
    (dict(poses=np.zeros((5, 2))), r"poses must be a \(T, 3\) array"),
    (dict(poses=np.full((5, 3), np.inf)), "poses hold NaN or inf"),
    (dict(timestamps=np.arange(4.0)), "4 timestamps for 5 events"),
    (dict(timestamps=np.array([0, 1, 1, 2, 3.0])), "timestamps must increase strictly"),
    (dict(timestamps=np.array([0, 1, 2, 3, np.nan])), "timestamps hold NaN or inf"),
    (dict(timestamps=np.zeros((5, 1))), r"timestamps must be a \(T,\) array"),
    (dict(world=""), "world must be a non-empty string"),
    (dict(world=3), "world must be a non-empty string"),
    (dict(start="a\nb"), "start 'a\\\\nb' holds a control character"),
    (dict(start_pose=(1.0, 2.0)), "start_pose must be three numbers"),
    (dict(start_pose="abc"), "start_pose must be three numbers"),
    (dict(start_pose=(1.0, 2.0, np.nan)), "start_pose must be finite"),
    (dict(seed=-1), r"seed must be a whole number in \[0, 2\*\*64\)"),
    (dict(seed=2 ** 64), r"seed must be a whole number"),
    (dict(seed=True), r"seed must be a whole number"),
    (dict(seed=1.0), r"seed must be a whole number"),
    (dict(seed=1, spawn_key=(1, -2)), "a spawn_key entry must be a whole number"),
    (dict(seed=1, spawn_key="12"), "spawn_key must be a sequence"),
    (dict(spawn_key=(1,)), "a spawn_key needs a seed"),
])
def test_bad_poses_and_metadata_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Demonstration("x", np.zeros((5, 22)), KompaiLike().layout, 20.0, **kwargs)


def test_events_on_change_keeps_the_poses_and_times_of_the_events_it_keeps():
    layout = KheperaLike().layout
    ev = np.zeros((6, layout.dim))
    ev[2, 0] = ev[3, 0] = 1.0  # the action changes at 2 and back at 4
    ev[4:, 0] = 0.0
    d = Demonstration("x", ev, layout, 10.0, poses=np.arange(18.0).reshape(6, 3), timestamps=np.arange(6) * 0.1,
                      world="room", start="a", start_pose=(0.0, 1.0, 2.0), seed=7, spawn_key=(1,))
    kept = events_on_change(d, keep_last=True)
    np.testing.assert_array_equal(kept.poses, d.poses[[0, 2, 4, 5]])
    np.testing.assert_array_equal(kept.timestamps, d.timestamps[[0, 2, 4, 5]])
    assert (kept.world, kept.start, kept.start_pose, kept.seed, kept.spawn_key) == ("room", "a", (0.0, 1.0, 2.0), 7, (1,))


_POSED = dict(_ENTRY, poses=True, timestamps=True)


@pytest.mark.parametrize("entry, arrays, message", [
    (dict(_ENTRY, poses="yes"), {}, r"demonstration 0: 'poses' must be true or false, got 'yes'"),
    (_POSED, {"timestamps_0": np.arange(2.0)}, r"array 'poses_0' is missing"),
    (_POSED, {"poses_0": np.zeros((2, 3), np.float32), "timestamps_0": np.arange(2.0)},
     r"'poses_0' must be 2-D float64"),
    (_POSED, {"poses_0": np.zeros((2, 4)), "timestamps_0": np.arange(2.0)}, r"demonstration 0: poses must be a \(T, 3\)"),
    (_POSED, {"poses_0": np.zeros((2, 3)), "timestamps_0": np.zeros(2)}, r"demonstration 0: .*increase strictly"),
    (_ENTRY, {"poses_0": np.zeros((2, 3))}, r"\['poses_0'\] belong to no demonstration"),
    (dict(_ENTRY, seed="12"), {}, r"demonstration 0: seed must be a whole number"),
    (dict(_ENTRY, seed=3.0), {}, r"demonstration 0: seed must be a whole number"),
    (dict(_ENTRY, start_pose={"x": 1, "y": 2, "h": 3}), {}, r"demonstration 0: start_pose must be three numbers"),
    (dict(_ENTRY, world=["apartment"]), {}, r"demonstration 0: world must be a non-empty string"),
    (dict(_ENTRY, spawn_key=[1]), {}, r"demonstration 0: .*a spawn_key needs a seed"),
])
def test_bad_poses_or_metadata_in_a_file_are_named(tmp_path, entry, arrays, message):
    meta = {"count": 1, "demonstrations": [entry]}
    path = save_arrays(tmp_path / "f.npz", "Demonstrations", 2, meta, {"events_0": np.zeros((2, 22)), **arrays})
    with pytest.raises(FileFormatError, match=message):
        load_demonstrations(path)


def test_a_file_with_poses_survives_a_seeded_fuzz(tmp_path):
    from hpsl._mutate import mutants

    original = save_demonstrations(tmp_path / "d.npz", [_posed(), _posed("Load", 3, seed=2)]).read_bytes()
    target, refused, escaped = tmp_path / "mutant.npz", 0, []
    for i, (family, data) in enumerate(mutants(original, 120, seed=5)):
        target.write_bytes(data)
        try:
            load_demonstrations(target)
        except FileFormatError:
            refused += 1
        except Exception as exc:  # noqa: BLE001 - what the fuzz looks for
            escaped.append(f"mutant {i} ({family}): {type(exc).__name__}: {exc}"[:300])
    assert not escaped, "\n".join(escaped)
    assert refused > 60


def test_events_on_change_takes_any_demonstration_like_record():
    from hpsl.testing import ScriptedDemonstration

    layout = KheperaLike().layout
    ev = np.zeros((4, layout.dim))
    ev[2, 0] = 1.0
    kept = events_on_change(ScriptedDemonstration("s", ev, layout, 10.0, step_labels=("a",) * 4))
    assert isinstance(kept, Demonstration) and kept.poses is None and kept.seed is None
    np.testing.assert_array_equal(kept.events, ev[[0, 2, 3]])
