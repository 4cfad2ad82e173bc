"""Arbitrated PSL, the back-off Markov peer and the noisy-cycles stream (issue 9)."""

from __future__ import annotations

import numpy as np
import pytest

from hpsl.psl.arbitrated import ArbitratedPSL
from hpsl.psl.discrete import DiscretePSL
from hpsl.psl.markov import MarkovPredictor
from hpsl.psl.peers import BackoffMarkov
from hpsl.psl.sequences import noisy_cycles, noisy_cycles_optimum, quantized_sine


def late_accuracy(trace) -> float:
    return 1.0 - float(trace.errors[len(trace) // 2:].mean())


# --------------------------------------------------------------------------- the stream

def test_noisy_cycles_is_seeded_and_made_of_whole_cycles():
    a, b = noisy_cycles(2000, seed=3), noisy_cycles(2000, seed=3)
    assert a == b and a != noisy_cycles(2000, seed=4)
    assert len(a) == 2000 and a[:4] == [0, 1, 2, 3]
    blocks = {tuple(a[k:k + 4]) for k in range(0, 1996, 4)}
    assert blocks == {(0, 1, 2, 3), (0, 2, 1, 3)}
    share = np.mean([a[k + 1] == 2 for k in range(0, 1996, 4)])
    assert 0.07 < share < 0.13  # switch = 0.1


def test_noisy_cycles_optimum_formula():
    assert noisy_cycles_optimum() == pytest.approx(0.975)
    assert noisy_cycles_optimum(((0, 1, 2), (0, 2, 1, 3, 4)), 0.5) == pytest.approx(1 - 0.5 / 4)
    assert noisy_cycles_optimum(switch=0.9) == pytest.approx(1 - 0.1 / 4)


@pytest.mark.parametrize("kwargs, message", [
    (dict(cycles=((0, 1), (1, 2))), "share their first"),
    (dict(cycles=((0, 1, 2),)), "two sequences"),
    (dict(switch=1.5), "probability"),
    (dict(n=1), "n must be"),
])
def test_noisy_cycles_refuses_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        noisy_cycles(**kwargs)


# --------------------------------------------------------------------------- back-off peer

def test_backoff_uses_the_longest_seen_context():
    m = BackoffMarkov(order=2)
    trace = m.learn(list("ABCCABCCABCC"))
    # step 3: (C) seen once, followed by C -> predicts C, truth A
    assert trace.predictions[:4] == (None, None, None, "C")
    assert m.predict(list("BC")) == "C" and m.predict(list("CC")) == "A"
    assert m.predict(["Z"]) is None and m.predict([]) is None
    assert len(m) == trace.library_size[-1] == 7  # A B C, AB BC CC CA (newest-first keys)
    assert m.evaluate(list("ABCCABCC")).errors.sum() == 0
    assert m.evaluate(list("ZABC")).covered.tolist() == [False, True, True]
    with pytest.raises(ValueError, match="order"):
        BackoffMarkov(order=0)


# --------------------------------------------------------------------------- arbitrated PSL

def test_arbitrated_worked_example_then_no_errors():
    a = ArbitratedPSL()
    trace = a.learn(list("ABCC" * 12))
    assert not trace.errors[8:].any()
    assert a.predict(list("ABC")) == "C" and a.predict(list("BCC")) == "A"
    assert a.predict(["Z"]) is None
    assert trace.library_size[-1] == len(a)
    assert a.evaluate(list("ABCC" * 3)).errors.sum() == 0


def test_arbitrated_reaches_the_optimum_on_noise_where_faithful_psl_does_not():
    seq = noisy_cycles(20_000, seed=0)
    arb, psl, markov = ArbitratedPSL(), DiscretePSL(), MarkovPredictor()
    acc = {name: late_accuracy(m.learn(seq)) for name, m in
           (("arb", arb), ("psl", psl), ("markov", markov))}
    assert acc["markov"] == pytest.approx(0.925, abs=0.005)  # analytic: 1 - 3 * 0.1 / 4
    assert acc["psl"] < acc["arb"]
    assert acc["arb"] == pytest.approx(noisy_cycles_optimum(), abs=0.004)
    assert acc["arb"] >= late_accuracy(BackoffMarkov(8).learn(seq)) - 1e-12
    assert len(arb) < 200 < len(psl)  # the faithful library memorises the noise


def test_arbitrated_library_stops_growing_on_noise():
    a = ArbitratedPSL()
    trace = a.learn(noisy_cycles(100_000, seed=1))
    sizes = trace.library_size
    assert sizes[-1] == len(a)
    assert sizes[-1] - sizes[len(sizes) // 2] <= 5
    assert a.pruned > 0  # grown bodies that kept losing were removed


def test_arbitrated_grows_long_bodies_on_a_long_sine():
    seq = quantized_sine(duration=1000)  # 20,000 events
    a = ArbitratedPSL()
    acc = late_accuracy(a.learn(seq))
    assert a.longest() > a.eager  # chains beyond the eager bodies resolve the plateaus
    assert acc > late_accuracy(BackoffMarkov(8).learn(seq)) + 0.005
    assert acc >= late_accuracy(DiscretePSL().learn(seq))


def test_arbitrated_is_deterministic_and_learns_many():
    seq = noisy_cycles(3000, seed=5)
    t1, t2 = ArbitratedPSL().learn(seq), ArbitratedPSL().learn(seq)
    assert t1.predictions == t2.predictions
    assert np.array_equal(t1.library_size, t2.library_size)
    a = ArbitratedPSL()
    traces = a.learn_many([list("ABAB"), list("ABAB")])
    assert traces[1].predictions[0] == "B"


def test_arbitrated_probability_is_a_smoothed_estimate():
    a = ArbitratedPSL()
    a.learn(list("ABCC" * 12))
    p_right = a.probability(list("ABC"), "C")
    p_wrong = a.probability(list("ABC"), "A")
    assert 0.8 < p_right < 1 and 0 < p_wrong < 0.1
    assert a.probability(["Z"], "A") == pytest.approx(1 / 64)


@pytest.mark.parametrize("kwargs, message", [
    (dict(eager=-1), "eager"), (dict(max_length=0), "max_length"),
    (dict(eager=8, max_length=4), "must be >= eager"), (dict(prune=0), "prune"),
    (dict(patience=True), "patience"),
])
def test_arbitrated_refuses_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ArbitratedPSL(**kwargs)


def test_arbitrated_refuses_bad_input():
    with pytest.raises(TypeError, match="hashable"):
        ArbitratedPSL().learn([1, [2], 3])
    with pytest.raises(ValueError, match="at least 2"):
        ArbitratedPSL().learn([1])
    with pytest.raises(ValueError, match="strength"):
        ArbitratedPSL().probability([1], 1, strength=0)


def test_arbitrated_save_load_round_trip(tmp_path):
    seq = noisy_cycles(5000, seed=2) + [("t", 1), None, 2.5, float("inf")]
    a = ArbitratedPSL()
    a.learn(seq)
    path = tmp_path / "arb.npz"
    a.save(path)
    b = ArbitratedPSL.load(path)
    assert len(b) == len(a) and b.longest() == a.longest() and b.pruned == a.pruned
    more = noisy_cycles(3000, seed=9)
    assert b.evaluate(more).predictions == a.evaluate(more).predictions
    ta, tb = a.learn(more), b.learn(more)  # learning goes on identically
    assert ta.predictions == tb.predictions and np.array_equal(ta.library_size, tb.library_size)
    assert a.probability([0, 1], 2) == b.probability([0, 1], 2)


def test_arbitrated_load_refuses_foreign_and_corrupt_files(tmp_path):
    from hpsl.errors import FileFormatError
    d = DiscretePSL()
    d.learn([1, 2, 3])
    d.save(tmp_path / "d.npz")
    with pytest.raises(FileFormatError, match="DiscretePSL"):
        ArbitratedPSL.load(tmp_path / "d.npz")
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(FileFormatError):
        ArbitratedPSL.load(tmp_path / "bad.npz")
    with pytest.raises(TypeError, match="cannot be saved"):
        a = ArbitratedPSL()
        a.learn([object(), 1])
        a.save(tmp_path / "obj.npz")
    assert not (tmp_path / "obj.npz").exists()


@pytest.mark.parametrize("change, message", [
    (dict(parent=[0]), "not an earlier node"),
    (dict(best=[1]), "never counted"),
    (dict(count=[0]), ">= 1"),
    (dict(key=[7]), "outside the table"),
])
def test_arbitrated_load_refuses_inconsistent_libraries(tmp_path, change, message):
    from hpsl.errors import FileFormatError
    from hpsl.psl._io import save_arrays
    arrays = dict(parent=[-1], key=[0], best=[0], record=[0], pruned=[0],
                  count_node=[0], count_event=[0], count=[1])
    arrays.update(change)
    meta = dict(eager=8, max_length=None, prune=2, patience=2, pruned_total=0, events=["a", "b"])
    save_arrays(tmp_path / "x.npz", "ArbitratedPSL", 1, meta,
                {k: np.asarray(v, dtype=np.int64) for k, v in arrays.items()})
    with pytest.raises(FileFormatError, match=message):
        ArbitratedPSL.load(tmp_path / "x.npz")
