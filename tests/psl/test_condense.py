"""FuzzyPSL.condensed: a smaller library that still predicts every hypothesis it was condensed from."""

import numpy as np
import pytest

from hpsl.psl import FuzzyPSL

EPS = np.array([0.1, 0.1, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8])  # two "actions", six "sensors"


def _demo(rng: np.random.Generator, phase: float, n: int = 60) -> np.ndarray:
    """A noisy loop: smooth sensors, actions that follow them, a stop at the end."""
    t = np.linspace(0.0, 2 * np.pi, n) + phase
    sensors = np.stack([np.sin(t + k) * 2.0 for k in range(6)], axis=1) + rng.normal(0, 0.05, (n, 6))
    actions = np.stack([0.3 + 0.1 * np.sin(t), 0.2 * np.cos(t)], axis=1).round(2)
    actions[-1] = 0.0
    return np.hstack([actions, sensors])


@pytest.fixture(scope="module")
def library() -> FuzzyPSL:
    rng = np.random.default_rng(3)
    psl = FuzzyPSL.controller_preset(EPS)
    for i in range(6):
        psl.learn(_demo(rng, 0.0), context="A")
        psl.learn(_demo(rng, 1.5)[::-1].copy(), context="B")
    return psl


def _raw_fit(a: np.ndarray, b: np.ndarray) -> float:
    """Raw mean-cone membership of b in a head at a (no floor)."""
    return float(1.0 - np.mean(np.minimum(np.abs(a - b) / EPS, 1.0)))


def test_the_condensed_library_predicts_what_the_full_one_does_at_every_condition(library):
    small = library.condensed(0.8, strict=(0, 1), tolerance=2.0)
    assert 0 < len(small) < 0.5 * len(library)
    checked = 0
    for h, hyp in enumerate(library.hypotheses):
        _, full = library.predict_with_contexts(hyp.body)
        _, now = small.predict_with_contexts(hyp.body)
        for c in library.contexts:
            if full[c].event is None:
                continue
            assert now[c].event is not None, f"after hypothesis {h}'s condition ({c}): no prediction"
            assert _raw_fit(now[c].event, full[c].event) >= 0.8 - 1e-9, (h, c)
            assert np.all(np.abs(now[c].event[:2] - full[c].event[:2]) <= 2.0 * EPS[:2] + 1e-9), (h, c)
            checked += 1
    assert checked >= len(library)


def test_a_looser_fit_keeps_fewer_and_the_original_is_untouched(library):
    before = [(np.asarray(h.body).copy(), np.asarray(h.head).copy(),
               {c: h.confidence(c) for c in library.contexts}) for h in library.hypotheses]
    tight = library.condensed(0.95)
    loose = library.condensed(0.7)
    assert len(loose) < len(tight) <= len(library)
    after = list(library.hypotheses)
    assert len(after) == len(before)
    for (cond, head, conf), h in zip(before, after):
        assert np.array_equal(cond, h.body) and np.array_equal(head, h.head)
        assert conf == {c: h.confidence(c) for c in library.contexts}


def test_strict_dimensions_keep_heads_whose_action_differs(library):
    # the mean over eight dimensions lets a head with another command fit; strict ones do not
    assert len(library.condensed(0.8, strict=(0, 1), tolerance=0.2)) > len(library.condensed(0.8))


def test_kept_hypotheses_keep_their_records_and_confidences(library):
    small = library.condensed(0.8, strict=(0, 1))
    records = {(np.asarray(h.body).tobytes(), np.asarray(h.head).tobytes(), h.length):
               {c: h.confidence(c) for c in library.contexts} for h in library.hypotheses}
    for h in small.hypotheses:
        key = (np.asarray(h.body).tobytes(), np.asarray(h.head).tobytes(), h.length)
        assert key in records
        assert records[key] == {c: h.confidence(c) for c in small.contexts}
    assert small.contexts == library.contexts
    assert small.strategy == library.strategy and small.match_floor == library.match_floor


