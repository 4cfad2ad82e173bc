"""The fast matching paths of FuzzyPSL give exactly what the straightforward reference scan gives.

The fast paths: sparse per-level matches, the root grid (min/product), the root
distance bounds kept against the last events (mean/rms with a match floor), the
dimension-by-dimension scan of large root sets, and the optional compiled kernel
(numba: a bound from one byte per coordinate, then the exact reduction). The reference (``FuzzyPSL._reference_match``) evaluates every condition of
every hypothesis. "Identical" means bit for bit: events, trust, the top hypothesis,
the weights, and whole libraries after learning.
"""

import warnings

import numpy as np
import pytest

from hpsl.psl import FuzzyPSL
from hpsl.psl import _kernels, fuzzy

HAVE_NUMBA = _kernels.available()
PATHS = [False, True] if HAVE_NUMBA else [False]

CONFIGS = [
    dict(conjunction="mean", match_floor=0.65, saturation=0.9, strategy="contexts", alpha_hat=0.9),
    dict(conjunction="mean", match_floor=0.65, saturation=0.9, strategy="contexts", alpha_hat=0.8,
         head_floor=0.0),
    dict(conjunction="rms", match_floor=0.5, strategy="contexts"),
    dict(conjunction="mean", match_floor=0.5, strategy="paper7", selection="best-match"),
    dict(conjunction="rms", match_floor=0.4, strategy="paper6"),
    dict(conjunction="min", alpha_hat=0.9),
    dict(conjunction="min", match_floor=0.3, strategy="contexts"),
    dict(conjunction="product", strategy="paper6"),
]


def streams(rng, dim, n, length):
    """A noisy loop (period 23: places recur, so hypotheses fail, match and grow
    children); every other stream on a half-width lattice (exact repeats, ties)."""
    out = []
    phase = np.arange(length)[:, None] * (2 * np.pi / 23) + np.arange(dim)[None, :]
    for i in range(n):
        loop = 3.0 * np.sin(phase + (i % 2) * 0.7) + rng.normal(0, 0.1, size=(length, dim))
        out.append(np.round(loop * 2) / 2 if i % 2 else loop)
    return out


def same_prediction(a, b):
    assert (a.event is None) == (b.event is None)
    if a.event is not None:
        np.testing.assert_array_equal(a.event, b.event)
        assert a.trust == b.trust and a.hypothesis == b.hypothesis
        np.testing.assert_array_equal(a.hypotheses, b.hypotheses)
        np.testing.assert_array_equal(a.weights, b.weights)


def library_state(psl):
    n, k = len(psl), len(psl.contexts)
    return (psl._parent.view().copy(), psl._cond.view().copy(), psl._head.view().copy(),
            psl._num[:n, :k].copy(), psl._den[:n, :k].copy())


def make(cfg, eps, compiled, reference=False):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        psl = FuzzyPSL(eps, **cfg)
    psl._compiled = compiled
    psl._reference = reference
    return psl


# the compiled kernel runs for every conjunction whose matches are bounded (all of these)
CASES = [(cfg, compiled) for cfg in CONFIGS for compiled in PATHS]


@pytest.mark.parametrize("cfg, compiled", CASES,
                         ids=["-".join(f"{v}" for v in c.values()) + ("-compiled" if k else "") for c, k in CASES])
