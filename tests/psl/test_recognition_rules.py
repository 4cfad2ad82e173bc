"""Recognition functions pinned by values worked out by hand (SPEC section 4 and hpsl's filters).

Each test fixes one rule: the prior row, the clamp floor's second pass, PSLH's window
counts, the history each predictive model is given, the defaults the docs state, the
SwitchingRecognizer's likelihood formula and its leave-one-out, and the messages that
name what is wrong. Stand-ins with fixed answers keep the numbers small.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hpsl.psl import (FuzzyPSL, bayes_responsibility, bayesian_responsibilities, fuzzy_likelihoods,
                      predictive_likelihoods, psle_responsibilities, pslh_responsibilities,
                      recognition_error, switching_recognition, switching_responsibilities)
from hpsl.psl.recognition import SwitchingRecognizer, duration_hazards, segment_responsibilities

UP, DOWN = [0, 1, 2, 3], [3, 2, 1, 0]


def column(values):
    return np.array([[v] for v in values], dtype=float)


@pytest.fixture(scope="module")
def fuzzy():
    lib = FuzzyPSL(0.5)
    lib.learn(column(UP * 6), context="up")
    lib.learn(column(DOWN * 6), context="down")
    return lib


# --------------------------------------------------------------------------- Bayesian update

def test_row_zero_is_the_prior(fuzzy):
    events = column([0, 1, 2, 3, 0])
    lam = bayesian_responsibilities(fuzzy, events)
    np.testing.assert_allclose(lam[0], [0.5, 0.5])
    lam = bayesian_responsibilities(fuzzy, events, prior={"up": 0.8, "down": 0.2})
    np.testing.assert_allclose(lam[0], [0.8, 0.2])
    assert lam[-1, 0] > lam[-1, 1]


def test_bayesian_defaults_are_paper_viis(fuzzy):
    events = column([0, 1, 2, 3, 0, 1])
    np.testing.assert_array_equal(bayesian_responsibilities(fuzzy, events),
                                  bayesian_responsibilities(fuzzy, events, sigma2=5.0, floor=1e-3,
                                                            floor_mode="mix"))
    assert not np.array_equal(bayesian_responsibilities(fuzzy, events),
                              bayesian_responsibilities(fuzzy, events, sigma2=4.0))


def test_bayesian_and_likelihood_messages_name_the_problem(fuzzy):
    empty = FuzzyPSL(0.5)
    for f in (bayesian_responsibilities, fuzzy_likelihoods):
        with pytest.raises(ValueError, match="^the library has no contexts; learn demonstrations first$"):
            f(empty, column([0, 1]))
        with pytest.raises(ValueError, match="stream"):
            f(fuzzy, np.zeros((3, 2)))  # two dimensions for a one-dimensional library
    with pytest.raises(ValueError, match=r"^sigma2 must be > 0, got 0$"):
        fuzzy_likelihoods(fuzzy, column([0, 1]), sigma2=0)


def test_fuzzy_likelihoods_are_paper_viis_factor(fuzzy):
    events = column([0, 1, 2])
    like = fuzzy_likelihoods(fuzzy, events)
    np.testing.assert_array_equal(like[0], [1.0, 1.0])  # no history: all ones
    for t in (1, 2):
        _, per = fuzzy.predict_with_contexts(events[:t])
        m = np.array([per[c].membership(events[t]) for c in fuzzy.contexts])
        np.testing.assert_allclose(like[t], np.exp(-(1 - m) ** 2 / 10.0))
    # "up" predicts 1 after 0 (a full match), "down" 3 (a full miss): 1 and exp(-1/10)
    np.testing.assert_allclose(like[1], [1.0, math.exp(-1 / 10)])
    np.testing.assert_allclose(fuzzy_likelihoods(fuzzy, events, sigma2=0.5)[1], [1.0, math.exp(-1.0)])


def test_the_clamp_floor_takes_a_second_pass_when_scaling_pushes_a_share_below_it():
    # after the update the shares are (0, 0.00100001, 0.99899999): raising the first to the
    # floor scales the second below it, so it is raised too; the rest fills the remainder
    post = bayes_responsibility([1e-300, 0.00100001, 0.99899999], [1.0, 1.0, 1.0], floor=1e-3,
                                floor_mode="clamp")
    np.testing.assert_allclose(post, [1e-3, 1e-3, 0.998], rtol=0, atol=1e-12)
    # a share already above the floor after scaling stays where scaling put it
    post = bayes_responsibility([0.0, 0.3, 0.7], [1.0, 1.0, 1.0], floor=0.1, floor_mode="clamp")
    np.testing.assert_allclose(post, [0.1, 0.27, 0.63])
    # nothing below the floor: unchanged
    np.testing.assert_allclose(bayes_responsibility([0.2, 0.8], [1.0, 1.0], floor=0.1,
                                                    floor_mode="clamp"), [0.2, 0.8])


# --------------------------------------------------------------------------- PSLE / PSLH

class Explainer:
    hypotheses = ()

    def explain(self, history, event):
        return event if event in (1, 2) else None


class Predictor:
    hypotheses = ()

    def __init__(self, step):
        self.step = step

    def predict(self, history):
        return history[-1] + self.step


def test_pslh_counts_a_hypothesis_once_per_step_it_explains():
    training = {"x": [[0, 1, 1, 1, 1]], "y": [[0, 2, 2, 1, 3]]}
    lam = pslh_responsibilities(Explainer(), training, [0, 1, 1], nu=3)
    # t=2: window (none, 1, 1): a_win = {1: 2/3}; x: min(1, 2/3) / (2/3) = 1,
    # y: min(1/4, 2/3) / (2/3) = 3/8 -> normalised (8/11, 3/11)
    np.testing.assert_allclose(lam[2], [8 / 11, 3 / 11])


def test_pslh_is_uniform_where_no_profile_shares_the_windows_hypotheses():
    lam = pslh_responsibilities(Explainer(), {"x": [[0, 1, 1]], "y": [[0, 1]]}, [0, 2, 2], nu=2)
    np.testing.assert_allclose(lam, np.full((3, 2), 0.5))


def test_psle_and_pslh_windows_and_their_defaults():
    libs = {"up": Predictor(1), "same": Predictor(0)}
    stream = list(range(12)) + [11] * 12
    np.testing.assert_array_equal(psle_responsibilities(libs, stream),
                                  psle_responsibilities(libs, stream, nu=10))
    assert not np.array_equal(psle_responsibilities(libs, stream), psle_responsibilities(libs, stream, nu=11))
    # nu = 1: the last step alone
    np.testing.assert_allclose(psle_responsibilities(libs, [0, 1, 1], nu=1), [[0, 0], [1, 0], [0, 1]])
    training = {"x": [[0, 1, 1, 1, 1]], "y": [[0, 2, 2, 1, 3]]}
    s = [0, 1, 2, 2, 2, 2, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2]
    np.testing.assert_array_equal(pslh_responsibilities(Explainer(), training, s),
                                  pslh_responsibilities(Explainer(), training, s, nu=10))
    assert not np.array_equal(pslh_responsibilities(Explainer(), training, s),
                              pslh_responsibilities(Explainer(), training, s, nu=11))
    for bad in (0, -1, True, 1.5):
        with pytest.raises(ValueError, match=r"^nu must be a positive int \(steps in the window\), got"):
            psle_responsibilities(libs, [0, 1], nu=bad)
    with pytest.raises(ValueError, match="^psle_responsibilities needs at least one behavior library$"):
        psle_responsibilities({}, [0, 1])
    with pytest.raises(ValueError, match="^pslh_responsibilities needs at least one behavior$"):
        pslh_responsibilities(Explainer(), {}, [0, 1])
    with pytest.raises(ValueError, match="^the stream is empty$"):
        psle_responsibilities(libs, [])


# --------------------------------------------------------------------------- predictive likelihoods

class Recorder:
    """A model whose probability is fixed and which records the history it is given."""

    def __init__(self, longest=2):
        self._longest = longest
        self.calls = []

    def longest(self):
        return self._longest

    def probability(self, history, event, *, strength, alphabet):
        self.calls.append((list(history), event, strength, alphabet))
        return 0.25


def test_each_model_gets_its_longest_body_of_history_and_the_settings():
    m = Recorder(longest=2)
    out = predictive_likelihoods({"a": m}, ["p", "q", "r", "s"], strength=3.0, alphabet=9)
    assert out.shape == (4, 1) and np.all(out == 0.25)
    assert m.calls == [([], "p", 3.0, 9), (["p"], "q", 3.0, 9), (["p", "q"], "r", 3.0, 9),
                       (["q", "r"], "s", 3.0, 9)]
    m = Recorder(longest=0)  # an empty library still gets one event of history
    predictive_likelihoods({"a": m}, ["p", "q", "r"])
    assert [c[0] for c in m.calls] == [[], ["p"], ["q"]]
    assert {c[2:] for c in m.calls} == {(1.0, 64)}  # the defaults


def test_predictive_likelihoods_messages():
    with pytest.raises(ValueError, match="^predictive_likelihoods needs at least one behavior model$"):
        predictive_likelihoods({}, [1, 2])
    with pytest.raises(TypeError, match=r"the model of 'a' \(object\) has no probability"):
        predictive_likelihoods({"a": object()}, [1, 2])


def test_switching_recognition_is_the_filter_over_the_likelihoods_with_its_defaults():
    from hpsl.psl.arbitrated import ArbitratedPSL
    models = {}
    for name, seq in (("up", UP * 10), ("down", DOWN * 10)):
        models[name] = ArbitratedPSL(eager=2, max_length=2)
        models[name].learn(seq)
    stream = UP * 3 + DOWN * 3
    expected = switching_responsibilities(
        predictive_likelihoods(models, stream, strength=50.0, alphabet=64), 0.9995)
    np.testing.assert_array_equal(switching_recognition(models, stream), expected)
    np.testing.assert_array_equal(
        switching_recognition(models, stream, 0.9, strength=2.0, alphabet=8),
        switching_responsibilities(predictive_likelihoods(models, stream, strength=2.0, alphabet=8), 0.9))


# --------------------------------------------------------------------------- SwitchingRecognizer

TRAINING = {"x": [[0, 0, 0, 0]], "y": [[1, 1, 1, 1]]}


def test_recognizer_likelihood_is_the_library_over_the_behaviors_own_frequencies():
    r = SwitchingRecognizer(order=1, strength=2.0).fit(TRAINING)
    assert r.behaviors == ("x", "y") and r.alphabet == 3  # two symbols and one unseen
    like = r.likelihoods([0, 1])
    # t=0, no history: the base (n_b(e) + s/a) / (N_b + s): x (4 + 2/3) / 6, y (0 + 2/3) / 6
    # t=1, e=1 after 0: x's body (0) counted 0 three times: (0 + 2·base) / (3 + 2), base
    # (0 + 2/3) / 6; y has no body (0): its base (4 + 2/3) / 6
    np.testing.assert_allclose(like, [[7 / 9, 1 / 9], [2 * (1 / 9) / 5, 7 / 9]])
    r = SwitchingRecognizer(order=1, strength=2.0, temper=0.5).fit(TRAINING)
    np.testing.assert_allclose(r.likelihoods([0, 1]) ** 2, like)


def test_recognizer_bodies_are_at_most_order_events():
    r = SwitchingRecognizer(order=2).fit({"x": [[0, 1, 2, 0, 1, 2, 0, 1, 2]], "y": [[2, 1, 0, 2, 1, 0]]})
    assert all(m.longest() <= 2 and m.eager == 2 for m in r.models.values())
    assert all(m.max_length == 2 for m in r.models.values())


def test_recognizer_defaults_and_fresh_state():
    r = SwitchingRecognizer()
    assert r.settings == dict(order=2, strength=50.0, temper=1.0, spread=0.1, stay=0.9995)
    assert r.durations is True and r.behaviors == () and r.models == {} and r.hazards is None
    assert r.alphabet == 1 and r.cv == []
    assert repr(r) == ("SwitchingRecognizer(durations, {'order': 2, 'strength': 50.0, 'temper': 1.0, "
                       "'spread': 0.1, 'stay': 0.9995}, behaviors=[])")
    with pytest.raises(ValueError, match=r"not trained; call fit\(training\) first"):
        r.responsibilities([0, 1])


def test_recognizer_responsibilities_follow_the_chosen_filter():
    stream = [0, 0, 0, 1, 1, 1]
    r = SwitchingRecognizer(order=1, strength=2.0, durations=False, stay=0.9).fit(TRAINING)
    like = r.likelihoods(stream)
    np.testing.assert_allclose(r.responsibilities(stream), switching_responsibilities(like, 0.9))
    d = SwitchingRecognizer(order=1, strength=2.0, spread=0.3).fit(TRAINING)
    np.testing.assert_allclose(d.hazards, duration_hazards([[4], [4]], 0.3))
    np.testing.assert_allclose(d.responsibilities(stream), segment_responsibilities(like, d.hazards))


@pytest.mark.parametrize("kwargs, message", [
    (dict(order=0), r"^order must be an int >= 1, got 0$"),
    (dict(order=1.0), r"^order must be an int >= 1, got 1.0$"),
    (dict(order=True), r"^order must be an int >= 1, got True$"),
    (dict(strength=0), r"^strength must be a number > 0, got 0$"),
    (dict(strength=float("inf")), r"^strength must be a number > 0, got inf$"),
    (dict(strength="1"), r"^strength must be a number > 0, got '1'$"),
    (dict(temper=0.0), r"^temper must be a number > 0 and <= 1.0, got 0.0$"),
    (dict(temper=1.5), r"^temper must be a number > 0 and <= 1.0, got 1.5$"),
    (dict(temper=True), r"^temper must be a number > 0 and <= 1.0, got True$"),
    (dict(spread=-0.1), r"^spread must be a number > 0, got -0.1$"),
    (dict(stay=0.0), r"^stay must be a probability in \(0, 1\], got 0.0$"),
    (dict(stay=1.5), r"^stay must be a probability in \(0, 1\], got 1.5$"),
    (dict(stay=True), r"^stay must be a probability in \(0, 1\], got True$"),
    (dict(stay="1"), r"^stay must be a probability in \(0, 1\], got '1'$"),
    (dict(durations="yes"), r"^durations must be True or False, got 'yes'$"),
])
def test_recognizer_refuses_bad_settings(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SwitchingRecognizer(**kwargs)


def test_recognizer_accepts_the_bounds():
    r = SwitchingRecognizer(order=1, temper=1.0, stay=1.0, strength=1e-9, spread=1e-9)
    assert r.settings["stay"] == 1.0 and r.settings["temper"] == 1.0
    assert SwitchingRecognizer(order=np.int64(3)).settings["order"] == 3


def test_recognizer_training_messages():
    r = SwitchingRecognizer()
    with pytest.raises(ValueError, match="^training must map at least two behaviors to their demonstrations$"):
        r.fit({"x": [[0, 1]]})
    with pytest.raises(ValueError, match="behavior 'y' needs at least one non-empty demonstration"):
        r.fit({"x": [[0, 1]], "y": [[]]})
    with pytest.raises(ValueError, match="^choosing settings by leave-one-out needs at least two "
                                         "demonstrations per behavior$"):
        r.fit({"x": [[0, 1], [0, 1]], "y": [[1, 0]]}, grid={"strength": [1.0]})


@pytest.mark.parametrize("durations", [False, True])
def test_leave_one_out_scores_each_candidate_on_the_held_out_demonstrations(durations):
    training = {"x": [[0, 1, 0, 1, 0, 1], [0, 1, 0, 1, 1, 1, 0]], "y": [[2, 1, 2, 1, 2], [2, 2, 1, 2, 1, 0]]}
    grid = {"strength": [0.5, 20.0], "stay": [0.6, 0.99]}
    r = SwitchingRecognizer(order=1, durations=durations).fit(training, grid=grid)
    assert len(r.cv) == 4
    scores = [s for _, s in r.cv]
    assert scores == sorted(scores) and r.settings == r.cv[0][0]
    for settings, score in r.cv:
        manual = 0.0
        for k in range(2):
            train = {b: [d for i, d in enumerate(ds) if i != k] for b, ds in training.items()}
            stream = training["x"][k] + training["y"][k]
            truth = np.zeros((len(stream), 2))
            truth[:len(training["x"][k]), 0] = 1
            truth[len(training["x"][k]):, 1] = 1
            fold = SwitchingRecognizer(durations=durations, **settings).fit(train)
            manual += recognition_error(fold.responsibilities(stream), truth) / 2
        assert score == pytest.approx(manual), settings


def test_fuzzy_likelihoods_square_a_partial_miss(fuzzy):
    events = column([0, 1.25])  # "up" predicts 1 (cone 0.5 wide): membership 0.5
    _, per = fuzzy.predict_with_contexts(events[:1])
    m = per["up"].membership(events[1])
    assert 0 < m < 1
    assert fuzzy_likelihoods(fuzzy, events)[1, 0] == pytest.approx(math.exp(-(1 - m) ** 2 / 10.0))
    with pytest.raises(ValueError, match=r"^stream must be a 2-D array \(T, D\)"):
        fuzzy_likelihoods(fuzzy, np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match=r"^stream must be a 2-D array \(T, D\)"):
        bayesian_responsibilities(fuzzy, np.zeros((2, 2, 2)))


def test_recognizer_repr_names_its_filter():
    assert repr(SwitchingRecognizer(durations=False)).startswith("SwitchingRecognizer(stay, {")
    assert repr(SwitchingRecognizer()).startswith("SwitchingRecognizer(durations, {")


@pytest.mark.parametrize("behaviors", [2, 3])
def test_the_exact_smoother_is_forward_backward_with_short_segments(behaviors):
    # short segments (a switch within a few events is likely), so the duration-0 and
    # duration-1 states of the backward pass differ and two behaviors are a case apart
    from test_segments import expanded_forward, forward_backward
    from hpsl.psl.recognition import _segment_smoothed_exact

    rng = np.random.default_rng(1)
    like = rng.uniform(0.2, 1.0, (14, behaviors))
    haz = duration_hazards([[2, 4], [3, 5], [2, 3]][:behaviors], spread=0.4, horizon=6)
    prior = np.full(behaviors, 1.0 / behaviors)
    alphas, trans = expanded_forward(like, haz, prior)
    for lag in (2, 5):
        np.testing.assert_allclose(_segment_smoothed_exact(like, haz, prior, lag),
                                   forward_backward(like, trans, alphas, haz.shape[1], lag), atol=1e-10)


def test_switch_lags_count_a_missed_segment_whole_and_check_shapes():
    from hpsl.psl import switch_lags, template

    truth = template([0, 0, 1, 1, 0, 0, 1, 1], [0, 1])
    guess = template([0, 0, 0, 0, 0, 0, 0, 1], [0, 1])
    # switch to 1 at t=2 never followed within its segment (t=7 belongs to a later one): 2;
    # switch to 0 at t=4 followed at once: 0; switch to 1 at t=6 followed at t=7: 1
    assert switch_lags(guess, truth) == [2, 0, 1]
    assert switch_lags([[0.2, 0.8]], [[0.0, 1.0]]) == []  # one step: no switch
    with pytest.raises(ValueError, match=r"^lam \(8, 3\) and truth \(8, 2\) must both be \(T, B\), T >= 1$"):
        switch_lags(np.ones((8, 3)), truth)
    with pytest.raises(ValueError, match=r"must both be \(T, B\)"):
        switch_lags(np.ones(8), np.ones(8))
    with pytest.raises(ValueError, match=r"must both be \(T, B\)"):
        switch_lags(np.ones((0, 2)), np.ones((0, 2)))


def test_the_bayesian_update_starts_at_row_one(fuzzy):
    events = column([0, 1, 2])
    lam = bayesian_responsibilities(fuzzy, events)
    _, per = fuzzy.predict_with_contexts(events[:1], lam[0])
    m = np.array([per[c].membership(events[1]) for c in fuzzy.contexts])
    np.testing.assert_allclose(lam[1], bayes_responsibility(lam[0], m, 5.0, 1e-3))
    assert lam[1, 0] > lam[1, 1]
