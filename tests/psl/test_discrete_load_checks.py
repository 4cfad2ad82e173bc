"""Every consistency check of :meth:`DiscretePSL.load`, one corrupted field at a time.

The base file is a real library (learned from ``ABCC`` x 3 with ``max_length=3``). Each
case changes one field so that exactly one check must catch it, and the neighbouring
valid value (the bound itself) must still load: a check off by one, or two checks
joined by the wrong operator, fails here.
"""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.errors import FileFormatError
from hpsl.psl._io import load_arrays, save_arrays
from hpsl.psl.discrete import DiscretePSL

# ('A') => 'B' [3/3], ('B') => 'C' [3/3], ('C') => 'C' [3/5], ('C') => 'A' [2/4],
# ('B', 'C') => 'C' [2/2], ('C', 'C') => 'A' [1/1]; events A, B, C


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = DiscretePSL(max_length=3)
    d.learn(list("ABCC" * 3))
    path = tmp_path_factory.mktemp("base") / "lib.npz"
    d.save(path)
    meta, arrays = load_arrays(path, "DiscretePSL")
    assert meta["events"] == ["A", "B", "C"] and meta["n_hypotheses"] == 6
    return d, meta, arrays


def write(tmp_path, meta, arrays, **changes):
    arrays = {k: np.asarray(changes.pop(k, v)) for k, v in arrays.items()}
    meta = {**meta, **changes}
    path = tmp_path / "x.npz"
    save_arrays(path, "DiscretePSL", 1, meta, arrays)
    return path


def test_the_base_file_loads_back_the_same_library(tmp_path, base):
    d, meta, arrays = base
    loaded = DiscretePSL.load(write(tmp_path, meta, arrays))
    assert [(h.body, h.head, h.hits, h.matches) for h in loaded.hypotheses] == \
        [(h.body, h.head, h.hits, h.matches) for h in d.hypotheses]
    assert loaded.max_length == 3
    seq = list("CCABCCAB")
    assert loaded.evaluate(seq).predictions == d.evaluate(seq).predictions


@pytest.mark.parametrize("name", ["body_lengths", "body_events", "heads", "hits", "matches"])
def test_each_array_must_be_1d_integers(tmp_path, base, name):
    _, meta, arrays = base
    for bad in (arrays[name].astype(np.float64), arrays[name][None, :]):
        with pytest.raises(FileFormatError, match=f"array '{name}' is not a 1-D integer"):
            DiscretePSL.load(write(tmp_path, meta, arrays, **{name: bad}))
    # unsigned integers are integers
    if arrays[name].min() >= 0:
        DiscretePSL.load(write(tmp_path, meta, arrays, **{name: arrays[name].astype(np.uint32)}))


@pytest.mark.parametrize("name", ["body_lengths", "heads", "hits", "matches"])
def test_the_per_hypothesis_arrays_hold_n_hypotheses(tmp_path, base, name):
    _, meta, arrays = base
    with pytest.raises(FileFormatError, match="do not all hold 6 hypotheses"):
        DiscretePSL.load(write(tmp_path, meta, arrays, **{name: arrays[name][:-1]}))


def test_the_count_of_hypotheses_must_match(tmp_path, base):
    _, meta, arrays = base
    with pytest.raises(FileFormatError, match="do not all hold 5 hypotheses"):
        DiscretePSL.load(write(tmp_path, meta, arrays, n_hypotheses=5))


def test_body_lengths_must_be_positive_and_fit_the_body_events(tmp_path, base):
    _, meta, arrays = base
    lengths = arrays["body_lengths"]
    with pytest.raises(FileFormatError, match="body lengths do not fit"):
        DiscretePSL.load(write(tmp_path, meta, arrays, body_events=arrays["body_events"][:-1]))
    with pytest.raises(FileFormatError, match="body lengths do not fit"):  # same sum, one length 0
        DiscretePSL.load(write(tmp_path, meta, arrays, body_lengths=[0, 2, 1, 1, 2, 2]))
    assert lengths.sum() == len(arrays["body_events"])


@pytest.mark.parametrize("name", ["body_events", "heads"])
def test_event_indices_must_be_inside_the_table(tmp_path, base, name):
    _, meta, arrays = base
    for bad_value in (-1, 3):
        bad = arrays[name].copy()
        bad[0] = bad_value
        with pytest.raises(FileFormatError, match="outside the event table"):
            DiscretePSL.load(write(tmp_path, meta, arrays, **{name: bad}))
    # index 2 (the last event, C) is inside: the file loads (or fails for another reason)
    ok = arrays[name].copy()
    ok[0] = 2
    try:
        DiscretePSL.load(write(tmp_path, meta, arrays, **{name: ok}))
    except FileFormatError as exc:
        assert "outside" not in str(exc)