def test_learning_and_prediction_identical_to_the_reference_scan(cfg, compiled, monkeypatch):
    # small thresholds so that the dimension-by-dimension scan and the root grid run
    monkeypatch.setattr(fuzzy, "_ROWWISE_FROM", 64)
    monkeypatch.setattr(fuzzy, "_COMPILED_FROM", 32)
    monkeypatch.setattr(fuzzy._Level, "INDEX_FROM", 128)
    rng = np.random.default_rng(11)
    dim = 8
    eps = rng.uniform(0.6, 1.6, size=dim)
    demos = streams(rng, dim, 4, 130)
    fast = make(cfg, eps, compiled)
    ref = make(cfg, eps, compiled, reference=True)
    for i, demo in enumerate(demos):
        a, b = fast.learn(demo, f"c{i % 3}"), ref.learn(demo, f"c{i % 3}")
        assert a.created == b.created
        np.testing.assert_array_equal(a.trust, b.trust)
        for p, q in zip(a.predictions, b.predictions):
            assert (p is None) == (q is None) and (p is None or np.array_equal(p, q))
    for x, y in zip(library_state(fast), library_state(ref)):
        np.testing.assert_array_equal(x, y)
    assert len(fast) > 150 and fast.max_length >= 3
    # predictions: a continuous test stream (the bounds prune), then jumps (they must not)
    test = streams(rng, dim, 1, 120)[0]
    order = list(range(1, 120)) + list(rng.permutation(np.arange(1, 120))[:40])
    k = len(fast.contexts)
    for t in order:
        hist = test[max(0, t - fast.max_length):t]
        lam = rng.dirichlet(np.ones(k))
        ref_c, ref_per = ref.predict_with_contexts(hist, lam)
        got_c, got_per = fast.predict_with_contexts(hist, lam)
        same_prediction(got_c, ref_c)
        for name in fast.contexts:
            same_prediction(got_per[name], ref_per[name])
        same_prediction(fast.predict(hist, lam), ref.predict(hist, lam))
        assert fast.explain(hist, test[t]) == ref.explain(hist, test[t])
        for la, lb in zip(fast._match(hist * fast._inv_eps, len(hist) - 1),
                          ref._match(hist * ref._inv_eps, len(hist) - 1)):
            np.testing.assert_array_equal(la, lb)


@pytest.mark.parametrize("compiled", PATHS)
@pytest.mark.parametrize("conjunction", ["mean", "rms", "min", "product"])
def test_root_scan_stays_exact_across_far_jumps_wraps_and_huge_values(conjunction, compiled, monkeypatch):
    monkeypatch.setattr(fuzzy, "_COMPILED_FROM", 32)
    monkeypatch.setattr(fuzzy._Level, "INDEX_FROM", 64)
    # queries that jump between far-apart places (the numpy path's running drift passes
    # its re-basing point many times);
    # places 32 cone widths apart (the kernel's bytes wrap around there: they alias),
    # and coordinates near 1e13 cone widths (clipped before they wrap); every answer
    # must still be the full scan's
    rng = np.random.default_rng(5)
    dim = 6
    psl = make(dict(conjunction=conjunction, match_floor=0.6 if conjunction in ("mean", "rms") else 0.2,
                    strategy="contexts"), 1.0, compiled)
    places = [0.0, 32.0, 64.0, -32.0, 1e13, -1e13, 5e300]
    centers = np.vstack([p + rng.normal(0, 0.4, size=(60, dim)) * (1 if abs(p) < 1e12 else 0)
                         + rng.normal(0, 0.4, size=(60, dim)) for p in places])
    psl.learn(centers, "x")
    roots = psl._levels[0]
    rebased = 0
    for i in range(160):
        e = centers[rng.integers(len(centers))] + rng.normal(0, 0.3, size=dim)
        e[rng.integers(dim)] += 32.0 * rng.integers(-2, 3)
        hist = (e * psl._inv_eps)[None]
        fast = psl._match(hist, 0)
        psl._reference = True
        full = psl._match(hist, 0)
        psl._reference = False
        np.testing.assert_array_equal(fast[0], full[0])
        if not compiled and conjunction in ("mean", "rms"):
            assert roots.drift <= fuzzy._REBASE_AT + 2 * dim
            rebased += roots.drift < drift if i else 0
            drift = roots.drift
    if compiled:
        assert roots.quant is not None and roots.quant.n == roots.ids.n
    elif conjunction in ("mean", "rms"):
        assert rebased >= 3
    else:
        assert roots.indexed


