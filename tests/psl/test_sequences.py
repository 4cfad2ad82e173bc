"""The reference symbol streams: their exact content, their defaults and what they refuse.

``quantized_sine`` is checked against the formula evaluated here, level by level;
``noisy_cycles`` against a literal re-statement of its docstring (one uniform draw per
cycle from the seeded generator). The experiments' figures rest on these streams.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hpsl.psl.sequences import noisy_cycles, noisy_cycles_optimum, quantized_sine


def sine_levels(duration, rate, frequency, resolution, amplitude, phase):
    n = int(round(duration * rate))
    levels = math.ceil(2 * amplitude / resolution - 1e-9)
    out = []
    for k in range(n):
        x = amplitude * math.sin(2 * math.pi * frequency * (k / rate) + phase)
        out.append(min(max(math.floor((x + amplitude) / resolution), 0), levels - 1))
    return out


def test_the_defaults_are_paper_ivs_case_3():
    s = quantized_sine()
    assert s == quantized_sine(200.0, 20.0, 0.1, 0.1, 1.0, 0.0)
    assert len(s) == 4000 and min(s) == 0 and max(s) == 19 and len(set(s)) == 20
    # one period is 10 s = 200 samples; it starts at the middle level, rising
    assert s[:3] == [10, 10, 10] and s[50] == 19 and s[150] == 0
    assert all(type(v) is int for v in s[:10])


@pytest.mark.parametrize("kwargs", [
    dict(duration=2.0, rate=4.0, frequency=0.3, resolution=0.5, amplitude=2.0, phase=0.0),
    dict(duration=3.0, rate=5.0, frequency=0.2, resolution=0.25, amplitude=1.0, phase=math.pi / 2),
    dict(duration=1.0, rate=7.0, frequency=0.5, resolution=0.3, amplitude=0.6, phase=-1.0),
])
def test_levels_follow_the_formula(kwargs):
    got = quantized_sine(**kwargs)
    assert got == sine_levels(**kwargs)
    levels = math.ceil(2 * kwargs["amplitude"] / kwargs["resolution"] - 1e-9)
    assert max(got) <= levels - 1 and min(got) >= 0


def test_a_phase_shift_moves_the_start():
    assert quantized_sine(1.0, 4.0, 0.25, 0.5, 1.0, math.pi / 2)[0] == 3   # cos: starts at the top
    assert quantized_sine(1.0, 4.0, 0.25, 0.5, 1.0, -math.pi / 2)[0] == 0  # starts at the bottom
    assert quantized_sine(0.05, 20.0) == [10]  # one sample (duration * rate = 1)


@pytest.mark.parametrize("name", ["duration", "rate", "frequency", "resolution", "amplitude"])
@pytest.mark.parametrize("bad", [0, 0.0, -1.0, float("inf"), float("nan"), "1", None])
def test_sine_refuses_non_positive_or_non_finite_parameters(name, bad):
    with pytest.raises(ValueError, match=f"^{name} must be a positive finite number, got"):
        quantized_sine(**{name: bad})


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "0", None])
def test_sine_refuses_a_bad_phase(bad):
    with pytest.raises(ValueError, match="^phase must be a finite number, got"):
        quantized_sine(phase=bad)


def test_sine_refuses_a_duration_without_samples():
    with pytest.raises(ValueError, match=r"duration \* rate = 0.4 gives no sample"):
        quantized_sine(duration=0.02, rate=20.0)


def literal_cycles(n, cycles, switch, seed):
    rng = np.random.default_rng(seed)
    out = list(cycles[0])
    while len(out) < n:
        out += list(cycles[1] if rng.random() < switch else cycles[0])
    return out[:n]


@pytest.mark.parametrize("n, cycles, switch, seed", [
    (40, ((0, 1, 2, 3), (0, 2, 1, 3)), 0.5, 0),
    (500, ((0, 1, 2, 3), (0, 2, 1, 3)), 0.1, 7),
    (333, ((5, 6), (5, 7, 8, 9, 1)), 0.3, 2),
    (2, ((0, 1, 2, 3), (0, 2, 1, 3)), 0.1, 0),
])
def test_noisy_cycles_is_one_draw_per_cycle_from_the_seeded_generator(n, cycles, switch, seed):
    assert noisy_cycles(n, cycles, switch, seed) == literal_cycles(n, cycles, switch, seed)


def test_noisy_cycles_refills_its_draws_without_changing_the_stream():
    # the draws are made in batches sized for the mean cycle length (plus 20 %); with a
    # rare very long second cycle that never comes, seed 4 needs 117 cycles of the 106
    # the first batch holds: the refill must continue the same stream of draws
    cycles = ((0, 1), tuple([0] + list(range(2, 201))))
    got = noisy_cycles(300, cycles, 0.01, 4)
    assert got == literal_cycles(300, cycles, 0.01, 4) and got[:6] == [0, 1, 0, 1, 0, 1]
    assert noisy_cycles(5000, ((0, 1), (0, 2, 3, 4, 5, 6, 7, 8)), 0.95, 3) == \
        literal_cycles(5000, ((0, 1), (0, 2, 3, 4, 5, 6, 7, 8)), 0.95, 3)


def test_noisy_cycles_defaults():
    s = noisy_cycles()
    assert s == noisy_cycles(20_000, ((0, 1, 2, 3), (0, 2, 1, 3)), 0.1, 0)
    assert s == literal_cycles(20_000, ((0, 1, 2, 3), (0, 2, 1, 3)), 0.1, 0)
    assert noisy_cycles_optimum() == pytest.approx(1 - 0.1 / 4)
    assert all(type(v) is int for v in s[:8])
    # switch 0 and 1 give pure cycles
    assert noisy_cycles(8, switch=0.0) == [0, 1, 2, 3] * 2
    assert noisy_cycles(8, switch=1.0) == [0, 1, 2, 3, 0, 2, 1, 3]


@pytest.mark.parametrize("n", [1, 0, -3, 2.5, True, "10"])
def test_noisy_cycles_refuses_a_bad_length(n):
    with pytest.raises(ValueError, match=r"^n must be an int >= 2, got"):
        noisy_cycles(n)


def test_noisy_cycles_accepts_numpy_ints():
    assert noisy_cycles(np.int64(6), seed=1) == noisy_cycles(6, seed=1)


def test_cycles_are_checked_with_messages_that_show_them():
    with pytest.raises(ValueError, match="^cycles must be two sequences of at least two symbols each$"):
        noisy_cycles(10, cycles=((0, 1), (0,)))
    with pytest.raises(ValueError, match=r"^the two cycles must share their first symbol and differ in their "
                                         r"second, got \(0, 1\) and \(0, 1\)$"):
        noisy_cycles(10, cycles=((0, 1, 2), (0, 1, 3, 4)))
    with pytest.raises(ValueError, match=r"got \(0, 1\) and \(1, 2\)$"):
        noisy_cycles_optimum(cycles=((0, 1, 5), (1, 2, 6)))
