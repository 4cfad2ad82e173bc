"""Responsibility and behavior recognition (SPEC section 4; Papers V and VII).

- :func:`bayes_responsibility`: one step of the Bayesian (MOSAIC-like) update.
- :func:`bayesian_responsibilities`: that update run over a stream with a :class:`FuzzyPSL`.
- :func:`psle_responsibilities`: PSLE comparison, one library per behavior.
- :func:`pslh_responsibilities`: PSLH comparison, one library for all behaviors.
- :func:`recognition_error`: mean absolute difference to a ground-truth template.
- :func:`switching_responsibilities`: an HMM forward filter over behaviors, fed by
  :func:`predictive_likelihoods` (each behavior's library's probability of the event
  that arrives, discrete) or :func:`fuzzy_likelihoods` (per-context memberships);
  :func:`switching_recognition` chains the discrete pair (issue 9).
- :func:`switch_lags`: how long after each true switch the argmax follows.

Learners are used through their public methods only (``predict``, ``explain``), so
discrete and fuzzy libraries both work where the method says so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from hpsl.psl.fuzzy import FuzzyPSL


def bayes_responsibility(prev, matches, sigma2: float = 5.0, floor: float = 1e-3,
                         floor_mode: str = "mix") -> np.ndarray:
    """One Bayesian responsibility update (Paper VII eq. 11, with the corrected sign).

    ``λ_t(C) ∝ λ_{t-1}(C) · exp(-(1 - Ê^C_t(e_t))² / (2σ²))``, computed in log space and
    normalised; then the floor keeps every context able to recover, in one of two ways:

    - ``floor_mode="mix"`` (the default, as before): ``λ ← floor + (1 - K·floor)·λ`` on
      every tick. The floor is added again at each step, so a losing context settles
      well above it (about 0.0105 for ``floor=1e-3``, ``σ² = 5`` and a full miss).
    - ``floor_mode="clamp"``: every share below ``floor`` is set to ``floor`` and the
      others are scaled down to fill the rest, so a losing context sits at ``floor``.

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
    floor_mode
        ``"mix"`` or ``"clamp"`` (see above).
    """
    if floor_mode not in ("mix", "clamp"):
        raise ValueError(f"floor_mode must be 'mix' or 'clamp', got {floor_mode!r}")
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
    if floor_mode == "mix":
        return floor + (1.0 - k * floor) * post
    return _clamp_floor(post, floor)


def _clamp_floor(post: np.ndarray, floor: float) -> np.ndarray:
    """Raise shares below ``floor`` to it and scale the others to fill the rest (sum 1)."""
    low = post < floor
    for _ in range(post.size):  # scaling the others down may push one more below
        if not low.any():
            return post
        rest = post[~low].sum()
        out = np.where(low, floor, post * ((1.0 - floor * low.sum()) / rest))
        more = out < floor - 1e-15
        if not (more & ~low).any():
            return out
        low |= more
    return out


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
                              prior: Mapping[str, float] | None = None,
                              floor_mode: str = "mix") -> np.ndarray:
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
        lam = bayes_responsibility(lam, matches, sigma2, floor, floor_mode)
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


# --------------------------------------------------------------------------- switching filter

def switching_responsibilities(likelihoods, stay: float = 0.99, prior=None) -> np.ndarray:
    """HMM forward filter over behaviors: a switching prior times each behavior's likelihood.

    ``λ_t(b) ∝ [stay·λ_{t-1}(b) + (1 - stay)/(B - 1)·(1 - λ_{t-1}(b))] · L_t(b)``: at each
    step the behavior stays with probability ``stay`` or switches to any other with
    equal probability, then the likelihood ``L_t(b)`` of the observed event under
    behavior ``b`` weighs it (Bayes). Unlike a floor, the switching prior puts a
    losing behavior's share at a level set by the evidence against it, so a switch
    costs a few events of evidence and holding costs nothing.

    Parameters
    ----------
    likelihoods
        ``(T, B)``, finite, ``>= 0``; row ``t`` is ``P_b(e_t | e_{<t})`` (any common
        scale per row). A row of zeros leaves the prediction step's λ.
    stay
        Probability of staying in the same behavior from one event to the next, in
        ``(0, 1]``. ``1 - 1/(mean segment length)`` is the maximum-likelihood value.
    prior
        ``λ`` before the first event, shape ``(B,)`` (default uniform).

    Returns
    -------
    ndarray
        ``(T, B)``, each row summing to 1 (the filtered posterior after event ``t``).
    """
    like = np.asarray(likelihoods, dtype=np.float64)
    if like.ndim != 2 or like.shape[0] == 0 or like.shape[1] == 0:
        raise ValueError(f"likelihoods must have shape (T, B) with T, B >= 1, got {like.shape}")
    if not (np.all(np.isfinite(like)) and np.all(like >= 0)):
        raise ValueError("likelihoods must be finite and >= 0")
    if isinstance(stay, bool) or not (isinstance(stay, (int, float)) and 0 < stay <= 1):
        raise ValueError(f"stay must be a probability in (0, 1], got {stay!r}")
    T, B = like.shape
    if prior is None:
        lam = np.full(B, 1.0 / B)
    else:
        lam = np.asarray(prior, dtype=np.float64)
        if lam.shape != (B,) or not np.all(np.isfinite(lam)) or np.any(lam < 0) or lam.sum() <= 0:
            raise ValueError(f"prior must be {B} finite shares >= 0, not all 0; got {prior!r}")
        lam = lam / lam.sum()
    move = 0.0 if B == 1 else (1.0 - stay) / (B - 1)
    out = np.empty((T, B))
    for t in range(T):
        pred = (stay - move) * lam + move  # stay·λ + move·(1 - λ), since Σλ = 1
        post = pred * like[t]
        total = post.sum()
        lam = post / total if total > 0 else pred
        # Renormalising in float keeps Σλ = 1; a share can underflow to 0 but the
        # switching term lifts it back on the next step, so no context is ever lost.
        out[t] = lam
    return out


def _window_of(model) -> int:
    longest = getattr(model, "longest", None)
    if callable(longest):
        return max(1, int(longest()))
    return _history_window(model)


def predictive_likelihoods(models: Mapping[str, object], stream, *, strength: float = 1.0,
                           alphabet: int = 64) -> np.ndarray:
    """Each behavior's predictive probability of every event of ``stream``, shape (T, B).

    ``models`` maps each behavior to a discrete library trained on that behavior alone
    with a ``probability(history, event, strength=, alphabet=)`` method
    (:class:`~hpsl.psl.DiscretePSL`, :class:`~hpsl.psl.ArbitratedPSL`). Row 0 is
    scored with an empty history.
    """
    if not models:
        raise ValueError("predictive_likelihoods needs at least one behavior model")
    seq = _stream(stream)
    for name, model in models.items():
        if not callable(getattr(model, "probability", None)):
            raise TypeError(f"the model of {name!r} ({type(model).__name__}) has no "
                            "probability(history, event) method")
    T = len(seq)
    out = np.empty((T, len(models)))
    for b, model in enumerate(models.values()):
        window = _window_of(model)
        for t in range(T):
            out[t, b] = model.probability(seq[max(0, t - window):t], seq[t],
                                          strength=strength, alphabet=alphabet)
    return out


def switching_recognition(models: Mapping[str, object], stream, stay: float = 0.9995, *,
                          strength: float = 50.0, alphabet: int = 64) -> np.ndarray:
    """Recognize behaviors in a discrete stream: :func:`predictive_likelihoods` filtered by
    :func:`switching_responsibilities`. Returns (T, B) in the mapping's order.

    The defaults (``stay`` 0.9995, ``strength`` 50) were chosen on seed 0 of the Paper V
    task with per-skill ``ArbitratedPSL(eager=2, max_length=2)`` models
    (``docs/recognition.md``); short bodies and strong smoothing keep a skill from
    winning on a rare long context it happens to share with the stream.
    """
    return switching_responsibilities(
        predictive_likelihoods(models, stream, strength=strength, alphabet=alphabet), stay)


def fuzzy_likelihoods(library, events, sigma2: float = 5.0) -> np.ndarray:
    """Per-context likelihoods of a contextual :class:`~hpsl.psl.FuzzyPSL`, shape (T, K).

    ``L_t(C) = exp(-(1 - Ê^C_t(e_t))² / (2σ²))``, the factor of Paper VII eq. 11, from
    one shared matching pass per step (``predict_with_contexts``); columns in the
    order of ``library.contexts``. Row 0 (no history) is all ones. Feed it to
    :func:`switching_responsibilities` in place of the floored update.
    """
    contexts = library.contexts
    if not contexts:
        raise ValueError("the library has no contexts; learn demonstrations first")
    if not sigma2 > 0:
        raise ValueError(f"sigma2 must be > 0, got {sigma2!r}")
    ev = library._check_events(events, "stream")
    out = np.ones((ev.shape[0], len(contexts)))
    window = _history_window(library)
    for t in range(1, ev.shape[0]):
        _, per = library.predict_with_contexts(ev[max(0, t - window):t])
        m = np.array([per[c].membership(ev[t]) for c in contexts])
        out[t] = np.exp(-(1.0 - m) ** 2 / (2.0 * sigma2))
    return out


def switch_lags(lam, truth) -> list[int]:
    """Steps from each true switch until the argmax of ``lam`` first names the new behavior.

    ``truth`` is the one-hot template (T, B). A switch never followed before the next
    one (or the end) counts the whole segment. Returns one lag per switch, in order.
    """
    lam = np.asarray(lam, dtype=np.float64)
    truth = np.asarray(truth, dtype=np.float64)
    if lam.shape != truth.shape or lam.ndim != 2 or lam.shape[0] == 0:
        raise ValueError(f"lam {lam.shape} and truth {truth.shape} must both be (T, B), T >= 1")
    label = truth.argmax(axis=1)
    guess = lam.argmax(axis=1)
    starts = np.flatnonzero(np.diff(label)) + 1
    ends = np.append(starts[1:], len(label))
    lags = []
    for a, b in zip(starts.tolist(), ends.tolist()):
        hit = np.flatnonzero(guess[a:b] == label[a])
        lags.append(int(hit[0]) if hit.size else b - a)
    return lags
