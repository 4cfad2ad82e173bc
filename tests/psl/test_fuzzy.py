"""FuzzyPSL: the worked example of SPEC section 3, the named options, contexts, persistence."""

import math
import warnings

import numpy as np
import pytest

from hpsl.errors import FileFormatError
from hpsl.psl import FuzzyPSL
from hpsl.testing import fuzzy_library as build

SYM = {"a": 0.0, "b": 1.0, "c": 2.0}
NAME = {v: k for k, v in SYM.items()}


def symbols(text):
    return np.array([[SYM[s]] for s in text])


def library_text(psl):
    return ["(" + ",".join(NAME[x[0]] for x in h.body) + ")=>" + NAME[h.head[0]]
            for h in psl.hypotheses]


# --------------------------------------------------------------- worked example
def test_worked_example_after_step_4():
    psl = FuzzyPSL(0.5)
    psl.learn(symbols("abccabcc")[:5])  # steps 1-4 learn e2..e5
    assert library_text(psl) == ["(a)=>b", "(b)=>c", "(c)=>c", "(c)=>a"]
    conf = [h.confidence("default") for h in psl.hypotheses]
    assert conf == [1.0, 1.0, 0.5, 1.0]


def test_worked_example_full_library_and_order():
    psl = FuzzyPSL(0.5)
    # steps 1..6 add nothing after (c)=>a; step 7 adds (b,c)=>c; step 8 adds (c,c)=>a
    psl.learn(symbols("abccabc"))
    assert len(psl) == 4
    psl = FuzzyPSL(0.5)
    psl.learn(symbols("abccabcc"))
    assert library_text(psl)[-1] == "(b,c)=>c"
    psl = FuzzyPSL(0.5)
    trace = psl.learn(symbols("abccabccabcc"))
    assert library_text(psl) == ["(a)=>b", "(b)=>c", "(c)=>c", "(c)=>a", "(b,c)=>c", "(c,c)=>a"]
    assert trace.created == 6
    # after that everything is predicted right and nothing is added
    again = psl.learn(symbols("abccabccabccabcc"))
    assert again.created == 0
    seq = "abccabccabccabcc"
    got = [NAME[p[0]] for p in again.predictions]
    assert got == list(seq[1:])
    assert np.all(again.trust == 1.0)


def test_trust_of_a_tie_between_two_hypotheses():
    psl = FuzzyPSL(0.5)
    psl.learn(symbols("abccabcc")[:5])
    # history ending in one c: (c)=>c weight 0.5 and (c)=>a weight 1 -> predicts a
    p = psl.predict(symbols("bc"))
    assert NAME[p.event[0]] == "a"
    assert p.trust == pytest.approx(math.exp(0.5 * math.log2(0.5)))
    assert p.membership([SYM["a"]]) == 1.0
    assert p.membership([SYM["c"]]) == 0.5


# --------------------------------------------------------------- hand-built libraries (hpsl.testing.fuzzy_library)
@pytest.mark.parametrize("conjunction, floor, expected", [
    ("min", 0.0, 0.5),
    ("product", 0.0, 0.5 * 0.8),
    ("mean", 0.3, ((0.5 + 0.8) / 2 - 0.3) / 0.7),
    ("rms", 0.0, 1 - math.sqrt((0.5 ** 2 + 0.2 ** 2) / 2)),
    ("min", 0.4, (0.5 - 0.4) / 0.6),
    ("min", 0.5, 0.0),
])
@pytest.mark.filterwarnings("ignore:conjunction=")
def test_conjunction_and_match_floor(conjunction, floor, expected):
    psl = build([1.0, 1.0], [(None, [0, 0], [5, 5])], conjunction=conjunction, match_floor=floor)
    p = psl.predict([[0.0, 0.0]])
    assert p.membership([5.5, 5.2]) == pytest.approx(expected)


def test_mean_without_floor_warns():
    with pytest.warns(UserWarning, match="match_floor"):
        FuzzyPSL(1.0, conjunction="mean")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        FuzzyPSL.controller_preset(1.0)


def test_controller_preset_values():
    psl = FuzzyPSL.controller_preset([0.1, 0.8], alpha_hat=0.9)
    assert (psl.conjunction, psl.match_floor, psl.saturation) == ("mean", 0.65, 0.9)


