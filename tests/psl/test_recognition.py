"""Responsibility and recognition on synthetic data whose answer is known (SPEC section 4)."""

import numpy as np
import pytest

from hpsl.psl import (FuzzyPSL, bayes_responsibility, bayesian_responsibilities,
                      psle_responsibilities, pslh_responsibilities, recognition_error, template)

PATTERNS = {"up": [0, 1, 2, 3], "down": [3, 2, 1, 0], "zig": [0, 2, 1, 3]}
SEGMENTS = ["up", "zig", "down", "up", "zig"]
SEG = 60


def pattern(name, n):
    p = PATTERNS[name]
    return np.array([[p[i % 4]] for i in range(n)], dtype=float)


@pytest.fixture(scope="module")
def switching_stream():
    events = np.vstack([pattern(s, SEG) for s in SEGMENTS])
    labels = [s for s in SEGMENTS for _ in range(SEG)]
    return events, labels


@pytest.fixture(scope="module")
def contextual_library():
    psl = FuzzyPSL(0.5)
    for name in PATTERNS:
        psl.learn(pattern(name, 40), context=name)
    return psl


def test_update_sign_favours_the_matching_context():
    lam = bayes_responsibility([0.5, 0.5], [1.0, 0.0], sigma2=5.0, floor=0.0)
    assert lam[0] > lam[1]
    assert lam.sum() == pytest.approx(1.0)
    # exact value: ratio exp(1 / (2 sigma^2))
    assert lam[0] / lam[1] == pytest.approx(np.exp(1 / 10))


def test_floor_and_log_space_keep_contexts_alive():
    lam = np.array([1 / 3] * 3)
    for _ in range(20000):
        lam = bayes_responsibility(lam, [1.0, 0.0, 0.0], sigma2=0.01, floor=1e-3)
    assert np.all(np.isfinite(lam))
    assert lam.min() == pytest.approx(1e-3)
    assert lam.sum() == pytest.approx(1.0)
    # and the starved context recovers
    for _ in range(50):
        lam = bayes_responsibility(lam, [0.0, 1.0, 0.0], sigma2=0.01, floor=1e-3)
    assert lam.argmax() == 1


@pytest.mark.parametrize("prev, matches, message", [
    ([0.5, 0.5], [1.0], "shape"),
    ([0.5, 0.5], [1.5, 0.0], r"\[0, 1\]"),
    ([0.0, 0.0], [1.0, 0.0], "not all 0"),
    ([0.5, np.nan], [1.0, 0.0], "finite"),
])
def test_update_rejects_bad_input(prev, matches, message):
    with pytest.raises(ValueError, match=message):
        bayes_responsibility(prev, matches)
    with pytest.raises(ValueError, match="floor"):
        bayes_responsibility([0.5, 0.5], [1, 1], floor=0.6)


def dominant_context(lam, contexts):
    """The context with the largest responsibility on each tick; ``None`` on a tie.

    A tie (as at tick 0, where the responsibilities are still uniform) is undecided,
    not a recognition of whichever context happens to be listed first.
    """
    top = lam.max(axis=1, keepdims=True)
    tied = (lam >= top - 1e-12).sum(axis=1) > 1
    dominant = np.array(contexts, dtype=object)[lam.argmax(axis=1)]
    dominant[tied] = None
    return dominant


def test_a_tie_is_undecided_not_the_first_context():
    lam = np.array([[0.5, 0.5], [0.6, 0.4], [0.3, 0.7], [0.25, 0.25 + 1e-15]])
    assert dominant_context(lam, ["a", "b"]).tolist() == [None, "a", "b", None]


def ticks_to_switch(lam, contexts):
    dominant = dominant_context(lam, contexts)
    out = []
    for i, name in enumerate(SEGMENTS):
        seg = dominant[i * SEG:(i + 1) * SEG]
        hit = np.flatnonzero(seg == name)
        assert hit.size, f"segment {i} ({name}) never recognized"
        # once recognized it stays recognized until the segment ends
        assert np.all(seg[hit[0]:] == name), f"segment {i} ({name}) lost after recognition"
        out.append(int(hit[0]))
    return out


def test_bayesian_recognition_segment_by_segment(contextual_library, switching_stream):
    events, labels = switching_stream
    psl = contextual_library
    lam = bayesian_responsibilities(psl, events, sigma2=0.5, floor=1e-3)
    # measured: [1, 7, 8, 6, 7] ticks after each switch (tick 0 is a tie: undecided); error 0.071
    assert max(ticks_to_switch(lam, psl.contexts)) <= 10
    assert recognition_error(lam, template(labels, psl.contexts)) < 0.1


