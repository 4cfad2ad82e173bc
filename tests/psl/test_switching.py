"""The switching recognizer and the floor modes (issue 9), on streams whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.psl import (DiscretePSL, FuzzyPSL, bayes_responsibility, bayesian_responsibilities,
                      recognition_error, template)
from hpsl.psl.arbitrated import ArbitratedPSL
from hpsl.psl.recognition import (fuzzy_likelihoods, predictive_likelihoods, switch_lags,
                                  switching_recognition, switching_responsibilities)

PATTERNS = {"up": [0, 1, 2, 3], "down": [3, 2, 1, 0], "zig": [0, 2, 1, 3]}
SEGMENTS = ["up", "zig", "down", "up", "zig"]
SEG = 60


def discrete_stream(seed: int = 0, noise: float = 0.05):
    """Segments of the three patterns, each symbol replaced by a random one with prob ``noise``."""
    rng = np.random.default_rng(seed)
    seq, labels = [], []
    for s in SEGMENTS:
        for i in range(SEG):
            seq.append(int(rng.integers(4)) if rng.random() < noise else PATTERNS[s][i % 4])
            labels.append(s)
    return seq, template(labels, list(PATTERNS))


@pytest.fixture(scope="module")
def skill_models():
    models = {}
    for name, p in PATTERNS.items():
        models[name] = ArbitratedPSL(eager=2, max_length=2)
        models[name].learn_many([[p[i % 4] for i in range(40)] for _ in range(3)])
    return models


def test_switching_recognition_beats_uniform_and_lagged_guesses(skill_models):
    seq, truth = discrete_stream()
    lam = switching_recognition(skill_models, seq, stay=0.98, strength=1.0)
    assert lam.shape == truth.shape and np.allclose(lam.sum(axis=1), 1.0)
    err = recognition_error(lam, truth)
    lagged = np.vstack([np.full((5, 3), 1 / 3), truth[:-5]])  # the truth, 5 steps late
    assert err < 0.05 < recognition_error(lagged, truth)
    assert recognition_error(np.full_like(truth, 1 / 3), truth) == pytest.approx(4 / 9)
    assert max(switch_lags(lam, truth)) <= 4
    assert np.array_equal(lam, switching_recognition(skill_models, seq, stay=0.98, strength=1.0))


def test_switching_recognition_works_with_faithful_dpsl():
    models = {}
    for name, p in PATTERNS.items():
        models[name] = DiscretePSL(max_length=2)
        models[name].learn([p[i % 4] for i in range(80)])
    seq, truth = discrete_stream(seed=1)
    lam = switching_recognition(models, seq, stay=0.98, strength=1.0)
    assert recognition_error(lam, truth) < 0.06


def test_probabilities_are_normalised_over_the_alphabet(skill_models):
    a = skill_models["zig"]
    for history in ([0], [0, 2], [3, 0], [], [9]):
        total = sum(a.probability(history, e, strength=2.0, alphabet=4) for e in range(4))
        assert total == pytest.approx(1.0)
    d = DiscretePSL()
    d.learn(list("ABCC" * 12))
    total = sum(d.probability(list("ABC"), e, alphabet=3) for e in "ABC")
    assert 0.9 < total <= 1.0 + 1e-12
    assert d.probability(list("ABC"), "C") > 0.8 > d.probability(list("ABC"), "A")
    assert d.predict(list("ABC")) == "C"  # unchanged by the new method


def test_filter_holds_against_isolated_outliers():
    # behavior 0 throughout; every 10th event is 20 times likelier under behavior 1
    like = np.ones((100, 2))
    like[:, 0] = 0.9
    like[:, 1] = 0.5
    like[::10, 0], like[::10, 1] = 0.02, 0.4
    lam = switching_responsibilities(like, stay=0.99)
    assert lam[20:, 0].min() > 0.5  # dips at each outlier, never hands over
    assert lam[19, 0] > 0.97  # and recovers before the next one


def test_filter_exact_first_step_and_stay_one():
    lam = switching_responsibilities([[0.2, 0.6], [0.5, 0.5]], stay=0.9, prior=[0.5, 0.5])
    assert lam[0] == pytest.approx([0.25, 0.75])
    # step 2: prediction 0.9*λ + 0.1*(1-λ), equal likelihoods leave it
    assert lam[1] == pytest.approx([0.9 * 0.25 + 0.1 * 0.75, 0.9 * 0.75 + 0.1 * 0.25])
    held = switching_responsibilities([[1.0, 0.0], [0.0, 1.0]], stay=1.0)
    assert held[1] == pytest.approx([1.0, 0.0])  # nothing can switch: a zero row keeps λ


@pytest.mark.parametrize("like, kwargs, message", [
    (np.ones(3), {}, "shape"), (np.full((2, 2), np.nan), {}, "finite"),
    (np.ones((2, 2)), {"stay": 0.0}, "stay"), (np.ones((2, 2)), {"stay": 1.5}, "stay"),
    (np.ones((2, 2)), {"prior": [1.0]}, "prior"), (-np.ones((2, 2)), {}, ">= 0"),
])
def test_filter_refuses_bad_input(like, kwargs, message):
    with pytest.raises(ValueError, match=message):
        switching_responsibilities(like, **kwargs)


def test_predictive_likelihoods_refuses_models_without_probability():
    with pytest.raises(TypeError, match="probability"):
        predictive_likelihoods({"a": object()}, [1, 2, 3])
    with pytest.raises(ValueError, match="at least one"):
        predictive_likelihoods({}, [1, 2, 3])


def test_switch_lags_exact():
    truth = template(list("aaaabbbbbbaaa"), ["a", "b"])
    guess = template(list("aaaaaabbbbbbb"), ["a", "b"])
    # a->b at 4 followed at 6 (lag 2); b->a at 10 never followed (segment of 3)
    assert switch_lags(guess, truth) == [2, 3]
    assert switch_lags(truth, truth) == [0, 0]


# --------------------------------------------------------------------------- floor modes

def test_floor_modes_where_a_loser_settles():
    mix = clamp = np.full(3, 1 / 3)
    for _ in range(500):
        mix = bayes_responsibility(mix, [1.0, 0.0, 0.0], 5.0, 1e-3)          # positional: as before
        clamp = bayes_responsibility(clamp, [1.0, 0.0, 0.0], 5.0, 1e-3, "clamp")
    # mix: the fixed point of l = f + (1 - 3f) l q / (l q + (1 - 2l)) with q = exp(-0.1)
    assert mix[1] == pytest.approx(0.0104, abs=2e-4)
    assert clamp[1] == pytest.approx(1e-3) and clamp[2] == pytest.approx(1e-3)
    assert clamp.sum() == pytest.approx(1.0) and mix.sum() == pytest.approx(1.0)
    # a share above the floor is left in proportion
    out = bayes_responsibility([0.5, 0.5], [1.0, 1.0], floor=1e-3, floor_mode="clamp")
    assert out == pytest.approx([0.5, 0.5])
    with pytest.raises(ValueError, match="floor_mode"):
        bayes_responsibility([0.5, 0.5], [1.0, 0.0], floor_mode="max")


def test_clamp_keeps_every_share_at_the_floor_or_above():
    rng = np.random.default_rng(0)
    for _ in range(200):
        k = int(rng.integers(2, 6))
        prev = rng.dirichlet(np.full(k, 0.1)) + 1e-12
        out = bayes_responsibility(prev, rng.random(k), sigma2=0.01, floor=0.01, floor_mode="clamp")
        assert out.min() >= 0.01 - 1e-12 and out.sum() == pytest.approx(1.0)


def test_fuzzy_likelihoods_in_the_switching_filter_beat_the_floored_update():
    psl = FuzzyPSL(0.5)
    for name, p in PATTERNS.items():
        psl.learn(np.array([[p[i % 4]] for i in range(40)], dtype=float), context=name)
    events = np.vstack([np.array([[PATTERNS[s][i % 4]] for i in range(SEG)], dtype=float)
                        for s in SEGMENTS])
    truth = template([s for s in SEGMENTS for _ in range(SEG)], list(psl.contexts))
    floored = bayesian_responsibilities(psl, events, sigma2=0.5)
    like = fuzzy_likelihoods(psl, events, sigma2=0.5)
    assert like.shape == truth.shape and np.all(like[0] == 1.0)
    switched = switching_responsibilities(like, stay=0.99)
    assert recognition_error(switched, truth) < recognition_error(floored, truth) - 0.005
    clamped = bayesian_responsibilities(psl, events, sigma2=0.5, floor_mode="clamp")
    assert clamped[20:].min() == pytest.approx(1e-3)