def test_selection_longest_vs_best_match():
    # root (x)=>A and its child (y, x)=>B; y only half matched in the history
    hyps = [(None, [0.0], [10.0]), (0, [3.0], [20.0])]
    history = [[3.5], [0.0]]
    longest = build([1.0], hyps, selection="longest").predict(history)
    best = build([1.0], hyps, selection="best-match").predict(history)
    assert longest.event[0] == 20.0 and longest.hypothesis == 1
    assert best.event[0] == 10.0 and best.hypothesis == 0


def test_center_of_max_averages_ties():
    psl = build([1.0], [(None, [0.0], [10.0]), (None, [0.0], [14.0])])
    p = psl.predict([[0.0]])
    assert p.event[0] == 12.0


def test_paper6_strategy_squared_center_of_sum():
    hyps = [(None, [0.0], [10.0]), (None, [0.2], [20.0])]
    p6 = build([1.0], hyps, strategy="paper6")
    p7 = build([1.0], hyps, strategy="paper7")
    assert p6.predict([[0.1]]).event[0] == pytest.approx(15.0)
    # alpha 1 and 0.8: e = (10 * 1 + 20 * 0.64) / 1.64
    assert p6.predict([[0.0]]).event[0] == pytest.approx((10 + 20 * 0.64) / 1.64)
    assert p7.predict([[0.0]]).event[0] == 10.0


def test_paper6_keeps_one_hypothesis_per_distinct_head():
    # two roots with the same head: only the better-matching one takes part
    hyps = [(None, [0.0], [10.0]), (None, [0.5], [10.0]), (None, [0.3], [20.0])]
    p = build([1.0], hyps, strategy="paper6").predict([[0.0]])
    assert sorted(p.hypotheses.tolist()) == [0, 2]
    np.testing.assert_allclose(sorted(p.weights), [0.7, 1.0])


def test_saturation_stops_growth():
    psl = FuzzyPSL(0.5, saturation=0.4)
    psl.learn(symbols("abccabccabcc"))
    # (c)=>c and (c)=>a reach confidence 0.5 >= 0.4, so neither grows a child
    assert library_text(psl) == ["(a)=>b", "(b)=>c", "(c)=>c", "(c)=>a"]


def test_hypothesis_never_longer_than_history():
    psl = FuzzyPSL(0.5)
    psl.learn(symbols("abcc"))
    psl.learn(symbols("ca"))  # (c)=>c predicts c, wrong: a new root (c)=>a; C((c)=>c) = 0.5
    # c c: h̄ = (c)=>c fits but loses to (c)=>a; growing it needs an event before the first
    assert psl.learn(symbols("cc")).created == 0
    for h in psl.hypotheses:
        assert h.length == 1


# --------------------------------------------------------------- contexts
PAT_A = np.array([[0.0], [1.0], [2.0], [3.0]] * 6)
PAT_B = np.array([[3.0], [2.0], [1.0], [0.0]] * 6)


def two_context_library(**kw):
    psl = FuzzyPSL(0.5, **kw)
    psl.learn(PAT_A, context="up")
    psl.learn(PAT_B, context="down")
    return psl


def test_contexts_select_behavior():
    psl = two_context_library()
    assert psl.contexts == ("up", "down")
    hist = np.array([[0.0], [1.0], [2.0]])
    assert psl.predict(hist, {"up": 1.0}).event[0] == 3.0
    assert psl.predict(hist, {"down": 1.0}).event[0] == 1.0


def test_context_confidence_zero_where_never_matched():
    psl = FuzzyPSL(0.5)
    psl.learn(PAT_A, context="up")
    psl.add_context("other")
    assert all(h.confidence("other") == 0.0 for h in psl.hypotheses)
    assert all(h.confidence("up") > 0.0 for h in psl.hypotheses)


@pytest.mark.parametrize("strategy", ["paper7", "paper6"])
def test_predict_with_contexts_equals_separate_predictions(strategy):
    psl = two_context_library(strategy=strategy)
    rng = np.random.default_rng(0)
    for _ in range(20):
        hist = rng.integers(0, 4, size=(3, 1)).astype(float)
        lam = {"up": 0.3, "down": 0.7}
        combined, per = psl.predict_with_contexts(hist, lam)
        ref = psl.predict(hist, lam)
        assert (combined.event is None) == (ref.event is None)
        if ref.event is not None:
            np.testing.assert_array_equal(combined.event, ref.event)
            assert combined.trust == ref.trust
        for name in psl.contexts:
            alone = psl.predict(hist, {name: 1.0})
            if alone.event is None:
                assert per[name].event is None
            else:
                np.testing.assert_array_equal(per[name].event, alone.event)
                assert per[name].trust == alone.trust