def test_bayesian_recognition_with_paper_sigma(contextual_library, switching_stream):
    events, labels = switching_stream
    psl = contextual_library
    lam = bayesian_responsibilities(psl, events)  # sigma^2 = 5 as in Paper VII: slower switches
    # measured: [1, 43, 40, 31, 33] (tick 0 is a tie: undecided)
    assert max(ticks_to_switch(lam, psl.contexts)) <= 50
    truth = template(labels, psl.contexts)
    # measured 0.365; a uniform guess scores 0.444
    assert recognition_error(lam, truth) < 0.4 < recognition_error(np.ones_like(truth), truth)


def test_psle_and_pslh_recognize_the_segments(contextual_library, switching_stream):
    events, labels = switching_stream
    truth = template(labels, list(PATTERNS))
    alone = {}
    for name in PATTERNS:
        lib = FuzzyPSL(0.5)
        lib.learn(pattern(name, 40), context=name)
        alone[name] = lib
    psle = psle_responsibilities(alone, events, nu=8)
    pslh = pslh_responsibilities(contextual_library, {n: [pattern(n, 40)] for n in PATTERNS},
                                 events, nu=8)
    chance = recognition_error(np.ones_like(truth), truth)
    # measured: PSLE 0.188, PSLH 0.186, uniform guess 0.444
    for lam in (psle, pslh):
        err = recognition_error(lam, truth)
        assert err < 0.25 < chance
        # in the second half of every segment the right behavior dominates
        for i, name in enumerate(SEGMENTS):
            half = lam[i * SEG + SEG // 2:(i + 1) * SEG]
            assert np.all(np.array(list(PATTERNS))[half.argmax(axis=1)] == name)


def test_recognition_error_definition():
    truth = template(["a", "a", "b"], ["a", "b"])
    assert recognition_error(truth, truth) == 0.0
    assert recognition_error(truth[:, ::-1], truth) == 1.0
    # unnormalised input is normalised first
    assert recognition_error(2 * truth, truth) == 0.0
    with pytest.raises(KeyError, match="'c'"):
        template(["a", "c"], ["a", "b"])
    with pytest.raises(ValueError, match="must both be"):
        recognition_error(truth[:2], truth)


def test_psle_and_pslh_with_discrete_libraries():
    from hpsl.psl import DiscretePSL

    patterns = {"up": "ABCD", "down": "DCBA", "zig": "ACBD"}
    segments = ["up", "zig", "down", "up"]
    stream = [patterns[s][i % 4] for s in segments for i in range(40)]
    labels = [s for s in segments for _ in range(40)]
    truth = template(labels, list(patterns))
    alone, together = {}, DiscretePSL()
    for name, p in patterns.items():
        lib = DiscretePSL()
        lib.learn(list(p * 10))
        alone[name] = lib
        together.learn(list(p * 10))
    psle = psle_responsibilities(alone, stream, nu=8)
    pslh = pslh_responsibilities(together, {n: [list(p * 10)] for n, p in patterns.items()},
                                 stream, nu=8)
    # measured: PSLE 0.185, PSLH 0.112 (uniform guess 0.444)
    assert recognition_error(psle, truth) < 0.2
    assert recognition_error(pslh, truth) < 0.15
    for i, name in enumerate(segments):
        half = pslh[i * 40 + 20:(i + 1) * 40]
        assert np.all(np.array(list(patterns))[half.argmax(axis=1)] == name)


def test_discrete_explain_picks_the_longest_right_hypothesis():
    from hpsl.psl import DiscretePSL

    d = DiscretePSL()
    d.learn(list("ABCCABCCABCC"))
    text = [f"{''.join(h.body)}>{h.head}" for h in d.hypotheses]
    assert text[d.explain(list("ABC"), "C")] == "BC>C"
    assert text[d.explain(list("BCC"), "A")] == "CC>A"
    assert text[d.explain(list("C"), "A")] == "C>A"
    assert d.explain(list("AB"), "A") is None


def test_recognition_inputs_are_checked(contextual_library):
    truth = template(["up", "down"], ["up", "down"])
    bad = truth.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="truth must be finite"):
        recognition_error(truth, bad)
    with pytest.raises(ValueError, match="at least one step"):
        recognition_error(np.zeros((0, 2)), np.zeros((0, 2)))
    with pytest.raises(ValueError, match="nu must be a positive int"):
        psle_responsibilities({"up": contextual_library}, pattern("up", 5), nu=2.5)
    with pytest.raises(ValueError, match="empty"):
        psle_responsibilities({"up": contextual_library}, np.zeros((0, 1)))
    with pytest.raises(ValueError, match="NaN or inf"):
        bayesian_responsibilities(contextual_library, np.array([[0.0], [np.nan]]))
