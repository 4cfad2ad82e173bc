"""Optional compiled kernel for :mod:`hpsl.psl.fuzzy` (numba, the ``fast`` extra).

:func:`root_scan` finds the root conditions that match an event in two passes: a
lower bound of every root's distance from quantized coordinates (one byte per
coordinate, :data:`UNITS` per cone width, wrapping around: an eighth of the bytes of
the float64 centers, summed as integers, many roots at a time), then the exact float64 reduction of the few roots
the bound leaves, with the arithmetic of the numpy path in the same order (no
fast-math: no reassociation, no fused multiply-add), so the memberships are identical
to the bit; ``tests/psl/test_fuzzy_fast.py`` checks it against the reference scan.

numba is imported (and the kernel compiled, or loaded from its cache) only when a
library first needs it. Without numba, or with ``HPSL_NO_NUMBA=1`` in the
environment, :func:`root_scan` gives ``None`` and the numpy path runs.
"""

from __future__ import annotations

import importlib.util
import os

import numpy as np

#: Quantization: integer units per cone width (scaled unit).
UNITS = 8
#: A quantized difference ``u`` bounds the scaled one by ``(u - SLACK) / UNITS``:
#: each coordinate is rounded by at most half a unit (one unit between two; scaling by
#: a power of two is exact).
SLACK = 1
#: Coordinates are clipped to this many units before they wrap around (clipping
#: shortens differences; below it the float arithmetic of :func:`quantize` is exact).
_CLIP = float(2 ** 40)

#: The reductions the kernel knows (``FuzzyPSL._reduce``).
MODES = {"mean": 0, "rms": 1, "min": 2, "product": 3}

_scan = None
_tried = False


def available() -> bool:
    """Whether the compiled kernel can be used (numba installed, not switched off)."""
    if os.environ.get("HPSL_NO_NUMBA"):
        return False
    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):  # e.g. blocked with sys.modules["numba"] = None
        return False


def root_scan():
    """The compiled root scan (see ``_define``), or ``None`` without numba."""
    global _scan, _tried
    if not _tried:
        _tried = True
        if available():
            try:
                _scan = _define()
            except ImportError:  # numba there but unusable (e.g. a numpy it does not support)
                _scan = None
    return _scan


def quantize(values: np.ndarray) -> np.ndarray:
    """Scaled coordinates as the kernel's bytes: ``round(UNITS v)`` modulo 256.

    The difference of two bytes, read modulo 256 as a number in ``[-128, 128]``, is at
    most the true (rounded) difference in magnitude: wrapping around and clipping
    only shorten differences, so the bound stays a lower bound (far coordinates that
    alias each other only make it weaker)."""
    q = np.rint(np.clip(values, -_CLIP / UNITS, _CLIP / UNITS) * UNITS)
    q -= 256.0 * np.floor(q / 256.0)
    return q.astype(np.uint8)