def test_unknown_context_is_a_clear_error():
    psl = two_context_library()
    with pytest.raises(KeyError, match="unknown context 'sideways'"):
        psl.predict([[0.0]], {"sideways": 1.0})
    with pytest.raises(KeyError, match="sideways"):
        psl.hypotheses[0].confidence("sideways")


# --------------------------------------------------------------- bad input
@pytest.mark.parametrize("events, message", [
    (np.zeros((0, 1)), "empty"),
    (np.zeros((1, 1)), "at least 2"),
    (np.array([[0.0], [np.nan]]), "NaN or inf"),
    (np.array([[0.0], [np.inf]]), "NaN or inf"),
    (np.zeros(5), "2-D"),
    (np.zeros((4, 2)), "dimension 2"),
])
def test_bad_demonstrations(events, message):
    psl = FuzzyPSL(0.5)
    psl.learn(PAT_A)
    with pytest.raises(ValueError, match=message):
        psl.learn(events)


def test_bad_history_and_parameters():
    psl = two_context_library()
    with pytest.raises(ValueError, match="dimension 3"):
        psl.predict(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="eps"):
        FuzzyPSL([0.1, -1.0])
    with pytest.raises(ValueError, match="conjunction"):
        FuzzyPSL(0.1, conjunction="max")
    with pytest.raises(ValueError, match="responsibilities"):
        psl.predict([[0.0]], {"up": -1.0})
    with pytest.raises(TypeError, match="numeric"):
        psl.predict([["x"]])


# --------------------------------------------------------------- persistence
def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    walk = np.cumsum(rng.normal(0, 0.2, size=(300, 3)), axis=0)
    psl = FuzzyPSL([0.5, 0.4, 0.3], alpha_hat=0.9)
    psl.learn(walk[:150], context="first")
    psl.learn(walk[150:], context="second")
    path = tmp_path / "lib.npz"
    psl.save(path)
    back = FuzzyPSL.load(path)
    assert len(back) == len(psl) and back.contexts == psl.contexts
    for h, g in zip(psl.hypotheses, back.hypotheses):
        np.testing.assert_array_equal(h.body, g.body)
        np.testing.assert_array_equal(h.head, g.head)
        assert h.parent == g.parent
        assert h.confidence("first") == g.confidence("first")
    for t in range(5, 300, 7):
        a, pa = psl.predict_with_contexts(walk[:t], {"first": 0.2, "second": 0.8})
        b, pb = back.predict_with_contexts(walk[:t], {"first": 0.2, "second": 0.8})
        assert (a.event is None) == (b.event is None)
        if a.event is not None:
            np.testing.assert_array_equal(a.event, b.event)
            assert a.trust == b.trust
    # learning continues identically after a load
    ta, tb = psl.learn(walk[::-1], "first"), back.learn(walk[::-1], "first")
    assert ta.created == tb.created


def test_save_is_atomic_and_keeps_previous_file(tmp_path, monkeypatch):
    psl = two_context_library()
    path = tmp_path / "lib.npz"
    psl.save(path)
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        psl.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["lib.npz"]


def test_truncated_and_foreign_files(tmp_path):
    psl = two_context_library()
    path = tmp_path / "lib.npz"
    psl.save(path)
    cut = tmp_path / "cut.npz"
    cut.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])
    with pytest.raises(FileFormatError, match="truncated|corrupt"):
        FuzzyPSL.load(cut)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.arange(3))
    with pytest.raises(FileFormatError, match="not an hpsl file"):
        FuzzyPSL.load(foreign)
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(FileFormatError):
        FuzzyPSL.load(text)
    with pytest.raises(FileNotFoundError):
        FuzzyPSL.load(tmp_path / "missing.npz")


def test_trace_coverage_and_errors():
    psl = FuzzyPSL(0.5)
    trace = psl.learn(symbols("abccabccabcc"))
    assert trace.coverage == pytest.approx(8 / 11)
    err = trace.errors(symbols("abccabccabcc"), 0.5)
    assert np.isnan(err[0]) and err[-1] == 0.0


