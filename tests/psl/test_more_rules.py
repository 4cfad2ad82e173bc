"""Rules the mutation run found unguarded after the first round of tests (docs/testing.md).

Each test states a documented rule with a value that follows from it alone: the
back-off model's counts, ties and oldest context; the duration hazards' log-normal
formula and bounds; leave-one-out with three behaviors; what the loaders refuse and
name.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hpsl.errors import FileFormatError
from hpsl.psl._io import load_arrays, save_arrays
from hpsl.psl.arbitrated import ArbitratedPSL
from hpsl.psl.discrete import DiscretePSL
from hpsl.psl.peers import BackoffMarkov
from hpsl.psl.recognition import SwitchingRecognizer, duration_hazards, recognition_error


# --------------------------------------------------------------------------- back-off Markov

def test_backoff_predicts_the_most_frequent_successor_with_ties_to_the_first():
    m = BackoffMarkov(order=1)
    m.learn(list("ABACAC"))
    assert m.predict(["A"]) == "C"  # B once, C twice
    t = BackoffMarkov(order=1)
    t.learn(list("ABAC"))
    assert t.predict(["A"]) == "B"  # B and C once each: B reached the count first
    assert BackoffMarkov().order == 8


def test_backoff_uses_the_first_event_as_a_context():
    m = BackoffMarkov(order=2)
    trace = m.learn(["A", "B"])
    assert len(m) == 1 and trace.library_size.tolist() == [1] and m.predict(["A"]) == "B"
    m.learn(["A", "B", "C"])  # contexts (A), (B), (A, B)
    assert len(m) == 3 and m.predict(["A", "B"]) == "C"


# --------------------------------------------------------------------------- duration hazards

def literal_hazards(lengths, spread, horizon):
    out = []
    for ls in lengths:
        logs = [math.log(x) for x in ls]
        mu = sum(logs) / len(logs)
        sd = max(math.sqrt(sum((v - mu) ** 2 for v in logs) / len(logs)), spread)
        pdf = [math.exp(-((math.log(d) - mu) ** 2) / (2 * sd * sd)) / d for d in range(1, horizon + 1)]
        total = sum(pdf)
        p = [v / total for v in pdf]
        row = []
        for k in range(horizon):
            survive = sum(p[k:])
            row.append(min(max(p[k] / survive, 1e-12), 1.0))
        out.append(row)
    return np.array(out)


def test_hazards_are_the_log_normal_pmf_over_its_survival():
    lengths = [[4, 6], [9, 10, 12]]
    haz = duration_hazards(lengths, spread=0.2, horizon=15)
    assert haz.shape == (2, 15)
    np.testing.assert_allclose(haz, literal_hazards(lengths, 0.2, 15), rtol=1e-9)
    # the default spread is 0.1 and the default horizon at most twice the longest demonstration
    np.testing.assert_allclose(duration_hazards(lengths, horizon=15), literal_hazards(lengths, 0.1, 15), rtol=1e-9)
    assert duration_hazards(lengths).shape[1] <= 24
    assert duration_hazards([[5, 5]], spread=2.0).shape == (1, 10)  # capped at 2 x 5


def test_hazards_accept_the_bounds_and_refuse_the_rest():
    assert duration_hazards([[1, 2]], horizon=1).shape == (1, 1)
    assert duration_hazards([[1]], spread=0.1).shape[1] >= 1
    for horizon in (0, 2.0, True):
        with pytest.raises(ValueError, match=r"^horizon must be a positive int, got"):
            duration_hazards([[5]], horizon=horizon)
    with pytest.raises(ValueError, match=r"^duration_hazards needs at least one length for every behavior$"):
        duration_hazards([[3], []])
    with pytest.raises(ValueError, match=r"^lengths must be >= 1, got \[\[0\.5\]\]$"):
        duration_hazards([[0.5]])


# --------------------------------------------------------------------------- recognizer

def test_leave_one_out_with_three_behaviors_plays_the_held_out_runs_in_order():
    training = {"x": [[0, 0, 1, 0], [0, 1, 0, 0, 0]], "y": [[2, 2, 2], [2, 1, 2, 2]],
                "z": [[3, 3, 1, 3, 3], [3, 3, 3]]}
    grid = {"strength": [0.5, 10.0]}
    for durations in (False, True):
        r = SwitchingRecognizer(order=1, durations=durations).fit(training, grid=grid)
        for settings, score in r.cv:
            manual = 0.0
            for k in range(2):
                train = {b: [d for i, d in enumerate(ds) if i != k] for b, ds in training.items()}
                stream, labels = [], []
                for b, ds in training.items():
                    stream += ds[k]
                    labels += [b] * len(ds[k])
                truth = np.array([[float(lab == b) for b in training] for lab in labels])
                fold = SwitchingRecognizer(durations=durations, **settings).fit(train)
                manual += recognition_error(fold.responsibilities(stream), truth) / 2
            assert score == pytest.approx(manual)


def test_an_untrained_recognizer_says_so():
    with pytest.raises(ValueError, match=r"^the recognizer is not trained; call fit\(training\) first$"):
        SwitchingRecognizer().likelihoods([0, 1])


# --------------------------------------------------------------------------- loaders

def test_a_discrete_file_with_a_stray_member_is_refused_and_errors_name_the_file(tmp_path):
    d = DiscretePSL()
    d.learn(list("ABCC" * 3))
    d.save(tmp_path / "lib.npz")
    meta, arrays = load_arrays(tmp_path / "lib.npz", "DiscretePSL")
    save_arrays(tmp_path / "stray.npz", "DiscretePSL", 1, meta, {**arrays, "extra": np.zeros(1)})
    with pytest.raises(FileFormatError, match="stray member 'extra'"):
        DiscretePSL.load(tmp_path / "stray.npz")
    orphan = dict(body_lengths=np.array([2]), body_events=np.array([0, 1]), heads=np.array([2]),
                  hits=np.array([1]), matches=np.array([1]))
    save_arrays(tmp_path / "orphan.npz", "DiscretePSL", 1, {**meta, "n_hypotheses": 1}, orphan)
    with pytest.raises(FileFormatError, match=r"orphan\.npz: hypothesis 0 has no shorter hypothesis"):
        DiscretePSL.load(tmp_path / "orphan.npz")


def test_an_arbitrated_node_whose_head_is_not_its_most_frequent_is_refused(tmp_path):
    arrays = dict(parent=[-1], key=[0], best=[1], record=[0], pruned=[0],
                  count_node=[0, 0], count_event=[1, 2], count=[1, 3])
    meta = dict(eager=8, max_length=None, prune=2, patience=2, pruned_total=0, events=["a", "b", "c"])
    save_arrays(tmp_path / "x.npz", "ArbitratedPSL", 1, meta,
                {k: np.asarray(v, dtype=np.int64) for k, v in arrays.items()})
    with pytest.raises(FileFormatError, match=r"x\.npz: node 0's head is not its most frequent$"):
        ArbitratedPSL.load(tmp_path / "x.npz")
    arrays["count"] = [3, 3]  # a tie with the head is fine
    save_arrays(tmp_path / "x.npz", "ArbitratedPSL", 1, meta,
                {k: np.asarray(v, dtype=np.int64) for k, v in arrays.items()})
    assert ArbitratedPSL.load(tmp_path / "x.npz").predict(["a"]) == "b"
