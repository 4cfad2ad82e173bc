"""The explicit-duration switching filter, fixed-lag smoothing and the SwitchingRecognizer (issue 9)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hpsl.psl import (SwitchingRecognizer, duration_hazards, recognition_error, segment_responsibilities,
                      smoothed_responsibilities, switch_lags, switching_responsibilities, template)
from hpsl.psl.recognition import _segment_smoothed, _segment_smoothed_exact


def expanded_forward(like, haz, prior):
    """The explicit-duration model written out as an ordinary HMM over (behavior, duration)."""
    T, B = like.shape
    D = haz.shape[1]
    S = B * D
    trans = np.zeros((S, S))
    for b, d in itertools.product(range(B), range(D)):
        i = b * D + d
        trans[i, b * D + min(d + 1, D - 1)] += 1.0 - haz[b, d]
        for o in range(B):
            if o != b:
                trans[i, o * D] += haz[b, d] / (B - 1)
    alpha = np.zeros(S)
    alpha[[b * D for b in range(B)]] = prior
    alphas = []
    for t in range(T):
        if t:
            alpha = alpha @ trans
        alpha = alpha * np.repeat(like[t], D)
        alpha /= alpha.sum()
        alphas.append(alpha)
    return np.array(alphas), trans


def forward_backward(like, trans, alphas, D, lag):
    T = like.shape[0]
    B = like.shape[1]
    out = np.empty((T, B))
    for t in range(T):
        beta = np.ones(trans.shape[0])
        for u in range(min(T - 1, t + lag), t, -1):
            beta = trans @ (np.repeat(like[u], D) * beta)
            beta /= beta.sum()
        p = (alphas[t] * beta).reshape(B, D).sum(axis=1)
        out[t] = p / p.sum()
    return out


@pytest.fixture(scope="module")
def small_case():
    rng = np.random.default_rng(3)
    labels = np.repeat([0, 1, 2, 0], [12, 15, 10, 13])
    like = np.where(np.arange(3)[None] == labels[:, None], 0.6, 0.35) * rng.uniform(0.6, 1.4, (len(labels), 3))
    haz = duration_hazards([[10, 14], [13, 17], [9, 12]], spread=0.15, horizon=20)
    return like, haz, labels


def test_hazards_follow_the_demonstration_lengths():
    haz = duration_hazards([[100, 110, 105], [300, 320]], spread=0.05)
    assert haz.shape[0] == 2 and np.all((haz >= 0) & (haz <= 1))
    survive = np.cumprod(1.0 - haz, axis=1)  # P(segment longer than d)
    assert survive[0, 80] > 0.99 and survive[0, 130] < 0.01  # ends near 105
    assert survive[1, 250] > 0.99 and survive[1, 400] < 0.01  # ends near 310
    wide = duration_hazards([[100, 110, 105], [300, 320]], spread=0.3)
    assert np.cumprod(1.0 - wide, axis=1)[0, 80] < survive[0, 80]  # a wider spread ends earlier too


@pytest.mark.parametrize("args, message", [
    (([],), "at least one length"), (([[10], []],), "at least one length"), (([[0, 5]],), ">= 1"),
    (([[5]], 0.0), "spread"), (([[5]], 0.1, 0), "horizon"),
])
def test_hazards_refuse_bad_input(args, message):
    with pytest.raises(ValueError, match=message):
        duration_hazards(*args)


def test_segment_filter_is_the_expanded_hmm(small_case):
    like, haz, _ = small_case
    prior = np.array([0.5, 0.3, 0.2])
    alphas, _ = expanded_forward(like, haz, prior)
    want = alphas.reshape(len(like), 3, haz.shape[1]).sum(axis=2)
    np.testing.assert_allclose(segment_responsibilities(like, haz, prior), want, atol=1e-12)


def test_fixed_lag_smoothing_is_forward_backward(small_case):
    like, haz, _ = small_case
    prior = np.full(3, 1 / 3)
    alphas, trans = expanded_forward(like, haz, prior)
    for lag in (1, 4):
        want = forward_backward(like, trans, alphas, haz.shape[1], lag)
        np.testing.assert_allclose(_segment_smoothed_exact(like, haz, prior, lag), want, atol=1e-10)
    # the constant switching prior: the same check with B states
    stay = 0.9
    tr = np.full((3, 3), 0.05) + np.eye(3) * 0.85
    a = switching_responsibilities(like, stay)
    want = np.empty_like(a)
    for t in range(len(like)):
        beta = np.ones(3)
        for u in range(min(len(like) - 1, t + 5), t, -1):
            beta = tr @ (like[u] * beta)
        want[t] = a[t] * beta / (a[t] * beta).sum()
    np.testing.assert_allclose(smoothed_responsibilities(like, 5, stay=stay), want, atol=1e-12)
    np.testing.assert_allclose(smoothed_responsibilities(like, 0, stay=stay), a)


def test_fast_smoother_matches_the_exact_one_when_segments_are_long():
    rng = np.random.default_rng(0)
    labels = np.repeat([0, 1, 2, 0], [60, 90, 70, 80])
    like = np.where(np.arange(3)[None] == labels[:, None], 0.5, 0.3) * rng.uniform(0.5, 1.5, (len(labels), 3))
    haz = duration_hazards([[55, 65], [85, 95], [65, 75]], spread=0.1)
    prior = np.full(3, 1 / 3)
    for lag in (1, 8, 20):
        fast = smoothed_responsibilities(like, lag, hazards=haz)
        np.testing.assert_allclose(fast, _segment_smoothed_exact(like, haz, prior, lag), atol=1e-9)
    online = segment_responsibilities(like, haz)
    truth = template(labels.tolist(), [0, 1, 2])
    assert recognition_error(smoothed_responsibilities(like, 20, hazards=haz), truth) < recognition_error(online, truth)
    with pytest.raises(ValueError, match="too long for these durations"):
        smoothed_responsibilities(like, 60, hazards=haz)
    with pytest.raises(ValueError, match="exactly one of"):
        smoothed_responsibilities(like, 5)
    with pytest.raises(ValueError, match="lag"):
        smoothed_responsibilities(like, -1, stay=0.9)


def test_durations_hold_where_a_constant_stay_follows_a_burst():
    # behavior 0 for 200 events, with a burst of 15 events that look like behavior 1 in the middle;
    # demonstrations of both last about 200 events
    like = np.tile([0.6, 0.4], (200, 1))
    like[100:115] = [0.3, 0.7]
    truth = template([0] * 200, [0, 1])
    haz = duration_hazards([[190, 210], [190, 210]], spread=0.05)
    held = segment_responsibilities(like, haz)
    followed = switching_responsibilities(like, 0.99)
    assert held[10:, 0].min() > 0.8 and followed[100:115, 1].max() > 0.5
    assert recognition_error(held, truth) < recognition_error(followed, truth)


PATTERNS = {"up": [0, 1, 2, 3], "down": [3, 2, 1, 0], "zig": [0, 2, 1, 3]}


def noisy(pattern, n, rng, noise=0.1):
    return [int(rng.integers(4)) if rng.random() < noise else PATTERNS[pattern][i % 4] for i in range(n)]


def test_recognizer_chooses_settings_on_the_training_data_and_recognizes():
    rng = np.random.default_rng(1)
    training = {p: [noisy(p, int(rng.integers(50, 70)), rng) for _ in range(4)] for p in PATTERNS}
    order = ["up", "zig", "down", "up"]
    segments = [noisy(p, 60, rng) for p in order]
    stream = [e for s in segments for e in s]
    truth = template([p for p, s in zip(order, segments) for _ in s], list(PATTERNS))
    grid = {"order": (1, 2), "strength": (2.0, 20.0), "spread": (0.1, 0.3)}
    rec = SwitchingRecognizer().fit(training, grid=grid)
    assert len(rec.cv) == 8 and rec.cv[0][1] <= rec.cv[-1][1]
    assert rec.settings == rec.cv[0][0]
    lam = rec.responsibilities(stream)
    assert lam.shape == truth.shape and np.allclose(lam.sum(axis=1), 1.0)
    assert recognition_error(lam, truth) < 0.1 < recognition_error(np.full_like(truth, 1 / 3), truth)
    assert max(switch_lags(lam, truth)) <= 8
    again = SwitchingRecognizer().fit(training, grid=grid).responsibilities(stream)
    np.testing.assert_array_equal(lam, again)  # same data, same result
    smooth = rec.responsibilities(stream, lag=10)
    assert recognition_error(smooth, truth) <= recognition_error(lam, truth)
    flat = SwitchingRecognizer(durations=False, stay=0.98).fit(training)
    assert recognition_error(flat.responsibilities(stream), truth) < 0.15


def test_recognizer_refuses_bad_input():
    with pytest.raises(ValueError, match="at least two behaviors"):
        SwitchingRecognizer().fit({"a": [[1, 2]]})
    with pytest.raises(ValueError, match="non-empty demonstration"):
        SwitchingRecognizer().fit({"a": [[1, 2]], "b": [[]]})
    with pytest.raises(ValueError, match="two demonstrations per behavior"):
        SwitchingRecognizer().fit({"a": [[1, 2]], "b": [[2, 1]]}, grid={"order": (1, 2)})
    with pytest.raises(ValueError, match="unknown settings"):
        SwitchingRecognizer().fit({"a": [[1, 2]] * 2, "b": [[2, 1]] * 2}, grid={"alpha": (1,)})
    with pytest.raises(ValueError, match="not trained"):
        SwitchingRecognizer().responsibilities([1, 2])
    for kwargs, message in (({"order": 0}, "order"), ({"temper": 1.5}, "temper"), ({"strength": 0}, "strength"),
                            ({"stay": 0.0}, "stay"), ({"spread": -1.0}, "spread"), ({"durations": 1}, "durations")):
        with pytest.raises(ValueError, match=message):
            SwitchingRecognizer(**kwargs)


def test_segment_step_runs_the_filter_online(small_case):
    from hpsl.psl import segment_step

    like, haz, _ = small_case
    prior = np.array([0.5, 0.3, 0.2])
    alpha, rows = None, []
    for t in range(like.shape[0]):
        alpha, lam = segment_step(alpha, like[t], haz, prior=prior if alpha is None else None)
        rows.append(lam)
    np.testing.assert_allclose(rows, segment_responsibilities(like, haz, prior), rtol=1e-12)
    with pytest.raises(ValueError, match="alpha"):
        segment_step(np.zeros(haz.shape), like[0], haz)
    with pytest.raises(ValueError, match="likelihood"):
        segment_step(None, -like[0], haz)


def test_a_hazard_ceiling_lets_a_long_segment_hold():
    free = duration_hazards([[40, 42], [40, 41]], 0.05)
    capped = duration_hazards([[40, 42], [40, 41]], 0.05, ceiling=0.05)
    assert free.max() > 0.9 and capped.max() == pytest.approx(0.05)
    np.testing.assert_array_equal(np.minimum(free, 0.05), capped)
    # the evidence says "b" for 120 steps, three times the demonstrated length
    like = np.vstack([np.tile([0.9, 0.1], (30, 1)), np.tile([0.1, 0.9], (120, 1))])
    truth = template(["a"] * 30 + ["b"] * 120, ["a", "b"])
    forced = segment_responsibilities(like, free)
    held = segment_responsibilities(like, capped)
    assert forced[60:, 1].min() < 0.5 < 0.95 < held[40:, 1].min()  # forced out past ~45 steps; held
    assert recognition_error(held, truth) < recognition_error(forced, truth)
    with pytest.raises(ValueError, match="ceiling"):
        duration_hazards([[4]], ceiling=0.0)


def test_held_lags_and_evidence_lags():
    from hpsl.psl import evidence_lags

    truth = template(["a"] * 5 + ["b"] * 6, ["a", "b"])
    lam = np.array([[1, 0]] * 5 + [[0, 1], [1, 0], [1, 0], [0, 1], [0, 1], [0, 1]], dtype=float)
    assert switch_lags(lam, truth) == [0] and switch_lags(lam, truth, hold=3) == [3]
    assert switch_lags(lam, truth, hold=4) == [3]  # to the end of the segment
    like = np.array([[0.9, 0.1]] * 5 + [[0.2, 0.8], [0.9, 0.1], [0.9, 0.1], [0.1, 0.9], [0.1, 0.9], [0.1, 0.9]])
    # log-ratio since the switch: +1.39, -0.81, -3.0, -0.8, +1.39, +3.58
    assert evidence_lags(like, truth) == [0] and evidence_lags(like, truth, hold=2) == [4]
    for bad in (0, True, 1.5):
        with pytest.raises(ValueError, match="hold"):
            switch_lags(lam, truth, hold=bad)
        with pytest.raises(ValueError, match="hold"):
            evidence_lags(like, truth, hold=bad)


def test_a_tie_names_no_behavior_in_switch_lags():
    # switching to the FIRST column: a uniform row at the switch must not count as naming it
    truth = template(["b"] * 4 + ["a"] * 5, ["a", "b"])
    lam = np.array([[0, 1]] * 4 + [[0.5, 0.5], [0.5, 0.5], [0.7, 0.3], [0.7, 0.3], [0.7, 0.3]], dtype=float)
    assert switch_lags(lam, truth) == [2]
    lam[4] = [0.5 + 1e-3, 0.5 - 1e-3]  # a margin above the tie is a decision
    assert switch_lags(lam, truth) == [0]