def _define():
    import numba

    @numba.njit(cache=True, nogil=True)
    def bound(acc, qcols, d, j0, w, xd, mode):
        """Add dimension ``d`` of roots ``j0..j0+w-1`` to their bounds ``acc`` (int16)."""
        col = qcols[d, j0:j0 + w]
        # u = clip(min(a, 256 - a) - SLACK, 0, UNITS); one loop per mode so that each vectorizes
        if mode == 0:
            for i in range(w):
                u = np.int16(np.int16(col[i]) - xd)
                u = u if u >= 0 else np.int16(-u)
                u = u if u <= 128 else np.int16(256 - u)
                u = np.int16(u - SLACK)
                u = u if u > 0 else np.int16(0)
                acc[i] = np.int16(acc[i] + (u if u < UNITS else np.int16(UNITS)))
        elif mode == 1:
            for i in range(w):
                u = np.int16(np.int16(col[i]) - xd)
                u = u if u >= 0 else np.int16(-u)
                u = u if u <= 128 else np.int16(256 - u)
                u = np.int16(u - SLACK)
                u = u if u > 0 else np.int16(0)
                u = u if u < UNITS else np.int16(UNITS)
                acc[i] = np.int16(acc[i] + u * u)
        else:
            for i in range(w):
                u = np.int16(np.int16(col[i]) - xd)
                u = u if u >= 0 else np.int16(-u)
                u = u if u <= 128 else np.int16(256 - u)
                u = np.int16(u - SLACK)
                u = u if u > 0 else np.int16(0)
                u = u if u < UNITS else np.int16(UNITS)
                acc[i] = acc[i] if acc[i] >= u else u

    @numba.njit(cache=True, nogil=True)
    def quantize1(v):
        """:func:`quantize` of one number."""
        q = np.rint(min(max(v, -_CLIP / UNITS), _CLIP / UNITS) * UNITS)
        return np.uint8(q - 256.0 * np.floor(q / 256.0))

    @numba.njit(cache=True, nogil=True)
    def scan(qcols, qn, n, order, cols, rows, x, first, mode, limit, out_idx, out_s):
        """Roots ``0..n-1`` that can match ``x``, and their exact reductions.

        ``qcols`` (D, >= n) holds the quantized centers of ``cols`` (D, >= n: the
        scaled centers) with their dimensions in ``order`` (the order the bound takes
        them); the first ``qn`` are there already, the rest are quantized first. Per dimension,
        with ``a = (qc - qx) mod 256``, ``u = clip(min(a, 256 - a) - SLACK, 0, UNITS)``
        is at most ``UNITS`` times the scaled difference truncated at 1. The bound is
        the sum of ``u`` (mean), of ``u**2`` (rms) or their max (min, product), taken
        for 1024 roots at a time, dimension after dimension (the roots' additions are
        independent, so they run side by side): the first ``first`` dimensions for
        all of them, the rest only for the roots still below ``limit`` (the match
        radius in those units; every term is >= 0, so a root past it stays past it;
        an int16 sum that wraps only lets a root through). A root whose whole bound is
        below ``limit`` gets its exact reduction from ``rows`` (row-major float64
        scaled centers, dimensions in their own order) against ``x``: the numpy
        path's operations in dimension order (``FuzzyPSL._reduce``). Those roots go
        to ``out_idx``/``out_s`` in ascending order; returns how many."""
        dim = qcols.shape[0]
        for j in range(qn, n):
            for d in range(dim):
                qcols[d, j] = quantize1(cols[order[d], j])
        qx = np.empty(dim, np.int16)
        for d in range(dim):
            qx[d] = quantize1(x[order[d]])
        block = 1024
        acc = np.zeros(block, np.int16)
        live = np.zeros(block, np.int64)
        k = 0
        for j0 in range(0, n, block):
            w = min(block, n - j0)
            acc[:w] = 0
            for d in range(first):
                bound(acc, qcols, d, j0, w, qx[d], mode)
            m = 0
            for i in range(w):
                live[m] = i
                m += acc[i] < limit
            for d in range(first, dim):
                if m == 0:
                    break
                xd = qx[d]
                col = qcols[d]
                m2 = 0
                for c in range(m):
                    i = live[c]
                    u = np.int16(np.int16(col[j0 + i]) - xd)
                    u = u if u >= 0 else np.int16(-u)
                    u = u if u <= 128 else np.int16(256 - u)
                    u = np.int16(u - SLACK)
                    u = u if u > 0 else np.int16(0)
                    u = u if u < UNITS else np.int16(UNITS)
                    if mode == 0:
                        acc[i] = np.int16(acc[i] + u)
                    elif mode == 1:
                        acc[i] = np.int16(acc[i] + u * u)
                    else:
                        acc[i] = acc[i] if acc[i] >= u else u
                    live[m2] = i
                    m2 += acc[i] < limit
                m = m2
            for c in range(m):
                j = j0 + live[c]
                if mode == 0:
                    s = 0.0
                    for d in range(dim):
                        s += min(abs(rows[j, d] - x[d]), 1.0)
                elif mode == 1:
                    s = 0.0
                    for d in range(dim):
                        t = min(abs(rows[j, d] - x[d]), 1.0)
                        s += t * t
                elif mode == 2:
                    s = abs(rows[j, 0] - x[0])
                    for d in range(1, dim):
                        s = max(s, abs(rows[j, d] - x[d]))
                else:
                    s = 1.0
                    for d in range(dim):
                        s *= max(1.0 - abs(rows[j, d] - x[d]), 0.0)
                out_idx[k] = j
                out_s[k] = s
                k += 1
        return k

    return scan
