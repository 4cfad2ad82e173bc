"""Reference symbol sequences for the discrete learners.

The defaults of :func:`quantized_sine` give the synthetic "Case 3" of Paper IV: a
0.1 Hz sine wave sampled at 20 Hz for 200 s with its amplitude quantized at 0.1,
that is 4000 symbols over 20 levels.
"""

from __future__ import annotations

import math

import numpy as np


def quantized_sine(duration: float = 200.0, rate: float = 20.0, frequency: float = 0.1,
                   resolution: float = 0.1, amplitude: float = 1.0,
                   phase: float = 0.0) -> list[int]:
    """Sample a sine wave and quantize its amplitude into integer levels.

    Parameters
    ----------
    duration
        Length of the signal in seconds (Case 3: 200 s).
    rate
        Sampling rate in Hz (Case 3: 20 Hz).
    frequency
        Frequency of the sine in Hz (Case 3: 0.1 Hz).
    resolution
        Width of one amplitude level (Case 3: 0.1).
    amplitude
        Peak amplitude; the levels cover ``[-amplitude, amplitude]``.
    phase
        Phase offset in radians.

    Returns
    -------
    list of int
        ``round(duration * rate)`` symbols in ``0 .. L-1`` with
        ``L = ceil(2 * amplitude / resolution)`` levels (Case 3: 4000 symbols, 20 levels),
        level 0 being the lowest. Samples on the very top edge go to the top level.
        The samples are plain Python ints so that a library learned from them can be
        saved.
    """
    for name, value in (("duration", duration), ("rate", rate), ("frequency", frequency),
                        ("resolution", resolution), ("amplitude", amplitude)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    if not (isinstance(phase, (int, float)) and math.isfinite(phase)):
        raise ValueError(f"phase must be a finite number, got {phase!r}")
    n = int(round(duration * rate))
    if n < 1:
        raise ValueError(f"duration * rate = {duration * rate} gives no sample")
    levels = int(math.ceil(2.0 * amplitude / resolution - 1e-9))
    t = np.arange(n) / rate
    x = amplitude * np.sin(2.0 * np.pi * frequency * t + phase)
    # Floating-point noise on exact level edges (e.g. sin(2*pi*k) ~ -2e-16) makes some
    # periods differ by one symbol at a crossing; Paper IV's data has such
    # "sampling variations" too, so they are kept rather than rounded away.
    level = np.floor((x + amplitude) / resolution).astype(np.int64)
    return np.clip(level, 0, levels - 1).tolist()


def noisy_cycles(n: int = 20_000, cycles: tuple = ((0, 1, 2, 3), (0, 2, 1, 3)),
                 switch: float = 0.1, seed: int = 0) -> list[int]:
    """A noisy two-cycle automaton: whole cycles of symbols, the next one drawn at random.

    The stream is a concatenation of cycles; after each cycle the next is
    ``cycles[1]`` with probability ``switch`` and ``cycles[0]`` otherwise (the
    first is ``cycles[0]``), cut to ``n`` symbols. Both cycles begin with the same
    symbol and differ in their second, so a predictor that knows the automaton and
    the whole past knows the position exactly except at the branch: the best
    possible online accuracy is :func:`noisy_cycles_optimum` (97.5 % for the
    defaults). The defaults also reuse symbols across the cycles, so a first-order
    Markov chain cannot tell where it is: it reaches ``1 - 3·switch / 4`` = 92.5 %
    (its best guess is wrong after 0, 1 and 2 whenever the second cycle runs).

    Parameters
    ----------
    n
        Number of symbols (>= 2).
    cycles
        Two sequences of ints of length >= 2 with equal first and different second
        symbols.
    switch
        Probability in ``[0, 1]`` that the next cycle is the second.
    seed
        Seed of the NumPy generator that draws the cycles (same seed, same stream).
    """
    _check_cycles(cycles, switch)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n must be an int >= 2, got {n!r}")
    rng = np.random.default_rng(seed)
    mean = (1 - switch) * len(cycles[0]) + switch * len(cycles[1])
    draws = rng.random(int(n / mean * 1.2) + 16) < switch
    out: list[int] = list(cycles[0])
    k = 0
    while len(out) < n:
        if k == len(draws):
            draws = rng.random(len(draws)) < switch
            k = 0
        out.extend(cycles[1] if draws[k] else cycles[0])
        k += 1
    return [int(s) for s in out[:n]]


def noisy_cycles_optimum(cycles: tuple = ((0, 1, 2, 3), (0, 2, 1, 3)),
                         switch: float = 0.1) -> float:
    """The best long-run online accuracy on :func:`noisy_cycles`.

    Every step is predictable from the past except the one after each cycle's
    first symbol, where the best guess (the likelier cycle) is right with
    probability ``max(switch, 1 - switch)``. One such branch falls in every cycle,
    whose mean length is ``(1 - switch)·|c_0| + switch·|c_1|``.
    """
    _check_cycles(cycles, switch)
    mean = (1 - switch) * len(cycles[0]) + switch * len(cycles[1])
    return 1.0 - min(switch, 1.0 - switch) / mean


def _check_cycles(cycles, switch) -> None:
    if len(cycles) != 2 or any(len(c) < 2 for c in cycles):
        raise ValueError("cycles must be two sequences of at least two symbols each")
    if cycles[0][0] != cycles[1][0] or cycles[0][1] == cycles[1][1]:
        raise ValueError("the two cycles must share their first symbol and differ in their "
                         f"second, got {cycles[0][:2]} and {cycles[1][:2]}")
    if not (isinstance(switch, (int, float)) and 0.0 <= switch <= 1.0):
        raise ValueError(f"switch must be a probability in [0, 1], got {switch!r}")
