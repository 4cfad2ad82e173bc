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
