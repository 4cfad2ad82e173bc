"""The segment (explicit-duration) filter and smoothers: their checks and their edge cases.

``test_segments.py`` checks the filter against the expanded HMM and the smoother against
forward-backward on one case; here: what each entry point refuses (with its message),
the prior and hazards at their bounds, one behavior, a horizon shorter than the lag,
rows of zero likelihood, and the recognizer's choice between filter and smoother.
"""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.psl import (SwitchingRecognizer, segment_responsibilities, smoothed_responsibilities,
                      switching_responsibilities)
from hpsl.psl.recognition import _segment_smoothed, _segment_smoothed_exact


def stream_likelihoods(labels, B, seed=0):
    rng = np.random.default_rng(seed)
    labels = np.asarray(labels)
    return np.where(np.arange(B)[None] == labels[:, None], 0.6, 0.3) * rng.uniform(0.7, 1.3, (len(labels), B))


def test_the_prior_is_checked_and_normalised():
    like = stream_likelihoods([0, 0, 1], 2)
    haz = np.full((2, 4), 0.01)
    np.testing.assert_allclose(segment_responsibilities(like, haz),
                               segment_responsibilities(like, haz, prior=[0.5, 0.5]))
    np.testing.assert_allclose(segment_responsibilities(like, haz, prior=[2.0, 6.0]),
                               segment_responsibilities(like, haz, prior=[0.25, 0.75]))
    np.testing.assert_allclose(segment_responsibilities(like[:1], haz, prior=[0.0, 1.0]), [[0.0, 1.0]])
    for bad in ([0.5, 0.5, 0.0], [0.5, -0.1], [0.0, 0.0], [np.nan, 1.0], [[0.5, 0.5]]):
        with pytest.raises(ValueError, match=r"^prior must be 2 finite shares >= 0, not all 0; got"):
            segment_responsibilities(like, haz, prior=bad)


def test_hazards_are_checked():
    like = stream_likelihoods([0, 1], 2)
    for bad in (np.full((3, 4), 0.1), np.full((2, 0), 0.1), np.full(4, 0.1), np.full((2, 4, 1), 0.1)):
        with pytest.raises(ValueError, match=r"^hazards must have shape \(2, D\) \(one row per behavior\), got"):
            segment_responsibilities(like, bad)
    for value in (-0.1, 1.5, np.nan):
        bad = np.full((2, 4), 0.1)
        bad[1, 2] = value
        with pytest.raises(ValueError, match=r"^hazards must lie in \[0, 1\]$"):
            segment_responsibilities(like, bad)
    # the bounds 0 and 1 and a single column are allowed
    edge = np.array([[0.0], [1.0]])
    assert segment_responsibilities(like, edge).shape == (2, 2)
    assert segment_responsibilities(like, [[0.0, 1.0], [1.0, 0.0]]).shape == (2, 2)


def test_likelihoods_are_checked():
    haz = np.full((2, 3), 0.1)
    for bad in (np.ones(3), np.ones((0, 2)), np.ones((3, 0))):
        with pytest.raises(ValueError, match=r"^likelihoods must have shape \(T, B\) with T, B >= 1, got"):
            smoothed_responsibilities(bad, 1, hazards=haz)
    for value in (-1.0, np.inf, np.nan):
        bad = np.ones((3, 2))
        bad[1, 1] = value
        with pytest.raises(ValueError, match=r"^likelihoods must be finite and >= 0$"):
            smoothed_responsibilities(bad, 1, stay=0.9)


@pytest.mark.parametrize("B", [1, 2, 3])
@pytest.mark.parametrize("lag", [1, 3, 5])
def test_the_fast_smoother_is_the_exact_one_with_rare_switches(B, lag):
    # hazards of 1e-4 per event on a horizon of 6, switches every 30 events; lag 5 = D - 1
    # is the longest look-back the filter's state tells apart (the last bin: 6 events or more)
    labels = np.repeat(np.arange(4) % B, 30)
    like = stream_likelihoods(labels, B, seed=B)
    haz = np.full((B, 6), 1e-4)
    prior = np.full(B, 1.0 / B)
    fast = smoothed_responsibilities(like, lag, hazards=haz)
    np.testing.assert_allclose(fast, _segment_smoothed_exact(like, haz, prior, lag), atol=1e-5)
    np.testing.assert_allclose(fast.sum(axis=1), 1.0)
    np.testing.assert_allclose(smoothed_responsibilities(like, 0, hazards=haz), segment_responsibilities(like, haz))
    # a lag beyond the horizon is an approximation (durations past D - 1 are one state), still a distribution
    longer = smoothed_responsibilities(like, 8, hazards=haz)
    assert np.all(np.isfinite(longer)) and np.allclose(longer.sum(axis=1), 1.0)


