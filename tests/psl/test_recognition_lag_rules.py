"""Rules of the lag measures and the online duration filter that a mutation run of
``hpsl/psl/recognition.py`` left unguarded (docs/testing.md): each test fails when the
rule it names is broken."""

from __future__ import annotations

import re

import numpy as np
import pytest

from hpsl.psl import duration_hazards, evidence_lags, segment_step, switch_lags


def onehot(labels, b):
    out = np.zeros((len(labels), b))
    out[np.arange(len(labels)), labels] = 1.0
    return out


def test_a_tie_counts_for_no_behavior_not_for_any_column():
    # behavior 1 from step 2; steps 2 and 3 tie between behaviors 0 and 1, step 4 names 1
    truth = onehot([0, 0, 1, 1, 1], 2)
    lam = np.array([[0.9, 0.1], [0.9, 0.1], [0.5, 0.5], [0.5, 0.5], [0.2, 0.8]])
    assert switch_lags(lam, truth) == [2]
    three = onehot([0, 0, 1, 1, 2, 2], 3)     # a tie is not behavior 1 nor 2 either
    lam3 = np.array([[1, 0, 0], [1, 0, 0], [0.4, 0.4, 0.2], [0.1, 0.9, 0], [0.1, 0.45, 0.45], [0, 0, 1.0]])
    assert switch_lags(lam3, three) == [1, 1]


def test_switch_lags_of_a_single_behavior_have_no_switch_and_no_tie_rule():
    truth = np.ones((4, 1))
    assert switch_lags(np.ones((4, 1)), truth) == []


def test_evidence_is_weighed_against_the_behavior_just_left():
    # A (0..2), B (3..5), C (6..8): after the switch to C the evidence is C against B
    # (C is as likely as A there, much more likely than B)
    truth = onehot([0, 0, 0, 1, 2, 2, 2], 3)
    like = np.full((7, 3), 1.0)
    like[4:, 1] = 0.1
    assert evidence_lags(like, truth) == [1, 0]
    # a ratio that is exactly 0 (equal likelihoods) does not favour the new behavior
    flat = onehot([0, 0, 1, 1, 1], 2)
    even = np.ones((5, 2))
    even[4, 1] = 2.0
    assert evidence_lags(even, flat) == [2]
    # a log-ratio that sums to a positive value below 1 already favours it
    small = np.ones((5, 2))
    small[2, 1] = 1.5
    assert evidence_lags(small, flat) == [0]
    # a behavior with likelihood 0 on both sides (nan ratio) counts as no evidence
    zeros = np.ones((5, 2))
    zeros[2] = 0.0
    zeros[3, 1] = 2.0
    assert evidence_lags(zeros, flat) == [1]


def test_evidence_lags_name_mismatched_shapes():
    with pytest.raises(ValueError, match=re.escape("likelihoods (3, 2) and truth (3, 3) must both be (T, B)")):
        evidence_lags(np.ones((3, 2)), np.ones((3, 3)))


def test_duration_ceilings_above_one_are_refused():
    with pytest.raises(ValueError, match=re.escape("ceiling must be a number in (0, 1], got 1.5")):
        duration_hazards([[5, 6], [7, 8]], ceiling=1.5)
    assert duration_hazards([[5, 6], [7, 8]], ceiling=1.0).shape[0] == 2


def test_segment_step_checks_its_inputs_and_takes_a_single_behavior():
    haz = duration_hazards([[5, 6], [7, 8]])
    state, lam = segment_step(None, [0.5, 0.5], haz)
    for bad in ([[0.5, 0.5]], [], [np.nan, 1.0], [-1.0, 1.0]):
        with pytest.raises(ValueError, match="likelihood must be a non-empty vector of finite values >= 0"):
            segment_step(state, bad, haz)
    negative = state.copy()
    negative[0, 0], negative[1, 0] = -0.01, negative[1, 0] + 1.0   # finite, sum > 0, one entry < 0
    for bad in (state[:, :-1], np.where(state > 0, np.nan, 0.0), -state, np.zeros_like(state), negative):
        with pytest.raises(ValueError, match=re.escape(f"alpha must be {haz.shape} finite values >= 0, not all 0")):
            segment_step(bad, [0.5, 0.5], haz)
    one = duration_hazards([[5, 6]])
    s1, l1 = segment_step(None, [0.3], one)
    assert l1.tolist() == [1.0]
    s2, l2 = segment_step(s1, [0.7], one)
    assert l2.tolist() == [pytest.approx(1.0)] and s2.shape == one.shape


def test_an_event_no_behavior_explains_keeps_the_filter_as_predicted():
    # all likelihoods 0: the state is the transition's prediction, normalised (not scaled up)
    haz = duration_hazards([[5, 6], [7, 8]])
    state, _ = segment_step(None, [0.8, 0.2], haz)
    kept, lam = segment_step(state, [0.0, 0.0], haz)
    assert kept.sum() == pytest.approx(1.0) and lam.sum() == pytest.approx(1.0)
    assert lam[0] > lam[1]