def test_quantized_difference_is_a_lower_bound():
    # what the kernel's bound rests on: |byte difference mod 256| - SLACK <= UNITS |a - b|,
    # for near and far pairs, pairs that alias (32 cone widths apart), huge and tiny values
    rng = np.random.default_rng(3)
    base = np.concatenate([rng.normal(0, 3, 4000), rng.normal(0, 1e14, 2000), rng.uniform(-1e300, 1e300, 500),
                           np.array([0.0, 1 / 16, -1 / 16, 15.99, 16.0, 2.0 ** 37, -2.0 ** 37, 1e308, -1e308])])
    tight = 0
    for shift in (rng.normal(0, 0.2, base.size), 32.0 * rng.integers(-3, 4, base.size) + rng.normal(0, 0.1, base.size),
                  np.full(base.size, 1 / 16), rng.normal(0, 1e3, base.size)):
        a, b = base, base + shift
        r = (_kernels.quantize(a).astype(np.int64) - _kernels.quantize(b).astype(np.int64)) % 256
        u = np.minimum(r, 256 - r)
        with np.errstate(over="ignore", invalid="ignore"):
            gap = np.abs(a - b)
        assert np.all((u - _kernels.SLACK) <= _kernels.UNITS * gap)
        tight += np.sum((u - _kernels.SLACK >= _kernels.UNITS * gap - 2) & (gap < 8))
    assert tight > 1000   # and it is not loose: within two units of the truth for most near pairs
    if HAVE_NUMBA:  # the kernel quantizes the conditions it has not seen yet itself: the same bytes
        n = base.size
        cols = base[None, :]
        qcols = np.zeros((1, n), np.uint8)
        _kernels.root_scan()(qcols, 0, n, np.zeros(1, np.int64), cols, np.ascontiguousarray(cols.T),
                             np.zeros(1), 1, 0, -1.0, np.zeros(n, np.int64), np.zeros(n))
        np.testing.assert_array_equal(qcols[0], _kernels.quantize(base))


def test_numpy_and_compiled_paths_agree_on_a_grown_library(monkeypatch):
    monkeypatch.setattr(fuzzy, "_COMPILED_FROM", 32)
    if not HAVE_NUMBA:
        pytest.skip("numba (the 'fast' extra) is not installed")
    rng = np.random.default_rng(2)
    walk = np.cumsum(rng.normal(0, 0.3, size=(3000, 6)), axis=0)
    libs = []
    for compiled in (False, True):
        psl = FuzzyPSL.controller_preset(0.5)
        psl._compiled = compiled
        psl.learn(walk, "w")
        libs.append(psl)
    for x, y in zip(library_state(libs[0]), library_state(libs[1])):
        np.testing.assert_array_equal(x, y)


def test_head_floor_option():
    # a head 0.05 eps off in one of two dimensions: raw membership 0.975
    psl = FuzzyPSL([1.0, 1.0], 0.9, conjunction="mean", match_floor=0.65)
    raw = FuzzyPSL([1.0, 1.0], 0.9, conjunction="mean", match_floor=0.65, head_floor=0.0)
    for lib in (psl, raw):
        lib.add_context("c")
        i = lib._add_hypothesis(None, np.zeros(2), np.array([5.0, 5.0]))
        lib._num[i, 0] = lib._den[i, 0] = 1.0
    at = [5.05, 5.0]
    assert raw.predict([[0.0, 0.0]]).membership(at) == pytest.approx(0.975)
    assert psl.predict([[0.0, 0.0]]).membership(at) == pytest.approx((0.975 - 0.65) / 0.35)
    # conditions keep the match floor either way
    assert raw.predict([[0.8, 0.0]]).event is None       # condition membership 0.6 < 0.65
    # and raw heads fit at alpha_hat itself: 0.91 fits raw, not floored (0.743)
    at = [5.18, 5.0]
    assert raw._membership(raw._head_s.data[:1], np.array(at))[0] >= 0.9
    assert psl._membership(psl._head_s.data[:1], np.array(at))[0] < 0.9
    with pytest.raises(ValueError, match="head_floor"):
        FuzzyPSL(1.0, head_floor=1.0)


def test_head_floor_round_trips_and_old_files_load(tmp_path):
    psl = FuzzyPSL.controller_preset([0.5, 0.5], head_floor=0.0)
    psl.learn(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]), "a")
    psl.save(tmp_path / "lib.npz")
    back = FuzzyPSL.load(tmp_path / "lib.npz")
    assert back.head_floor == 0.0 and back.match_floor == 0.65
    assert FuzzyPSL.controller_preset(0.5).head_floor is None


def test_psl_core_imports_without_numba_and_dart(tmp_path):
    import subprocess
    import sys

    code = ("import sys; sys.modules['numba'] = None; sys.modules['dartpy'] = None; "
            "sys.modules['rerun'] = None\n"
            "import numpy as np\n"
            "from hpsl.psl import FuzzyPSL, _kernels\n"
            "assert not _kernels.available() and _kernels.root_scan() is None\n"
            "p = FuzzyPSL.controller_preset(0.5); p.learn(np.cumsum(np.ones((50, 3)), 0), 'a')\n"
            "print(len(p))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) > 0