def test_a_row_of_zero_likelihoods_leaves_the_prediction():
    labels = np.repeat([0, 1], 20)
    like = stream_likelihoods(labels, 2)
    like[10] = 0.0
    haz = np.full((2, 5), 1e-4)
    prior = np.array([0.5, 0.5])
    fast = _segment_smoothed(like, haz, prior, 3)
    np.testing.assert_allclose(fast, _segment_smoothed_exact(np.where(like > 0, like, 1.0), haz, prior, 3),
                               atol=1e-6)
    online = segment_responsibilities(like, haz)
    assert np.all(np.isfinite(online)) and np.all(np.isfinite(fast))
    np.testing.assert_allclose(online[10], online[9], atol=1e-3)  # nothing learned at row 10
    # all likelihoods zero: the prior throughout
    np.testing.assert_allclose(_segment_smoothed(np.zeros((4, 2)), haz, prior, 2), np.full((4, 2), 0.5))
    np.testing.assert_allclose(_segment_smoothed(np.zeros((4, 3)), np.full((3, 5), 1e-4), np.full(3, 1 / 3), 2),
                               np.full((4, 3), 1 / 3))


def test_the_recognizer_smooths_with_the_filter_it_was_built_with():
    training = {"x": [[0, 0, 0, 0, 0, 0]], "y": [[1, 1, 1, 1, 1, 1]]}
    stream = [0, 0, 0, 0, 1, 1, 1, 1]
    for durations in (False, True):
        r = SwitchingRecognizer(order=1, strength=2.0, durations=durations, stay=0.8).fit(training)
        like = r.likelihoods(stream)
        if durations:
            online = segment_responsibilities(like, r.hazards)
            lagged = smoothed_responsibilities(like, 1, hazards=r.hazards)
        else:
            online = switching_responsibilities(like, 0.8)
            lagged = smoothed_responsibilities(like, 1, stay=0.8)
        np.testing.assert_allclose(r.responsibilities(stream), online)
        np.testing.assert_allclose(r.responsibilities(stream, lag=1), lagged)
        assert not np.allclose(lagged, online)
        with pytest.raises(ValueError, match=r"^lag must be an int >= 0 \(events of look-ahead\), got -1$"):
            r.responsibilities(stream, lag=-1)


def test_a_behavior_that_never_ends_gives_no_division_by_zero():
    # behavior 0's hazard is 0: no segment of it ever ends, so its end mass is exactly 0
    labels = np.repeat([0, 1, 0], 15)
    like = stream_likelihoods(labels, 2, seed=5)
    haz = np.array([[0.0] * 6, [1e-4] * 6])
    prior = np.array([0.5, 0.5])
    fast = smoothed_responsibilities(like, 3, hazards=haz)
    assert np.all(np.isfinite(fast))
    np.testing.assert_allclose(fast, _segment_smoothed_exact(like, haz, prior, 3), atol=1e-5)


def test_the_smoothers_use_the_prior_they_are_given():
    labels = np.repeat([0, 1], 10)
    like = stream_likelihoods(labels, 2, seed=2)
    haz = np.full((2, 6), 1e-4)
    prior = [0.9, 0.1]
    for lag in (0, 2):
        np.testing.assert_allclose(smoothed_responsibilities(like, lag, hazards=haz, prior=prior),
                                   _segment_smoothed_exact(like, haz, np.array(prior), lag) if lag else
                                   segment_responsibilities(like, haz, prior), atol=1e-5)
        assert not np.allclose(smoothed_responsibilities(like, lag, hazards=haz, prior=prior),
                               smoothed_responsibilities(like, lag, hazards=haz))
    # the constant switching prior: row 0 with a lag of 2 is P(b at 0 | e_0..e_2) from the prior
    stay = 0.9
    alpha = switching_responsibilities(like, stay, prior)
    trans = np.array([[stay, 1 - stay], [1 - stay, stay]])
    beta = trans @ (like[1] * (trans @ like[2]))
    want = alpha[0] * beta / (alpha[0] * beta).sum()
    np.testing.assert_allclose(smoothed_responsibilities(like, 2, stay=stay, prior=prior)[0], want)


def test_one_behavior_is_certain_under_either_smoother():
    like = stream_likelihoods([0] * 8, 1)
    np.testing.assert_allclose(smoothed_responsibilities(like, 3, stay=0.9), np.ones((8, 1)))
    np.testing.assert_allclose(smoothed_responsibilities(like, 3, hazards=np.full((1, 5), 1e-4)), np.ones((8, 1)))


def test_a_lag_too_long_for_the_durations_is_refused_with_the_way_out():
    like = stream_likelihoods([0, 1] * 5, 2)
    with pytest.raises(ValueError, match=r"^lag 3 is too long for these durations: a segment ends within 3 events "
                                         r"with probability up to 0\.271 \(the smoother assumes at most one switch "
                                         r"within the lag\); use a shorter lag or the constant switching prior "
                                         r"\(stay=\)$"):
        smoothed_responsibilities(like, 3, hazards=np.full((2, 6), 0.1))
    with pytest.raises(ValueError, match=r"^give exactly one of stay \(constant switching prior\) or hazards"):
        smoothed_responsibilities(like, 1, stay=0.9, hazards=np.full((2, 6), 0.1))


def test_an_empty_grid_axis_is_refused():
    training = {"x": [[0, 0], [0, 0, 0]], "y": [[1, 1], [1, 1, 1]]}
    with pytest.raises(ValueError, match=r"^grid\['strength'\] is empty$"):
        SwitchingRecognizer().fit(training, grid={"strength": []})
    with pytest.raises(ValueError, match=r"^unknown settings in grid: \['speed'\]; choose from"):
        SwitchingRecognizer().fit(training, grid={"speed": [1]})
