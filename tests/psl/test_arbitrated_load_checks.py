"""Every consistency check of :meth:`ArbitratedPSL.load`, one corrupted field at a time.

The base file is a real library (``ABCC`` x 4, eager 2, max_length 3, prune 3,
patience 4). Each case breaks one field so that one check must catch it; the valid
bound beside it must load.
"""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.errors import FileFormatError
from hpsl.psl._io import load_arrays, save_arrays
from hpsl.psl.arbitrated import ArbitratedPSL

NAMES = ("parent", "key", "best", "record", "pruned", "count_node", "count_event", "count")


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    a = ArbitratedPSL(eager=2, max_length=3, prune=3, patience=4)
    a.learn(list("ABCC" * 4))
    path = tmp_path_factory.mktemp("base") / "arb.npz"
    a.save(path)
    meta, arrays = load_arrays(path, "ArbitratedPSL")
    return a, meta, arrays


def write(tmp_path, meta, arrays, version=1, **changes):
    arrays = {k: np.asarray(changes.pop(k, v)) for k, v in arrays.items()}
    path = tmp_path / "x.npz"
    save_arrays(path, "ArbitratedPSL", version, {**meta, **changes}, arrays)
    return path


def test_parameters_and_counts_come_back(tmp_path, base):
    a, meta, arrays = base
    b = ArbitratedPSL.load(write(tmp_path, meta, arrays, pruned_total=5))
    assert repr(b) == repr(a) == f"ArbitratedPSL(eager=2, max_length=3, prune=3, patience=4, bodies={len(a)})"
    assert b.pruned == 5
    seq = list("CCABCCAB")
    assert b.evaluate(seq).predictions == a.evaluate(seq).predictions
    assert b.probability(["B", "C"], "C") == a.probability(["B", "C"], "C")


def test_version_and_stray_members_are_refused(tmp_path, base):
    _, meta, arrays = base
    with pytest.raises(FileFormatError, match="ArbitratedPSL format version 2; supported: \\(1,\\)"):
        ArbitratedPSL.load(write(tmp_path, meta, arrays, version=2))
    path = tmp_path / "stray.npz"
    save_arrays(path, "ArbitratedPSL", 1, meta, {**arrays, "extra": np.zeros(2)})
    with pytest.raises(FileFormatError, match="stray member 'extra'"):
        ArbitratedPSL.load(path)


@pytest.mark.parametrize("value", [-1, True, 1.5, "3"])
def test_pruned_total_must_be_a_whole_number(tmp_path, base, value):
    _, meta, arrays = base
    with pytest.raises(FileFormatError, match=r"incomplete ArbitratedPSL file \(ValueError\(.pruned_total must "
                                              r"be a whole number >= 0, got"):
        ArbitratedPSL.load(write(tmp_path, meta, arrays, pruned_total=value))


def test_missing_metadata_is_incomplete(tmp_path, base):
    _, meta, arrays = base
    for drop in ("eager", "max_length", "prune", "patience", "pruned_total", "events"):
        with pytest.raises(FileFormatError, match=r"x\.npz: incomplete ArbitratedPSL file \(KeyError"):
            ArbitratedPSL.load(write(tmp_path, {k: v for k, v in meta.items() if k != drop}, arrays))
    with pytest.raises(FileFormatError, match=r"incomplete ArbitratedPSL file \(ValueError\('patience"):
        ArbitratedPSL.load(write(tmp_path, meta, arrays, patience=0))


@pytest.mark.parametrize("name", NAMES)
def test_each_array_must_be_1d_integers(tmp_path, base, name):
    _, meta, arrays = base
    for bad in (arrays[name].astype(np.float64), arrays[name][None, :]):
        with pytest.raises(FileFormatError, match=f"x\\.npz: array '{name}' is not a 1-D integer array$"):
            ArbitratedPSL.load(write(tmp_path, meta, arrays, **{name: bad}))


@pytest.mark.parametrize("name", NAMES)
def test_node_and_count_arrays_agree_in_length(tmp_path, base, name):
    _, meta, arrays = base
    with pytest.raises(FileFormatError, match="x\\.npz: the node or count arrays differ in length$"):
        ArbitratedPSL.load(write(tmp_path, meta, arrays, **{name: arrays[name][:-1]}))


@pytest.mark.parametrize("name", ["key", "best", "count_event"])
def test_event_indices_are_inside_the_table(tmp_path, base, name):
    _, meta, arrays = base
    n_events = len(meta["events"])
    for value in (-1, n_events):
        bad = arrays[name].copy()
        bad[-1] = value
        with pytest.raises(FileFormatError, match=f"an event index in '{name}' is outside the table$"):
            ArbitratedPSL.load(write(tmp_path, meta, arrays, **{name: bad}))


def test_parents_come_first_and_keys_are_unique(tmp_path, base):
    _, meta, arrays = base
    for value, message in ((-2, "node 0 has parent -2, not an earlier node"),
                           (0, "node 0 has parent 0, not an earlier node")):
        bad = arrays["parent"].copy()
        bad[0] = value
        with pytest.raises(FileFormatError, match=message):
            ArbitratedPSL.load(write(tmp_path, meta, arrays, **{"parent": bad}))
    key = arrays["key"].copy()
    key[1] = key[0]  # two roots with one key
    assert arrays["parent"][0] == arrays["parent"][1] == -1
    with pytest.raises(FileFormatError, match="node 1 duplicates a key of its parent$"):
        ArbitratedPSL.load(write(tmp_path, meta, arrays, key=key))


def test_counts_refer_to_nodes_and_heads_are_the_most_frequent(tmp_path, base):
    _, meta, arrays = base
    n = len(arrays["parent"])
    node = arrays["count_node"].copy()
    node[-1] = n
    with pytest.raises(FileFormatError, match=f"a count refers to node {n} of {n}$"):
        ArbitratedPSL.load(write(tmp_path, meta, arrays, count_node=node))
    node[-1] = -1
    with pytest.raises(FileFormatError, match=f"a count refers to node -1 of {n}$"):
        ArbitratedPSL.load(write(tmp_path, meta, arrays, count_node=node))
    # node 0's head: make another of its successors more frequent
    rows = np.flatnonzero(arrays["count_node"] == 0)
    head = arrays["best"][0]
    other = [r for r in rows if arrays["count_event"][r] != head]
    count = arrays["count"].copy()
    if other:
        count[other[0]] = count[rows].max() + 1
        with pytest.raises(FileFormatError, match="node 0's head is not its most frequent$"):
            ArbitratedPSL.load(write(tmp_path, meta, arrays, count=count))
    # a tie with the head is allowed
    count = arrays["count"].copy()
    extra_event = [e for e in range(len(meta["events"])) if e not in arrays["count_event"][rows]]
    assert extra_event
    cols = {k: list(arrays[k]) for k in ("count_node", "count_event", "count")}
    cols["count_node"].append(0)
    cols["count_event"].append(extra_event[0])
    cols["count"].append(int(count[rows][arrays["count_event"][rows] == head][0]))
    loaded = ArbitratedPSL.load(write(tmp_path, meta, arrays, **cols))
    assert len(loaded) == n


def test_the_compiled_kernels_can_be_switched_off(monkeypatch):
    import importlib.util

    from hpsl.psl import _kernels

    monkeypatch.setenv("HPSL_NO_NUMBA", "1")
    assert _kernels.available() is False
    monkeypatch.delenv("HPSL_NO_NUMBA")
    assert _kernels.available() is (importlib.util.find_spec("numba") is not None)