@pytest.mark.parametrize("conjunction, floor", [("min", 0.0), ("min", 0.3), ("product", 0.0)])
def test_root_grid_index_gives_exactly_the_full_scan(conjunction, floor):
    rng = np.random.default_rng(3)
    walk = np.cumsum(rng.normal(0, 0.3, size=(3000, 4)), axis=0)
    psl = FuzzyPSL([0.5, 0.5, 0.5, 0.5], alpha_hat=0.9, conjunction=conjunction, match_floor=floor)
    psl.learn(walk, context="walk")
    roots = psl._levels[0]
    assert roots.grid is not None and roots.ids.n > 512
    for t in range(0, 3000, 37):
        hist_s = walk[: t + 1] * psl._inv_eps
        indexed = psl._match(hist_s, t)
        psl._reach, saved = None, psl._reach   # force the full scan
        full = psl._match(hist_s, t)
        psl._reach = saved
        assert len(indexed) == len(full)
        for a, b in zip(indexed, full):
            np.testing.assert_array_equal(a, b)


def test_library_is_shared_between_contexts():
    # the same behavior learned under a second context adds no duplicate hypotheses:
    # the existing ones gain confidence in the new context instead
    psl = FuzzyPSL(0.5)
    psl.learn(PAT_A, context="up")
    before = library_text_numeric(psl)
    psl.learn(PAT_A, context="again")
    assert library_text_numeric(psl) == before
    assert all(h.confidence("again") == 1.0 for h in psl.hypotheses)


def library_text_numeric(psl):
    return [(tuple(h.body.ravel()), tuple(h.head)) for h in psl.hypotheses]


def test_condition_on_the_edge_of_the_match_floor_does_not_match():
    # 1 - 0.7 is 0.30000000000000004 in floats: without a tolerance the condition
    # centered 0.7 away would "match" with alpha 8e-17 and take over the prediction
    psl = FuzzyPSL(1.0, 0.9, match_floor=0.3)
    for demo in ([[0.0], [5.0], [9.0]], [[3.0], [5.0], [20.0]], [[0.0], [5.0], [9.0]]):
        psl.learn(demo, "a")
    assert psl._match(np.array([[0.7], [5.0]]), 1)[1].max() == 0.0
    assert psl.predict([[0.7], [5.0]]).trust == psl.predict([[0.71], [5.0]]).trust < 1.0


def test_alpha_ties_within_rounding_share_the_match_set():
    psl = build([1.0], [(None, [0.2], [0.0]), (None, [0.4], [10.0])])
    alphas = psl._match(np.array([[0.3]]), 0)[0]
    assert alphas[0] != alphas[1]          # 0.9 and 0.8999999999999999
    p = psl.predict([[0.3]])
    assert sorted(p.hypotheses.tolist()) == [0, 1]
    assert p.event[0] == 5.0               # center of max of a tie


def test_failed_learn_does_not_fix_the_dimension():
    psl = FuzzyPSL(0.5)
    with pytest.raises(ValueError, match="at least 2"):
        psl.learn(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="NaN"):
        psl.learn(np.array([[0.0, np.nan, 0.0], [0.0, 0.0, 0.0]]))
    with pytest.raises(TypeError, match="context"):
        psl.learn(np.zeros((3, 3)), context="")
    assert psl.dim is None
    psl.learn(np.zeros((3, 2)))
    assert psl.dim == 2


def test_untrained_library_predicts_nothing_clearly():
    psl = FuzzyPSL(0.5)
    p = psl.predict([[0.0]])
    assert p.event is None and p.trust == 0.0 and p.membership([0.0]) == 0.0
    combined, per = psl.predict_with_contexts([[0.0]])
    assert combined.event is None and per == {}
    assert psl.max_length == 0 and len(psl) == 0


def test_load_refuses_non_finite_or_impossible_statistics(tmp_path):
    from hpsl.psl._io import load_arrays, save_arrays

    psl = two_context_library()
    good = tmp_path / "good.npz"
    psl.save(good)
    meta, arrays = load_arrays(good, "FuzzyPSL")
    for name, damage, message in (("cond", np.nan, "NaN or inf"), ("num", 7.0, "num <= den")):
        bad = dict(arrays)
        bad[name] = arrays[name].copy()
        bad[name].flat[0] = damage
        path = tmp_path / f"bad_{name}.npz"
        save_arrays(path, "FuzzyPSL", 1, meta, bad)
        with pytest.raises(FileFormatError, match=message):
            FuzzyPSL.load(path)


def test_saved_file_has_the_usual_mode_and_npy_is_refused(tmp_path):
    import os
    import stat

    psl = two_context_library()
    path = tmp_path / "lib.npz"
    psl.save(path)
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    npy = tmp_path / "array.npz"
    with open(npy, "wb") as fh:
        np.save(fh, np.arange(3))
    with pytest.raises(FileFormatError, match="single numpy array"):
        FuzzyPSL.load(npy)


