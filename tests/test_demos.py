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
