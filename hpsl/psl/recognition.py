"""Responsibility and behavior recognition (SPEC section 4; Papers V and VII).

- :func:`bayes_responsibility`: one step of the Bayesian (MOSAIC-like) update.
- :func:`bayesian_responsibilities`: that update run over a stream with a :class:`FuzzyPSL`.
- :func:`psle_responsibilities`: PSLE comparison, one library per behavior.
- :func:`pslh_responsibilities`: PSLH comparison, one library for all behaviors.
- :func:`recognition_error`: mean absolute difference to a ground-truth template.

Learners are used through their public methods only (``predict``, ``explain``), so
discrete and fuzzy libraries both work where the method says so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from hpsl.psl.fuzzy import FuzzyPSL


def bayes_responsibility(prev, matches, sigma2: float = 5.0, floor: float = 1e-3) -> np.ndarray:
    """One Bayesian responsibility update (Paper VII eq. 11, with the corrected sign).

    ``λ_t(C) ∝ λ_{t-1}(C) · exp(-(1 - Ê^C_t(e_t))² / (2σ²))``, computed in log space and
    normalised; then every share is lifted to at least ``floor`` (``λ ← floor + (1 - K·floor)·λ``)
    so that a context can recover.

    Parameters
    ----------
    prev
        Previous responsibilities, shape (K,), non-negative.
    matches
        ``Ê^C_t(e_t)`` per context, in [0, 1], shape (K,).
    sigma2
        The variance ``σ²`` (5 in Paper VII).
    floor
        Minimum share per context, ``0 <= floor < 1/K``.
    """
    lam = np.asarray(prev, dtype=np.float64)
    m = np.asarray(matches, dtype=np.float64)
    if lam.ndim != 1 or lam.size == 0:
        raise ValueError(f"prev must be a non-empty vector, got shape {lam.shape}")
    if m.shape != lam.shape:
        raise ValueError(f"matches has shape {m.shape}, expected {lam.shape} (one per context)")
    if not (np.all(np.isfinite(lam)) and np.all(lam >= 0) and lam.sum() > 0):
        raise ValueError(f"prev must be finite, >= 0 and not all 0, got {lam.tolist()}")
    if not (np.all(np.isfinite(m)) and np.all((m >= 0) & (m <= 1))):
        raise ValueError(f"matches must lie in [0, 1], got {m.tolist()}")
    if not sigma2 > 0:
        raise ValueError(f"sigma2 must be > 0, got {sigma2!r}")
    k = lam.size
    if not 0 <= floor < 1.0 / k:
        raise ValueError(f"floor must be in [0, 1/K) = [0, {1.0 / k:.4g}), got {floor!r}")
    with np.errstate(divide="ignore"):
        log = np.log(lam) - (1.0 - m) ** 2 / (2.0 * sigma2)
    log -= log.max()
    post = np.exp(log)
    post /= post.sum()
    return floor + (1.0 - k * floor) * post


def _history_window(library) -> int:
    """How much history a prediction of ``library`` can use: its longest body.

    Passing only that much keeps a pass over a stream linear in its length.
    """
    if isinstance(library, FuzzyPSL):
        return max(1, library.max_length)  # the actual longest body
    return max([1] + [len(h.body) for h in library.hypotheses])


def _check_nu(nu) -> int:
    if isinstance(nu, bool) or not isinstance(nu, (int, np.integer)) or nu < 1:
        raise ValueError(f"nu must be a positive int (steps in the window), got {nu!r}")
    return int(nu)


def _stream(stream, what: str = "stream"):
    seq = stream if isinstance(stream, np.ndarray) else list(stream)
    if len(seq) == 0:
        raise ValueError(f"the {what} is empty")
    return seq


def bayesian_responsibilities(library, events, sigma2: float = 5.0, floor: float = 1e-3,
                              prior: Mapping[str, float] | None = None) -> np.ndarray:
    """Run the Bayesian update over a stream with a contextual :class:`~hpsl.psl.FuzzyPSL`.

    At each step the per-context predictions (one shared matching pass) are compared
    with the event that arrives. Returns ``λ`` of shape (T, K), columns in the order of
    ``library.contexts``; row 0 is the prior.
    """
    contexts = library.contexts
    if not contexts:
        raise ValueError("the library has no contexts; learn demonstrations first")
    ev = library._check_events(events, "stream")
    k = len(contexts)
    lam = np.full(k, 1.0 / k) if prior is None else library._lambda(prior)
    out = np.zeros((ev.shape[0], k))
    out[0] = lam
    window = _history_window(library)
    for t in range(1, ev.shape[0]):
        start = max(0, t - window)
        _, per = library.predict_with_contexts(ev[start:t], lam)
        matches = np.array([per[c].membership(ev[t]) for c in contexts])
        lam = bayes_responsibility(lam, matches, sigma2, floor)
        out[t] = lam
    return out


def _miss(library, history, event) -> float:
    """Δ of Paper V: 1 - Ê(e) for a fuzzy library, the 0/1 miss for a discrete one."""
    pred = library.predict(history)
    if hasattr(pred, "membership"):
        return 1.0 - pred.membership(event)
    return 0.0 if (pred is not None and pred == event) else 1.0


def _windowed_mean(x: np.ndarray, nu: int) -> np.ndarray:
    """Mean over the last ``nu`` rows (fewer at the start), along axis 0."""
    c = np.cumsum(np.vstack([np.zeros((1,) + x.shape[1:]), x]), axis=0)
    t = np.arange(1, x.shape[0] + 1)
    lo = np.maximum(0, t - nu)
    return (c[t] - c[lo]) / (t - lo)[:, None]


def psle_responsibilities(libraries: Mapping[str, object], stream, nu: int = 10) -> np.ndarray:
    """PSLE comparison: ``λ_β(t)`` = mean over the last ``nu`` steps of ``1 - Δ`` (Paper V).

    ``libraries`` maps each behavior to a library trained on that behavior alone
    (discrete or fuzzy). Returns shape (T, B) in the mapping's order; not normalised
    (:func:`recognition_error` normalises). Step 0 has no history and counts as a miss.
    """
    if not libraries:
        raise ValueError("psle_responsibilities needs at least one behavior library")
    nu = _check_nu(nu)
    seq = _stream(stream)
    T = len(seq)
    score = np.zeros((T, len(libraries)))
    for b, lib in enumerate(libraries.values()):
        window = _history_window(lib)
        for t in range(1, T):
            start = max(0, t - window)
            score[t, b] = 1.0 - _miss(lib, seq[start:t], seq[t])
    return _windowed_mean(score, nu)


def activation_profile(library, demonstrations: Sequence) -> dict[int, float]:
    """Share of steps at which each hypothesis explained the observed event.

    Uses ``library.explain(history, event)``, which returns the index of the hypothesis
    selected to explain ``event`` (among those whose head is right) or ``None``.
    """
    counts: dict[int, int] = {}
    steps = 0
    window = _history_window(library)
    for demo in demonstrations:
        seq = demo if isinstance(demo, np.ndarray) else list(demo)
        for t in range(1, len(seq)):
            start = max(0, t - window)
            h = library.explain(seq[start:t], seq[t])
            steps += 1
            if h is not None:
                counts[h] = counts.get(h, 0) + 1
    return {h: c / steps for h, c in counts.items()} if steps else {}


def pslh_responsibilities(library, training: Mapping[str, Sequence], stream,
                          nu: int = 10) -> np.ndarray:
    """PSLH comparison (Paper V): activation overlap between a window and each behavior.

    ``library`` is trained on all behaviors; ``training`` maps each behavior to its
    training demonstrations, over which its activation profile ``a^β`` is measured.
    ``λ_β(t) = Σ_h min(a^β_h, a^win_h) / Σ_h a^win_h`` over the last ``nu`` steps, then
    normalised over behaviors (uniform where nothing was explained). Shape (T, B).
    """
    if not training:
        raise ValueError("pslh_responsibilities needs at least one behavior")
    nu = _check_nu(nu)
    seq = _stream(stream)
    profiles = [activation_profile(library, demos) for demos in training.values()]
    T = len(seq)
    window = _history_window(library)
    explained: list[int | None] = [None]
    for t in range(1, T):
        start = max(0, t - window)
        explained.append(library.explain(seq[start:t], seq[t]))
    B = len(profiles)
    out = np.full((T, B), 1.0 / B)
    for t in range(T):
        win = [h for h in explained[max(0, t - nu + 1): t + 1] if h is not None]
        if not win:
            continue
        n = len(explained[max(0, t - nu + 1): t + 1])
        a_win: dict[int, float] = {}
        for h in win:
            a_win[h] = a_win.get(h, 0.0) + 1.0 / n
        total = sum(a_win.values())
        lam = np.array([sum(min(p.get(h, 0.0), a) for h, a in a_win.items()) / total
                        for p in profiles])
        if lam.sum() > 0:
            out[t] = lam / lam.sum()
    return out


def template(labels: Sequence[str], behaviors: Sequence[str]) -> np.ndarray:
    """One-hot ground-truth responsibilities ``λ'`` (T, B) from a label per step."""
    pos = {b: i for i, b in enumerate(behaviors)}
    out = np.zeros((len(labels), len(behaviors)))
    for t, lab in enumerate(labels):
        if lab not in pos:
            raise KeyError(f"label {lab!r} at step {t} is not one of the behaviors {list(behaviors)}")
        out[t, pos[lab]] = 1.0
    return out


def _normalise_rows(x: np.ndarray) -> np.ndarray:
    s = x.sum(axis=1, keepdims=True)
    uniform = np.full_like(x, 1.0 / x.shape[1])
    return np.where(s > 0, x / np.where(s > 0, s, 1.0), uniform)


def recognition_error(lam, truth) -> float:
    """Paper V's recognition error: mean over time and behaviors of ``|λ_β(t) - λ'_β(t)|``,
    both normalised over behaviors."""
    lam = np.asarray(lam, dtype=np.float64)
    truth = np.asarray(truth, dtype=np.float64)
    if lam.shape != truth.shape or lam.ndim != 2:
        raise ValueError(f"lam {lam.shape} and truth {truth.shape} must both be (T, B)")
    if lam.shape[0] == 0 or lam.shape[1] == 0:
        raise ValueError(f"need at least one step and one behavior, got shape {lam.shape}")
    for name, arr in (("lam", lam), ("truth", truth)):
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"{name} must be finite and >= 0")
    return float(np.mean(np.abs(_normalise_rows(lam) - _normalise_rows(truth))))