# --------------------------------------------------------------- contexts steer
def opposite_turns():
    """Two contexts that see (nearly) the same views but turn opposite ways.

    Events are (v, ω, y): the action of the previous step, then the view. The views of
    'right' are 0.02 off those of 'left' (as two demonstrations never see exactly the
    same laser ranges), so under Paper VII's literal match set the one best-matching
    hypothesis of the longest level is 'left''s or 'right''s, whatever λ says.
    """
    left = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [1.0, 1.0, 2.0], [1.0, 1.0, 3.0]])
    right = np.array([[0.0, 0.0, 0.02], [1.0, -1.0, 1.02], [1.0, -1.0, 2.02], [1.0, -1.0, 3.02]])
    return left, right


@pytest.mark.parametrize("conjunction, floor", [("min", 0.0), ("mean", 0.65)])
def test_contexts_strategy_lets_lambda_choose_the_command(conjunction, floor):
    left, right = opposite_turns()
    psl = FuzzyPSL([0.5, 0.5, 0.5], alpha_hat=0.9, conjunction=conjunction, match_floor=floor,
                   saturation=0.9, strategy="contexts")
    psl.learn(left, context="left")
    psl.learn(right, context="right")
    for history in ([[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.02]], [[0.0, 0.0, 0.01]]):
        turn_left = psl.predict(history, responsibilities={"left": 1.0, "right": 0.0})
        turn_right = psl.predict(history, responsibilities={"left": 0.0, "right": 1.0})
        assert turn_left.event[1] == 1.0 and turn_right.event[1] == -1.0
        # a mostly-left λ still drives left, a mostly-right λ right
        assert psl.predict(history, responsibilities={"left": 0.7, "right": 0.3}).event[1] == 1.0
        assert psl.predict(history, responsibilities={"left": 0.3, "right": 0.7}).event[1] == -1.0
        # each context's own prediction is its own turn (the evidence recognition compares)
        _, per = psl.predict_with_contexts(history)
        assert per["left"].event[1] == 1.0 and per["right"].event[1] == -1.0


def test_paper7_literal_match_set_ignores_lambda():
    left, right = opposite_turns()
    psl = FuzzyPSL([0.5, 0.5, 0.5], alpha_hat=0.9, saturation=0.9, strategy="paper7")
    psl.learn(left, context="left")
    psl.learn(right, context="right")
    history = [[0.0, 0.0, 0.0]]  # left's view exactly: its hypothesis is the one match set member
    lam_left = psl.predict(history, responsibilities={"left": 1.0, "right": 0.0})
    lam_mostly_right = psl.predict(history, responsibilities={"left": 0.1, "right": 0.9})
    assert lam_left.event[1] == 1.0 and lam_mostly_right.event[1] == 1.0  # λ only scales the trust
    assert lam_mostly_right.trust < lam_left.trust
    assert psl.predict(history, responsibilities={"left": 0.0, "right": 1.0}).event is None


def test_contexts_strategy_falls_back_on_a_context_that_matches():
    left, right = opposite_turns()
    psl = FuzzyPSL([0.5, 0.5, 0.5], alpha_hat=0.9, strategy="contexts")
    psl.learn(left, context="left")
    psl.learn(np.vstack([right, [[1.0, -1.0, 9.0]]]), context="right")
    # only 'right' knows what follows view 3: even under λ = mostly left it predicts, at right's trust
    p = psl.predict([[1.0, -1.0, 3.02]], responsibilities={"left": 0.99, "right": 0.01})
    assert p.event is not None and p.event[2] == 9.0 and p.trust == 1.0


def test_controller_preset_uses_per_context_match_sets():
    assert FuzzyPSL.controller_preset(0.5).strategy == "contexts"
    assert FuzzyPSL.controller_preset(0.5, strategy="paper7").strategy == "paper7"


def test_contexts_strategy_round_trips(tmp_path):
    left, right = opposite_turns()
    psl = FuzzyPSL(0.5, alpha_hat=0.9, strategy="contexts")
    psl.learn(left, context="left")
    psl.learn(right, context="right")
    psl.save(tmp_path / "lib.npz")
    back = FuzzyPSL.load(tmp_path / "lib.npz")
    assert back.strategy == "contexts"
    h = [[0.0, 0.0, 0.01]]
    for lam in ({"left": 1.0}, {"right": 1.0}):
        np.testing.assert_array_equal(back.predict(h, lam).event, psl.predict(h, lam).event)
