"""The step-by-step contract every discrete learner's trace keeps (DPSL, arbitrated, the peers).

Each learner predicts the next event *before* learning it, and the history restarts with
every demonstration. So the prediction at step ``t`` of ``learn(seq)`` is what a fresh
learner that learned only ``seq[:t + 1]`` predicts after ``seq[:t + 1]``, and the library
size after step ``t`` is that of a fresh learner that learned ``seq[:t + 2]``. These
identities tie each entry of the trace (prediction, error, coverage, size) to its own
step: an entry recorded one step early or late, or a wrong error flag, breaks them.
``evaluate`` must give ``predict``'s answer at every step without learning.
"""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.psl.arbitrated import ArbitratedPSL
from hpsl.psl.discrete import DiscretePSL
from hpsl.psl.markov import MarkovPredictor
from hpsl.psl.peers import BackoffMarkov
from hpsl.psl.slearning import SLearning

LEARNERS = {
    "dpsl": DiscretePSL,
    "dpsl-3": lambda: DiscretePSL(max_length=3),
    "arbitrated": ArbitratedPSL,
    "arbitrated-eager2": lambda: ArbitratedPSL(eager=2, max_length=4, prune=1, patience=1),
    "backoff": BackoffMarkov,
    "backoff-2": lambda: BackoffMarkov(order=2),
    "markov": MarkovPredictor,
    "slearning": SLearning,
    "slearning-3": lambda: SLearning(max_length=3),
}


def stream(n=60, seed=0):
    """A cycle with an ambiguous step and some noise: every kind of step happens."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        out += ["A", "B", "C", "C"] if rng.random() < 0.7 else ["A", "C", "B", "C"]
        if rng.random() < 0.15:
            out.append(str(rng.choice(["B", "D"])))
    return out[:n]


def check_consistent(trace, seq):
    n = len(seq) - 1
    assert len(trace) == n == len(trace.errors) == len(trace.covered) == len(trace.library_size)
    for t, p in enumerate(trace.predictions):
        assert bool(trace.covered[t]) == (p is not None), t
        assert bool(trace.errors[t]) == (p is None or p != seq[t + 1]), t


@pytest.mark.parametrize("name", list(LEARNERS))
def test_each_step_of_learning_is_a_prediction_before_learning(name):
    make = LEARNERS[name]
    seq = stream()
    learner = make()
    trace = learner.learn(seq)
    check_consistent(trace, seq)
    assert trace.library_size[-1] == len(learner)
    assert trace.errors[0] and not trace.covered[0]  # a fresh library predicts nothing
    assert 0 < trace.errors.sum() < len(trace)
    for t in range(len(trace)):
        prefix = make()
        if t:  # a prefix of one event is no demonstration; a fresh learner knows nothing
            prefix.learn(seq[:t + 1])
        assert prefix.predict(seq[:t + 1]) == trace.predictions[t], t
        grown = make()
        grown.learn(seq[:t + 2])
        assert len(grown) == trace.library_size[t], t


@pytest.mark.parametrize("name", list(LEARNERS))
def test_evaluate_is_predict_at_every_step_and_learns_nothing(name):
    learner = LEARNERS[name]()
    learner.learn(stream(seed=1))
    size = len(learner)
    seq = stream(40, seed=2) + ["Z", "A", "B"]  # an event never seen: no prediction after it
    trace = learner.evaluate(seq)
    check_consistent(trace, seq)
    assert [learner.predict(seq[:t + 1]) for t in range(len(seq) - 1)] == list(trace.predictions)
    assert not trace.covered[len(seq) - 3]  # after "Z"
    assert trace.covered.sum() > len(trace) // 2
    assert len(learner) == size and np.all(trace.library_size == size)
    # the last step uncovered too (an unseen event just before the end)
    tail = learner.evaluate(seq[:5] + ["Z", "A"])
    assert not tail.covered[-1] and tail.errors[-1] and tail.predictions[-1] is None
    # evaluating again gives the same (nothing was learned)
    assert learner.evaluate(seq).predictions == trace.predictions


@pytest.mark.parametrize("name", list(LEARNERS))
def test_histories_are_checked_and_named(name):
    learner = LEARNERS[name]()
    learner.learn(stream())
    assert learner.predict([]) is None
    with pytest.raises(TypeError, match="position 1 of the history"):
        learner.predict(["A", ["B"]])
    with pytest.raises(TypeError, match="position 1 of the demonstration"):
        learner.evaluate(["A", ["B"], "C"])
    with pytest.raises(ValueError, match="demonstration has 1 event"):
        learner.evaluate(["A"])
    with pytest.raises(TypeError, match="position 0 of the demonstration 1"):
        learner.learn_many([["A", "B"], [["A"], "B"]])


@pytest.mark.parametrize("name", list(LEARNERS))
def test_demonstrations_are_separate_histories(name):
    make = LEARNERS[name]
    a, b = stream(30, seed=3), stream(30, seed=4)
    one = make()
    traces = one.learn_many([a, b])
    other = make()
    other.learn(a)
    # the second demonstration starts from an empty history: same as learning it alone next
    assert other.learn(b).predictions == traces[1].predictions
    assert traces[1].library_size[-1] == len(one) == len(other)


def test_the_smallest_parameters_are_allowed():
    assert BackoffMarkov(order=1).order == 1
    assert SLearning(max_length=1).max_length == 1
    assert ArbitratedPSL(eager=0, max_length=1).max_length == 1
    assert DiscretePSL(max_length=1).max_length == 1
    for bad in (0, -1, True, 1.0):
        with pytest.raises(ValueError, match="order"):
            BackoffMarkov(order=bad)
        with pytest.raises(ValueError, match="max_length"):
            SLearning(max_length=bad)


def test_slearning_predicts_the_extension_counted_most_not_the_first_created():
    # worked out on this stream: after "...c c" the extension "c" has run more phrases than
    # the earlier-created "b", so it is predicted at the last step (the earliest only wins a tie)
    s = SLearning()
    trace = s.learn(list("accccbcbaccb"))
    assert trace.predictions == (None, None, None, "c", "c", None, "c", None, None, "b", "c")