def test_hits_must_be_at_least_one_and_at_most_the_matches(tmp_path, base):
    _, meta, arrays = base
    hits, matches = arrays["hits"], arrays["matches"]
    zero = hits.copy()
    zero[-1] = 0
    with pytest.raises(FileFormatError, match="1 <= hits <= matches"):
        DiscretePSL.load(write(tmp_path, meta, arrays, hits=zero))
    over = hits.copy()
    over[2] = matches[2] + 1
    with pytest.raises(FileFormatError, match="1 <= hits <= matches"):
        DiscretePSL.load(write(tmp_path, meta, arrays, hits=over))
    equal = hits.copy()
    equal[2] = matches[2]  # hits == matches is allowed
    loaded = DiscretePSL.load(write(tmp_path, meta, arrays, hits=equal))
    assert loaded.hypotheses[2].hits == loaded.hypotheses[2].matches == 5


def test_max_length_is_checked_and_bounds_the_bodies(tmp_path, base):
    _, meta, arrays = base
    with pytest.raises(FileFormatError, match="max_length"):
        DiscretePSL.load(write(tmp_path, meta, arrays, max_length=0))
    with pytest.raises(FileFormatError, match="longer than max_length=1"):
        DiscretePSL.load(write(tmp_path, meta, arrays, max_length=1))
    assert DiscretePSL.load(write(tmp_path, meta, arrays, max_length=2)).max_length == 2
    assert DiscretePSL.load(write(tmp_path, meta, arrays, max_length=None)).max_length is None


def test_duplicates_and_orphans_are_refused(tmp_path, base):
    _, meta, arrays = base
    dup = dict(body_lengths=[1, 1], body_events=[0, 0], heads=[1, 1], hits=[1, 1], matches=[1, 1])
    with pytest.raises(FileFormatError, match="hypothesis 1 is a duplicate"):
        DiscretePSL.load(write(tmp_path, {**meta, "n_hypotheses": 2}, dup))
    orphan = dict(body_lengths=[1, 2], body_events=[0, 0, 1], heads=[1, 2], hits=[1, 1], matches=[1, 1])
    with pytest.raises(FileFormatError, match="hypothesis 1 has no shorter"):
        DiscretePSL.load(write(tmp_path, {**meta, "n_hypotheses": 2}, orphan))


def test_an_empty_library_loads(tmp_path, base):
    _, meta, arrays = base
    empty = {k: np.zeros(0, dtype=np.int64) for k in arrays}
    loaded = DiscretePSL.load(write(tmp_path, {**meta, "n_hypotheses": 0, "events": []}, empty))
    assert len(loaded) == 0 and loaded.predict(["A"]) is None


def test_incomplete_metadata_is_a_format_error(tmp_path, base):
    _, meta, arrays = base
    for drop in ("max_length", "events", "n_hypotheses"):
        with pytest.raises(FileFormatError, match="incomplete DiscretePSL file"):
            DiscretePSL.load(write(tmp_path, {k: v for k, v in meta.items() if k != drop}, arrays))
    with pytest.raises(FileFormatError, match="incomplete DiscretePSL file"):
        DiscretePSL.load(write(tmp_path, {**meta, "events": [{"set": [1]}, "B", "C"]}, arrays))
    path = tmp_path / "missing.npz"
    save_arrays(path, "DiscretePSL", 1, meta, {k: v for k, v in arrays.items() if k != "hits"})
    with pytest.raises(FileFormatError, match="incomplete DiscretePSL file"):
        DiscretePSL.load(path)


def test_an_orphan_message_says_why_it_cannot_come_from_learning(tmp_path, base):
    _, meta, arrays = base
    orphan = dict(body_lengths=[2], body_events=[0, 1], heads=[2], hits=[1], matches=[1])
    with pytest.raises(FileFormatError, match=r"hypothesis 0 has no shorter hypothesis ending its body, "
                                              r"which PSL learning always creates first$"):
        DiscretePSL.load(write(tmp_path, {**meta, "n_hypotheses": 1}, orphan))


def test_a_memory_file_stands_in_for_a_path():
    from hpsl.psl._io import MemoryFile

    empty = MemoryFile()
    assert empty.getvalue() == b"" and str(empty) == "in-memory file"
    named = MemoryFile(b"abc", name="embedded library")
    assert named.getvalue() == b"abc" and str(named) == "embedded library"
    d = DiscretePSL()
    d.learn(list("ABAB"))
    buf = MemoryFile(name="embedded library")
    d.save(buf)
    assert DiscretePSL.load(MemoryFile(buf.getvalue())).predict(["A"]) == "B"
    with pytest.raises(FileFormatError, match="^in-memory file is truncated, corrupt or not an hpsl file"):
        DiscretePSL.load(MemoryFile(b"not a zip file"))
