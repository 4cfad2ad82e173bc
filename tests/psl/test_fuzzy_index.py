"""The contracts of FuzzyPSL's storage and root index (``hpsl/psl/fuzzy.py``'s ``_Rows``,
``_Cols``, ``_cells``, ``_in_order`` and ``_Level``), each checked directly.

The end-to-end tests (``test_fuzzy.py``, ``test_fuzzy_fast.py``) show that the index
leaves every match as a full scan finds it; these check what the index promises besides
being exact: which dimensions key the grid, which rows a lookup returns, that the root
bounds stay valid lower bounds and that only the conditions they cannot exclude are
evaluated. A mutation run (docs/testing.md) showed each of these unguarded.
"""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.psl.fuzzy import FuzzyPSL, _cells, _Cols, _in_order, _Level, _Rows


# ----------------------------------------------------------------------------- buffers

@pytest.mark.parametrize("width", [None, 3])
def test_rows_grow_past_their_capacity_and_keep_every_row(width):
    r = _Rows(width, np.int64 if width is None else np.float64, capacity=4)
    rows = [np.full(() if width is None else (width,), i) for i in range(11)]
    assert [r.append(x) for x in rows] == list(range(11))   # each append returns its position
    assert r.n == 11 and r.data.shape[0] == 16              # doubled twice: 4 -> 8 -> 16
    np.testing.assert_array_equal(r.view(), np.array(rows))
    assert r.view().dtype == (np.int64 if width is None else np.float64)


def test_cols_grow_past_their_capacity_and_keep_every_column():
    c = _Cols(2, capacity=2, dtype=np.uint8)
    cols = [np.array([i, 2 * i]) for i in range(7)]
    assert [c.append(x) for x in cols] == list(range(7))
    assert c.view().shape == (2, 7) and c.data.shape == (2, 8) and c.view().dtype == np.uint8
    np.testing.assert_array_equal(c.view(), np.array(cols).T)
    assert _Cols(3).data.shape == (3, 64) and _Cols(3).data.dtype == np.float64 and _Cols(3).n == 0


def test_cells_are_unit_floors_and_clip_huge_coordinates():
    x = np.array([-1.5, -0.25, 0.0, 0.999, 1.0, 7.2])
    got = _cells(x)
    assert got.dtype == np.int64
    assert got.tolist() == [-2, -1, 0, 0, 1, 7]
    big = _cells(np.array([1e300, -1e300, 2.0 ** 61]))
    assert big.tolist() == [2 ** 60, -(2 ** 60), 2 ** 60]


def test_in_order_folds_the_rows_one_after_the_other():
    # (1e16 + 1) - 1e16 rounds to 0, 1e16 + (1 - 1e16) to 2: the order is visible
    d = np.array([[1e16, 1.0], [1.0, -1e16], [-1e16, 1e16]])
    got = _in_order(np.add, d)
    assert got.tolist() == [(1e16 + 1.0) - 1e16, (1.0 - 1e16) + 1e16]
    assert _in_order(np.maximum, np.array([[1.0, 5.0], [3.0, 2.0]])).tolist() == [3.0, 5.0]
    src = d.copy()
    _in_order(np.add, d)
    np.testing.assert_array_equal(d, src)   # the input is left as it was


# ----------------------------------------------------------------------------- the grid

def _roots(conds: np.ndarray, conjunction: str = "min", match_floor: float = 0.0) -> FuzzyPSL:
    """A library whose roots have the given (already scaled: eps 1) conditions."""
    psl = FuzzyPSL(1.0, conjunction=conjunction, match_floor=match_floor, dim=conds.shape[1])
    for c in conds:
        psl._add_hypothesis(None, c, c)
    return psl