def test_the_same_library_condenses_the_same_way(library):
    a = library.condensed(0.8, strict=(0, 1))
    b = library.condensed(0.8, strict=(0, 1))
    assert len(a) == len(b)
    for x, y in zip(a.hypotheses, b.hypotheses):
        assert np.array_equal(x.body, y.body) and np.array_equal(x.head, y.head) and x.parent == y.parent


def test_keep_names_hypotheses_that_stay_with_their_ancestors(library):
    stops = np.all(np.asarray([h.head for h in library.hypotheses])[:, :2] == 0.0, axis=1)
    assert stops.any()
    plain = library.condensed(0.7, strict=(0, 1), tolerance=10.0)
    kept = library.condensed(0.7, strict=(0, 1), tolerance=10.0, keep=stops)
    heads = np.asarray([h.head for h in kept.hypotheses])
    assert np.sum(np.all(heads[:, :2] == 0.0, axis=1)) >= stops.sum()
    assert len(kept) >= len(plain)
    longest = max(range(len(library)), key=lambda h: library.hypotheses[h].length)
    with_child = library.condensed(0.7, keep=[longest])
    assert max(h.length for h in with_child.hypotheses) == library.hypotheses[longest].length
    for h in with_child.hypotheses:  # every parent is in the library
        assert h.parent is None or 0 <= h.parent < len(with_child)


def test_the_condensed_library_saves_loads_and_learns(library, tmp_path):
    small = library.condensed(0.8)
    small.save(tmp_path / "small.npz")
    back = FuzzyPSL.load(tmp_path / "small.npz")
    assert len(back) == len(small)
    probe = _demo(np.random.default_rng(9), 0.2)[:5]
    assert np.array_equal(back.predict(probe, {"A": 1.0}).event, small.predict(probe, {"A": 1.0}).event)
    n = len(small)
    small.learn(_demo(np.random.default_rng(10), 3.0), context="C")
    assert len(small) > n and "C" in small.contexts


def test_an_empty_library_condenses_to_an_empty_one():
    assert len(FuzzyPSL.controller_preset(EPS).condensed()) == 0


@pytest.mark.parametrize("kwargs, error", [
    ({"fit": 0.0}, ValueError), ({"fit": 1.5}, ValueError), ({"fit": True}, ValueError),
    ({"tolerance": -1.0}, ValueError), ({"tolerance": float("nan")}, ValueError),
    ({"strict": (8,)}, ValueError), ({"strict": (-1,)}, ValueError), ({"strict": (0.5,)}, TypeError),
    ({"max_passes": 0}, ValueError), ({"keep": np.ones(3, bool)}, ValueError),
    ({"keep": [10 ** 9]}, ValueError), ({"keep": [0.5]}, TypeError),
])
def test_bad_arguments_are_named(library, kwargs, error):
    with pytest.raises(error, match=next(iter(kwargs))):
        library.condensed(**kwargs)


def test_only_the_per_context_strategy_condenses():
    psl = FuzzyPSL(EPS, 0.9, conjunction="mean", match_floor=0.65, strategy="paper7")
    psl.learn(_demo(np.random.default_rng(1), 0.0), context="A")
    with pytest.raises(ValueError, match="strategy='contexts'"):
        psl.condensed()


def test_too_few_passes_is_an_error_not_a_silent_partial_library(library):
    with pytest.raises(RuntimeError, match="max_passes"):
        library.condensed(0.99, max_passes=1)


# ---------------------------------------------------------------- rules the mutation run found unguarded
def test_keeping_everything_gives_the_same_library():
    # A B A C ...: the first root (A => B) grows a child, so parents at index 0 are mapped too
    library = FuzzyPSL.controller_preset(1.0, dim=2)
    library.learn(np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 0.0], [0.0, 5.0]] * 6), context="A")
    assert any(h.parent == 0 for h in library.hypotheses)
    same = library.condensed(0.8, keep=np.ones(len(library), dtype=bool))
    assert len(same) == len(library)
    for a, b in zip(library.hypotheses, same.hypotheses):
        assert a.parent == b.parent
        assert np.array_equal(a.body, b.body) and np.array_equal(a.head, b.head)
        assert all(a.confidence(c) == b.confidence(c) for c in library.contexts)


