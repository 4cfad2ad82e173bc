"""Every consistency check of :meth:`FuzzyPSL.load`, one corrupted field at a time.

The base file is a real library (two contexts, two children). Each case changes one
field so that exactly one check must catch it, and where a check has a bound, the bound
itself must still load: a check off by one, two checks joined by the wrong operator, or
a message that no longer names the problem fails here.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from hpsl.errors import FileFormatError
from hpsl.psl import FuzzyPSL
from hpsl.testing import library_shape as shape
from hpsl.psl._io import load_arrays, save_arrays


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    psl = FuzzyPSL(0.5, 0.9)
    psl.learn(np.array([[0.0, 0.0], [1, 0], [2, 0], [2, 0]] * 3), context="A")
    psl.learn(np.array([[2.0, 0], [0, 0], [1, 0]]), context="B")
    path = tmp_path_factory.mktemp("base") / "lib.npz"
    psl.save(path)
    meta, arrays = load_arrays(path, "FuzzyPSL")
    assert meta["dim"] == 2 and meta["contexts"] == ["A", "B"] and len(arrays["parent"]) == 6
    assert arrays["parent"].tolist() == [-1, -1, -1, -1, 2, 3]
    return psl, meta, arrays


def write(tmp_path, meta, arrays, version=1, **changes):
    arrays = {k: np.asarray(changes.pop(k, v)) for k, v in arrays.items()}
    meta = {**meta, **changes}
    path = tmp_path / "x.npz"
    save_arrays(path, "FuzzyPSL", version, meta, arrays)
    return path


def refused(path, message):
    with pytest.raises(FileFormatError, match=re.escape(message)):
        FuzzyPSL.load(path)


def test_the_base_file_loads_back_the_same_library(tmp_path, base):
    psl, meta, arrays = base
    loaded = FuzzyPSL.load(write(tmp_path, meta, arrays))
    assert shape(loaded) == shape(psl) and loaded.contexts == ("A", "B")
    for i in range(len(psl)):
        for c in ("A", "B"):
            assert loaded.hypotheses[i].confidence(c) == psl.hypotheses[i].confidence(c)
    assert loaded._params() == psl._params()


def test_an_empty_library_saves_and_loads(tmp_path):
    path = tmp_path / "empty.npz"
    FuzzyPSL(0.3).save(path)
    loaded = FuzzyPSL.load(path)
    assert loaded.dim is None and len(loaded) == 0 and loaded.contexts == ()


def test_a_stray_array_and_another_version_are_refused(tmp_path, base):
    _, meta, arrays = base
    refused(write(tmp_path, meta, {**arrays, "extra": np.zeros(2)}),
            "x.npz: stray member 'extra', which a FuzzyPSL file does not hold")
    refused(write(tmp_path, meta, arrays, version=2), "x.npz has FuzzyPSL format version 2; supported: (1,)")


@pytest.mark.parametrize("dim", [0, -1, True, 2.0, "2"])
def test_dim_must_be_a_positive_whole_number(tmp_path, base, dim):
    _, meta, arrays = base
    refused(write(tmp_path, meta, arrays, dim=dim), f"x.npz: dim={dim!r} is not a whole number a library can hold")


def test_dim_is_bounded_by_the_load_cap(tmp_path, base, monkeypatch):
    # the empty buffers of a library of dimension D take D * 8 * 64 * 8 bytes
    _, meta, arrays = base
    path = write(tmp_path, meta, arrays)
    monkeypatch.setenv("HPSL_MAX_LOAD_BYTES", str(2 * 8 * 64 * 8))
    assert len(FuzzyPSL.load(path)) == 6
    monkeypatch.setenv("HPSL_MAX_LOAD_BYTES", str(2 * 8 * 64 * 8 - 1))
    refused(path, "x.npz: dim=2 is not a whole number a library can hold")


@pytest.mark.parametrize("name, bad, message", [
    ("parent", lambda a: a.astype(np.float64), "array 'parent' must be 1-D integer, got 1-D float64"),
    ("parent", lambda a: a[:, None], "array 'parent' must be 1-D integer, got 2-D int64"),
    ("cond", lambda a: a.astype(np.int64), "array 'cond' must be 2-D float, got 2-D int64"),
    ("cond", lambda a: a.ravel(), "array 'cond' must be 2-D float, got 1-D float64"),
    ("head", lambda a: a.astype(np.int32), "array 'head' must be 2-D float, got 2-D int32"),
    ("head", lambda a: a[None], "array 'head' must be 2-D float, got 3-D float64"),
    ("num", lambda a: a.astype(np.int64), "array 'num' must be 2-D float, got 2-D int64"),
    ("den", lambda a: a.astype(np.int64), "array 'den' must be 2-D float, got 2-D int64"),
    ("den", lambda a: a.ravel(), "array 'den' must be 2-D float, got 1-D float64"),
])
def test_each_array_has_its_kind_and_dimensions(tmp_path, base, name, bad, message):
    _, meta, arrays = base
    refused(write(tmp_path, meta, arrays, **{name: bad(arrays[name])}), f"x.npz: {message}")


def test_other_integer_and_float_widths_are_accepted(tmp_path):
    # the checks are on the kind (integer, float), not the width: int32 parents, float32 arrays
    psl = FuzzyPSL(0.5)
    psl.learn([[0.0], [1.0], [2.0]])
    path = tmp_path / "a.npz"
    psl.save(path)
    meta, arrays = load_arrays(path, "FuzzyPSL")
    arrays = {k: (v.astype(np.float32) if v.dtype.kind == "f" else v.astype(np.int32)) for k, v in arrays.items()}
    loaded = FuzzyPSL.load(write(tmp_path, meta, arrays))
    assert shape(loaded) == shape(psl)


@pytest.mark.parametrize("contexts", ["AB", ["A", "A"], {"A": 1, "B": 2}])
def test_contexts_must_be_a_list_of_distinct_names(tmp_path, base, contexts):
    _, meta, arrays = base
    refused(write(tmp_path, meta, arrays, contexts=contexts),
            f"x.npz: contexts {contexts!r} is not a list of distinct names")


@pytest.mark.parametrize("name, bad", [
    ("cond", lambda a: a[:-1]),
    ("cond", lambda a: np.concatenate([a, a[:, :1]], axis=1)),
    ("head", lambda a: a[:-1]),
    ("num", lambda a: a[:, :1]),
    ("num", lambda a: a[:-1]),
    ("den", lambda a: a[:, :1]),
    ("den", lambda a: a[:-1]),
])
def test_array_shapes_must_agree(tmp_path, base, name, bad):
    _, meta, arrays = base
    refused(write(tmp_path, meta, arrays, **{name: bad(arrays[name])}), "x.npz: array shapes are inconsistent")


@pytest.mark.parametrize("i, p", [(0, -2), (4, 4), (4, 5), (5, 9)])
def test_a_parent_is_minus_one_or_an_earlier_hypothesis(tmp_path, base, i, p):
    _, meta, arrays = base
    parent = arrays["parent"].copy()
    parent[i] = p
    refused(write(tmp_path, meta, arrays, parent=parent), f"x.npz: hypothesis {i} has invalid parent {p}")


def test_the_earliest_possible_parent_is_accepted(tmp_path, base):
    _, meta, arrays = base
    parent = arrays["parent"].copy()
    parent[5] = 4  # hypothesis 5 extends 4, created just before it
    loaded = FuzzyPSL.load(write(tmp_path, meta, arrays, parent=parent))
    assert loaded.hypotheses[5].parent == 4 and loaded.hypotheses[5].length == 3


@pytest.mark.parametrize("name", ["cond", "head", "num", "den"])
@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_no_array_holds_nan_or_inf(tmp_path, base, name, value):
    _, meta, arrays = base
    bad = arrays[name].copy()
    bad[1, 0] = value
    refused(write(tmp_path, meta, arrays, **{name: bad}), f"x.npz: array {name!r} holds NaN or inf")


@pytest.mark.parametrize("num, den", [
    (-1e-10, -1e-10),      # a negative count, however small
    (-1e-6, 0.0),          # a negative numerator
    (2.0, 1.0),            # more hits than matches
])
def test_confidences_outside_0_num_den_are_refused(tmp_path, base, num, den):
    _, meta, arrays = base
    n, d = arrays["num"].copy(), arrays["den"].copy()
    n[0, 0], d[0, 0] = num, den
    refused(write(tmp_path, meta, arrays, num=n, den=d), "x.npz: confidences outside 0 <= num <= den")


@pytest.mark.parametrize("num, den", [
    (-1e-9, 0.0),                          # the rounding tolerance below 0
    (1.0 * (1 + 1e-9) + 1e-12, 1.0),       # ... and above den
])
def test_confidences_within_rounding_of_the_bounds_are_accepted(tmp_path, base, num, den):
    _, meta, arrays = base
    n, d = arrays["num"].copy(), arrays["den"].copy()
    n[0, 0], d[0, 0] = num, den
    loaded = FuzzyPSL.load(write(tmp_path, meta, arrays, num=n, den=d))
    assert loaded._num[0, 0] == num and loaded._den[0, 0] == den


def test_a_missing_field_is_named(tmp_path, base):
    _, meta, arrays = base
    meta = {k: v for k, v in meta.items() if k != "dim"}
    refused(write(tmp_path, meta, arrays), "x.npz: malformed FuzzyPSL file (KeyError: 'dim')")