def _spread_conditions(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    wide = rng.uniform(0.0, 20.0, n)
    return np.column_stack([wide,                          # the most spread
                            wide * 0.5 + 3.0,              # correlated with it: never a second key
                            rng.uniform(0.0, 3.5, n),      # spread about 1: a key
                            rng.uniform(0.0, 0.3, n)])     # narrower than a cone: never a key


def _indexed(psl: FuzzyPSL) -> _Level:
    """The root level, its grid built (the numpy path builds it at its first lookup)."""
    level = psl._levels[0]
    level.candidates(np.zeros(psl.dim), 1.0)
    return level


def test_the_root_level_of_min_and_product_is_indexed_once_large():
    for conjunction in ("min", "product"):
        psl = _roots(_spread_conditions(_Level.INDEX_FROM - 1), conjunction)
        level = psl._levels[0]
        assert level.candidates(np.zeros(4), 1.0) is None        # too small: every row
        assert level.indexed is False and level.grid is None     # wanted, not built yet
        psl._add_hypothesis(None, np.zeros(4), np.zeros(4))
        assert level.indexed is False                             # built at the first lookup
        assert level.candidates(np.zeros(4), 1.0) is not None
        assert level.indexed is True and level.grid is not None
    mean = _roots(_spread_conditions(_Level.INDEX_FROM + 10), "mean", 0.65)
    assert mean._levels[0].indexed is None and mean._levels[0].grid is None


def test_grid_keys_are_the_spread_uncorrelated_dimensions():
    psl = _roots(_spread_conditions(_Level.INDEX_FROM))
    level = _indexed(psl)
    assert level.key_dims.tolist() == [0, 2]
    assert level.rebuild_at == 2 * _Level.INDEX_FROM
    expected: dict[tuple, list[int]] = {}
    for pos, key in enumerate(_cells(level.cond.view()[[0, 2]].T).tolist()):
        expected.setdefault(tuple(key), []).append(pos)
    assert level.grid == expected


def test_two_spread_dimensions_both_key_the_grid():
    rng = np.random.default_rng(11)
    level = _indexed(_roots(rng.uniform(0.0, 10.0, (_Level.INDEX_FROM, 2))))
    assert sorted(level.key_dims.tolist()) == [0, 1]
    one = _indexed(_roots(rng.uniform(0.0, 10.0, (_Level.INDEX_FROM, 1))))
    assert one.key_dims.tolist() == [0]


def test_grid_keeps_up_with_appends_and_rebuilds_when_the_level_doubles():
    conds = _spread_conditions(2 * _Level.INDEX_FROM + 5, seed=1)
    psl = _roots(conds[: _Level.INDEX_FROM])
    level = _indexed(psl)
    for c in conds[_Level.INDEX_FROM: 2 * _Level.INDEX_FROM - 1]:
        psl._add_hypothesis(None, c, c)
    assert level.rebuild_at == 2 * _Level.INDEX_FROM
    assert sum(len(v) for v in level.grid.values()) == level.ids.n   # every append is in the grid
    for c in conds[2 * _Level.INDEX_FROM - 1:]:
        psl._add_hypothesis(None, c, c)
    assert level.rebuild_at == 4 * _Level.INDEX_FROM
    assert sorted(p for v in level.grid.values() for p in v) == list(range(level.ids.n))


def test_no_grid_when_no_dimension_is_wider_than_a_cone():
    rng = np.random.default_rng(2)
    psl = _roots(rng.uniform(0.0, 0.5, (_Level.INDEX_FROM, 3)))
    level = _indexed(psl)
    assert level.indexed is True and level.grid is None and level.key_dims is None
    assert level.candidates(np.zeros(3), 1.0) is None


def test_a_lookup_returns_exactly_the_rows_of_the_cells_in_reach():
    psl = _roots(_spread_conditions(_Level.INDEX_FROM + 100, seed=3))
    level = _indexed(psl)
    keys = _cells(level.cond.view()[level.key_dims].T)
    rng = np.random.default_rng(4)
    for _ in range(20):
        e = np.array([rng.uniform(-2, 22), 0.0, rng.uniform(-1, 4.5), 0.1])
        reach = float(rng.choice([0.3, 1.0]))
        lo, hi = _cells(e[level.key_dims] - reach), _cells(e[level.key_dims] + reach)
        want = np.flatnonzero(np.all((keys >= lo) & (keys <= hi), axis=1))
        got = level.candidates(e, reach)
        assert got.dtype == np.int64
        np.testing.assert_array_equal(np.sort(got), want)
    far = level.candidates(np.array([500.0, 0.0, 500.0, 0.0]), 1.0)
    assert far.dtype == np.int64 and far.size == 0


# ----------------------------------------------------------------------------- root bounds

def _walk(n: int, seed: int, step: float = 0.3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(0.0, step, (n, 3)), axis=0)


@pytest.mark.parametrize("conjunction", ["mean", "rms"])
def test_root_bounds_stay_lower_bounds_and_only_possible_matches_are_evaluated(conjunction):
    conds = _walk(800, 5, step=0.8)
    psl = _roots(conds, conjunction, 0.65)
    level = psl._levels[0]
    bound = psl._bound()
    cols = level.cond.view()
    pruned = 0
    moved = 0.0
    previous = None
    for e in _walk(60, 6, step=0.2) + conds[400]:
        lower_before = level.lower.view().copy() if previous is not None else None
        drift_before = level.drift
        cand, s = level.prune(psl, e, bound)
        dist = psl._metric(psl._scan(cols, e, None))
        if previous is not None:
            moved = psl._event_distance(e, previous)
            # the drift grows by the distance the event moved (a hair more, never less)
            assert moved <= level.drift - drift_before <= moved * (1 + 1e-9) + 1e-9
        # every bound, less the drift, is at most the true distance from this event
        assert np.all(level.lower.view() - level.drift <= dist + 1e-9)
        if cand is None:
            np.testing.assert_allclose(s, psl._scan(cols, e, None), rtol=0, atol=0)
            np.testing.assert_array_equal(level.lower.view(), dist + level.drift)
        else:
            pruned += 1
            # exactly the conditions whose old bound could not rule them out ...
            np.testing.assert_array_equal(cand, np.flatnonzero(lower_before < bound + level.drift))
            assert cand.size <= level.ids.n // 2
            np.testing.assert_array_equal(s, psl._scan(cols, e, cand))
            # ... get their exact distance (plus the drift) as the new bound
            np.testing.assert_array_equal(level.lower.view()[cand], dist[cand] + level.drift)
            # and none left out can match
            out = np.setdiff1d(np.arange(level.ids.n), cand)
            assert np.all(dist[out] >= bound)
        previous = e
    assert pruned >= 40   # consecutive events are close: most calls prune
    assert 0.0 < moved


def test_the_first_bound_of_a_root_added_later_is_unknown():
    conds = _walk(300, 7)
    psl = _roots(conds[:200], "mean", 0.65)
    level = psl._levels[0]
    level.prune(psl, conds[100], psl._bound())
    for c in conds[200:]:
        psl._add_hypothesis(None, c, c)
    cand, _ = level.prune(psl, conds[100] + 0.01, psl._bound())
    assert cand is not None and set(range(200, 300)) <= set(cand.tolist())


def test_bounds_rebase_once_the_drift_is_large():
    from hpsl.psl.fuzzy import _REBASE_AT
    psl = _roots(_walk(100, 8), "mean", 0.65)
    level = psl._levels[0]
    e = np.zeros(3)
    level.prune(psl, e, psl._bound())
    far = e + _REBASE_AT            # mean distance: the sum over 3 dims of min(1, |d|) = 3 per jump
    for k in range(1, 30):
        level.prune(psl, far * (k % 2), psl._bound())
        assert 0.0 <= level.drift <= _REBASE_AT + 3.0 + 1e-6
    dist = psl._metric(psl._scan(level.cond.view(), far * (29 % 2), None))
    assert np.all(level.lower.view() - level.drift <= dist + 1e-9)


def test_bounds_of_another_conjunction_are_forgotten():
    conds = _walk(200, 9)
    psl = _roots(conds, "mean", 0.65)
    level = psl._levels[0]
    level.prune(psl, conds[50], psl._bound())
    psl.conjunction = "rms"   # as if the same level were read under another metric
    cand, s = level.prune(psl, conds[50], psl._bound())
    assert cand is None and level.metric == "rms" and level.drift == 0.0
    np.testing.assert_array_equal(level.lower.view(), psl._metric(s))


# ----------------------------------------------------------------------------- Paper VI heads

def test_paper6_head_memberships_in_blocks_equal_the_whole_matrix():
    # 1,000 heads in D = 3: the (rows, n, D) temporary is bounded, so it is computed in blocks
    rng = np.random.default_rng(10)
    heads = rng.uniform(0.0, 6.0, (1000, 3))
    psl = FuzzyPSL(1.0, strategy="paper6", match_floor=0.0, head_floor=0.3, dim=3)
    for h in heads:
        psl._add_hypothesis(None, h, h)
    ids = np.arange(1000)
    got = psl._pairwise(ids)
    d = np.abs(heads[:, None, :] - heads[None, :, :])
    want = psl._cone(d, axis=2, floor=0.3)          # under the head floor, not the match floor
    np.testing.assert_array_equal(got, want)
    assert not np.array_equal(want, psl._cone(np.abs(heads[:, None, :] - heads[None, :, :]), axis=2))
    assert psl._pairwise(np.zeros(0, np.int64)) is None
    other = FuzzyPSL(1.0, strategy="paper7", dim=3)
    other._add_hypothesis(None, heads[0], heads[0])
    assert other._pairwise(np.array([0])) is None   # only Paper VI defuzzifies with them


def test_a_bad_history_is_named_in_the_error():
    psl = FuzzyPSL(1.0)
    psl.learn(np.array([[0.0], [1.0], [2.0]]))
    with pytest.raises(ValueError, match="history must be a 2-D array"):
        psl.predict(np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match="history contains NaN"):
        psl.predict(np.array([[np.nan]]))