def test_the_ends_of_the_ranges_are_accepted(library):
    n = len(library)
    assert len(library.condensed(1.0)) <= n  # fit 1: heads must agree exactly
    assert len(library.condensed(0.8, strict=(0, 1), tolerance=0.0)) <= n
    assert len(library.condensed(0.8, keep=[0, n - 1])) > 0
    assert len(library.condensed(0.8, max_passes=1_000)) == len(library.condensed(0.8))


def test_tolerance_without_strict_dimensions_changes_nothing(library):
    a, b = library.condensed(0.8), library.condensed(0.8, tolerance=0.0)
    assert [h.head.tobytes() for h in a.hypotheses] == [h.head.tobytes() for h in b.hypotheses]


@pytest.mark.parametrize("kwargs", [{"tolerance": True}, {"max_passes": True}, {"max_passes": 2.0}])
def test_flags_and_fractions_are_not_counts(library, kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        library.condensed(**kwargs)


def test_a_keep_index_at_the_end_is_out_of_range(library):
    with pytest.raises(ValueError, match="keep indices"):
        library.condensed(keep=[len(library)])


def test_a_library_of_one_hypothesis_keeps_it():
    psl = FuzzyPSL.controller_preset(EPS)
    psl.learn(np.array([[0.3, 0.0] + [1.0] * 6, [0.3, 0.1] + [1.2] * 6]), context="A")
    assert len(psl) == 1
    one = psl.condensed()
    assert len(one) == 1 and np.array_equal(one.hypotheses[0].head, psl.hypotheses[0].head)


def test_a_scalar_width_library_with_three_contexts_condenses():
    rng = np.random.default_rng(4)
    psl = FuzzyPSL.controller_preset(0.8, dim=3)
    for _ in range(3):
        for c, phase in (("A", 0.0), ("B", 2.0), ("C", 4.0)):
            t = np.linspace(0, 2 * np.pi, 40) + phase
            psl.learn(np.stack([np.sin(t), np.cos(t), np.sin(2 * t)], axis=1) * 2 + rng.normal(0, 0.05, (40, 3)),
                      context=c)
    small = psl.condensed(0.8)
    assert small.dim == 3 and small.contexts == ("A", "B", "C") and len(small) < len(psl)
    for hyp in psl.hypotheses:  # every context still predicts what the full library does there
        _, full = psl.predict_with_contexts(hyp.body)
        _, now = small.predict_with_contexts(hyp.body)
        for c in psl.contexts:
            if full[c].event is not None:
                assert now[c].event is not None
                assert 1 - np.mean(np.minimum(np.abs(now[c].event - full[c].event) / 0.8, 1)) >= 0.8 - 1e-9


def test_worked_example_a_b_a_c():
    """A B A C A B A C ...: the library learns A => B, B => A, A => C, C => A, then C A => B and
    B A => C (after A both B and C follow; the history tells which). Condensed, B A => C goes:
    after B A the root A => C (confidence 0.545 against A => B's 0.5) already predicts C. C A => B
    stays: without it A => C would predict C after C A."""
    a, b, c = [0.0, 0.0], [5.0, 0.0], [0.0, 5.0]
    library = FuzzyPSL.controller_preset(1.0, dim=2)
    library.learn(np.array([a, b, a, c] * 6), context="A")
    learned = [(h.body.tolist(), h.head.tolist()) for h in library.hypotheses]
    assert learned == [([a], b), ([b], a), ([a], c), ([c], a), ([c, a], b), ([b, a], c)]
    small = library.condensed(0.8)
    assert [(h.body.tolist(), h.head.tolist()) for h in small.hypotheses] == learned[:5]
    for history, nxt in (([b, a], c), ([c, a], b)):
        assert small.predict(np.array(history)).event.tolist() == nxt
