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
- :func:`segment_responsibilities` (:func:`segment_step` one tick at a time): the same
  filter with explicit segment durations (a hidden semi-Markov model).
- :func:`switch_lags`: how long after each true switch the argmax follows;
  :func:`evidence_lags`: how long the evidence since the switch takes to favour it.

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


#: Responsibilities whose top two lie within this are a tie: no behavior is named.
TIE = 1e-6


def switch_lags(lam, truth, hold: int = 1) -> list[int]:
    """Steps from each true switch until the argmax of ``lam`` names the new behavior.

    ``truth`` is the one-hot template (T, B). With ``hold=1`` (the default) the lag
    ends at the first step whose argmax is the new behavior; with ``hold=n`` at the
    first step from which it stays the new behavior for ``n`` steps (or to the end of
    the segment), so a brief flicker towards it does not count. A step whose top two
    responsibilities lie within ``TIE`` (1e-6, as :func:`hpsl.layers.dominant_context`)
    names no behavior: a tie (e.g. uniform ``λ``) is undecided, not the first column. A
    switch never followed before the next one (or the end) counts the whole segment.
    Returns one lag per switch, in order.
    """
    lam = np.asarray(lam, dtype=np.float64)
    truth = np.asarray(truth, dtype=np.float64)
    if lam.shape != truth.shape or lam.ndim != 2 or lam.shape[0] == 0:
        raise ValueError(f"lam {lam.shape} and truth {truth.shape} must both be (T, B), T >= 1")
    _check_hold(hold)
    label = truth.argmax(axis=1)
    guess = lam.argmax(axis=1)
    if lam.shape[1] > 1:
        top = np.sort(lam, axis=1)
        guess = np.where(top[:, -1] - top[:, -2] > TIE, guess, -1)  # a tie names no behavior
    return [_first_held(guess[a:b] == label[a], hold) for a, b in _switch_segments(label)]


def _check_hold(hold: object) -> None:
    if isinstance(hold, bool) or not isinstance(hold, (int, np.integer)) or hold < 1:
        raise ValueError(f"hold must be an int >= 1 (steps), got {hold!r}")


def _switch_segments(label: np.ndarray) -> list[tuple[int, int]]:
    """``(start, end)`` of every segment of ``label`` after the first (each begins at a switch)."""
    starts = np.flatnonzero(np.diff(label)) + 1
    return list(zip(starts.tolist(), np.append(starts[1:], len(label)).tolist()))


def _first_held(flags: np.ndarray, hold: int) -> int:
    """The first index from which ``flags`` stays true for ``hold`` steps (or to its end);
    ``len(flags)`` if there is none."""
    for k in np.flatnonzero(flags).tolist():
        if flags[k:k + hold].all():
            return int(k)
    return len(flags)


def evidence_lags(likelihoods, truth, hold: int = 1) -> list[int]:
    """Per true switch, how long the evidence takes to favour the new behavior.

    For a switch from ``a`` to ``b`` at step ``s``, ``c_k = Σ_{s..s+k} log L(b) - log L(a)``
    is the log-likelihood ratio of the events since the switch (what a filter that knew
    the switch time and the two candidates would weigh). The lag is the first ``k``
    from which ``c`` stays above 0 for ``hold`` steps (or to the end of the segment); the
    whole segment if never. A recognizer that holds the new behavior sooner than this
    does so on its prior, not on the evidence.
    """
    like = _check_likelihoods(likelihoods)
    truth = np.asarray(truth, dtype=np.float64)
    if like.shape != truth.shape:
        raise ValueError(f"likelihoods {like.shape} and truth {truth.shape} must both be (T, B)")
    _check_hold(hold)
    label = truth.argmax(axis=1)
    lags = []
    # a likelihood 0 on both sides is no evidence either way (log 0 - log 0: nan, taken as 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        logl = np.log(like)
        for a, b in _switch_segments(label):
            diff = logl[a:b, label[a]] - logl[a:b, label[a - 1]]
            diff = np.where(np.isnan(diff), 0.0, diff)
            lags.append(_first_held(np.cumsum(diff) > 0, hold))
    return lags


# --------------------------------------------------------------------------- durations, smoothing

def _check_likelihoods(likelihoods) -> np.ndarray:
    like = np.asarray(likelihoods, dtype=np.float64)
    if like.ndim != 2 or like.shape[0] == 0 or like.shape[1] == 0:
        raise ValueError(f"likelihoods must have shape (T, B) with T, B >= 1, got {like.shape}")
    if not (np.all(np.isfinite(like)) and np.all(like >= 0)):
        raise ValueError("likelihoods must be finite and >= 0")
    return like


def _check_prior(prior, b: int) -> np.ndarray:
    if prior is None:
        return np.full(b, 1.0 / b)
    lam = np.asarray(prior, dtype=np.float64)
    if lam.shape != (b,) or not np.all(np.isfinite(lam)) or np.any(lam < 0) or lam.sum() <= 0:
        raise ValueError(f"prior must be {b} finite shares >= 0, not all 0; got {prior!r}")
    return lam / lam.sum()


def duration_hazards(lengths: Sequence[Sequence[int]], spread: float = 0.1,
                     horizon: int | None = None, ceiling: float = 1.0) -> np.ndarray:
    """Per behavior, the chance that a segment ends after its ``d``-th event, from demonstration lengths.

    A log-normal is fitted to each behavior's lengths (its log-standard deviation at
    least ``spread``, so that a few similar demonstrations do not make the duration
    exact); ``h_b(d) = P(D = d) / P(D >= d)``. Row ``b`` is behavior ``b``, column
    ``d - 1`` the ``d``-th event of a segment. The last column is the hazard of any
    longer segment (:func:`segment_responsibilities` keeps such a segment in it).

    Parameters
    ----------
    lengths
        Per behavior, the lengths (events) of its demonstrations; each at least 1.
    spread
        Smallest log-standard deviation of a duration, > 0 (0.1: about ±10 %).
    horizon
        Longest duration modelled (default: the longest mean plus six standard
        deviations, at most twice the longest demonstration).
    ceiling
        Largest hazard, in (0, 1] (default 1: none). Past the lengths demonstrated a
        log-normal's hazard nears 1, so a behavior that goes on longer than every
        demonstration of it is forced out whatever the evidence; a ceiling ``h`` makes
        staying cost ``-log(1 - h)`` nats a step instead, which evidence can outweigh.
    """
    if not lengths or any(len(ls) == 0 for ls in lengths):
        raise ValueError("duration_hazards needs at least one length for every behavior")
    arr = [np.asarray(ls, dtype=np.float64) for ls in lengths]
    if any(not np.all(np.isfinite(a)) or np.any(a < 1) for a in arr):
        raise ValueError(f"lengths must be >= 1, got {[a.tolist() for a in arr]}")
    if isinstance(spread, bool) or not (isinstance(spread, (int, float)) and np.isfinite(spread) and spread > 0):
        raise ValueError(f"spread must be a finite number > 0, got {spread!r}")
    longest = int(max(a.max() for a in arr))
    if horizon is None:  # 6 standard deviations above the longest mean, at most twice the longest
        top = max(float(np.log(a).mean()) + 6.0 * max(float(np.log(a).std()), float(spread)) for a in arr)
        horizon = int(min(2 * longest, np.ceil(np.exp(top))))
    if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
        raise ValueError(f"horizon must be a positive int, got {horizon!r}")
    if isinstance(ceiling, bool) or not (isinstance(ceiling, (int, float)) and 0 < ceiling <= 1):
        raise ValueError(f"ceiling must be a number in (0, 1], got {ceiling!r}")
    d = np.arange(1, int(horizon) + 1, dtype=np.float64)
    out = np.empty((len(arr), d.size))
    for b, a in enumerate(arr):
        logs = np.log(a)
        mu, sd = float(logs.mean()), max(float(logs.std()), float(spread))
        logp = -((np.log(d) - mu) ** 2) / (2.0 * sd * sd) - np.log(d)
        p = np.exp(logp - logp.max())
        p /= p.sum()
        survive = np.cumsum(p[::-1])[::-1]  # P(D >= d)
        out[b] = np.clip(p / np.maximum(survive, 1e-300), 1e-12, ceiling)
    return out


def _check_hazards(hazards, b: int) -> np.ndarray:
    haz = np.asarray(hazards, dtype=np.float64)
    if haz.ndim != 2 or haz.shape[0] != b or haz.shape[1] == 0:
        raise ValueError(f"hazards must have shape ({b}, D) (one row per behavior), got {haz.shape}")
    if not (np.all(np.isfinite(haz)) and np.all((haz >= 0) & (haz <= 1))):
        raise ValueError("hazards must lie in [0, 1]")
    return haz


def _segment_transition(alpha: np.ndarray, haz: np.ndarray) -> np.ndarray:
    """One prediction step of the explicit-duration filter: ``alpha`` (…, B, D) at t → t + 1."""
    b = alpha.shape[-2]
    end = np.einsum("...d,...d->...", alpha, haz)  # mass whose segment ends now, per behavior
    new = np.empty_like(alpha)
    np.multiply(alpha[..., :-1], 1.0 - haz[..., :-1], out=new[..., 1:])
    new[..., -1] += alpha[..., -1] * (1.0 - haz[..., -1])  # the longest duration keeps its own
    new[..., 0] = (end.sum(axis=-1, keepdims=True) - end) / (b - 1) if b > 1 else end
    return new


def segment_responsibilities(likelihoods, hazards, prior=None) -> np.ndarray:
    """Explicit-duration switching filter (a hidden semi-Markov model's forward pass).

    The hidden state is the behavior and how many events its segment has lasted.
    From one event to the next a segment of behavior ``b`` that has lasted ``d``
    events ends with probability ``hazards[b, d - 1]`` (:func:`duration_hazards`),
    and the next segment is any other behavior, with equal probability; then the
    likelihood ``L_t(b)`` of the event weighs every state of ``b``. The stream is
    taken to start with a segment (duration 1 at row 0). Compared with a constant
    ``stay`` (:func:`switching_responsibilities`), a behavior is hard to leave early
    in its segment, easy to leave once it has lasted as long as its demonstrations.

    Returns
    -------
    ndarray
        ``(T, B)``: ``P(behavior at t | e_0..e_t)``, rows summing to 1.
    """
    like = _check_likelihoods(likelihoods)
    haz = _check_hazards(hazards, like.shape[1])
    return _segment_forward(like[None], haz[None], _check_prior(prior, like.shape[1]))[0]


def segment_step(alpha, likelihood, hazards, prior=None) -> tuple[np.ndarray, np.ndarray]:
    """One tick of :func:`segment_responsibilities`, for a filter that runs online.

    ``alpha`` is the filter's state after the previous event, shape ``(B, D)``
    (behavior, duration so far), or ``None`` before the first event: the stream then
    begins with a segment (duration 1) distributed as ``prior`` (default uniform).
    Returns ``(alpha, λ)`` after the event whose likelihoods are ``likelihood`` (B,);
    running it over a stream gives exactly :func:`segment_responsibilities`.
    """
    like = np.asarray(likelihood, dtype=np.float64)
    if like.ndim != 1 or like.size == 0 or not (np.all(np.isfinite(like)) and np.all(like >= 0)):
        raise ValueError(f"likelihood must be a non-empty vector of finite values >= 0, got {likelihood!r}")
    haz = _check_hazards(hazards, like.size)
    if alpha is None:
        state = np.zeros(haz.shape)
        state[:, 0] = _check_prior(prior, like.size)
    else:
        state = np.asarray(alpha, dtype=np.float64)
        if state.shape != haz.shape or not (np.all(np.isfinite(state)) and np.all(state >= 0)) or state.sum() <= 0:
            raise ValueError(f"alpha must be {haz.shape} finite values >= 0, not all 0")
        state = _segment_transition(state, haz)
    post = state * like[:, None]
    total = post.sum()
    state = post / total if total > 0 else state / state.sum()
    return state, state.sum(axis=1)


def _segment_forward(like: np.ndarray, haz: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """:func:`segment_responsibilities` for a batch: ``like`` (G, T, B), ``haz`` (G, B, D)."""
    G, T, B = like.shape
    alpha = np.zeros((G, B, haz.shape[2]))
    alpha[:, :, 0] = prior
    out = np.empty((G, T, B))
    for t in range(T):
        if t:
            alpha = _segment_transition(alpha, haz)
        post = alpha * like[:, t, :, None]
        total = post.sum(axis=(1, 2), keepdims=True)
        alpha = np.where(total > 0, post / np.where(total > 0, total, 1.0), alpha)
        out[:, t] = alpha.sum(axis=2)
    return out


def _check_lag(lag) -> int:
    if isinstance(lag, bool) or not isinstance(lag, (int, np.integer)) or lag < 0:
        raise ValueError(f"lag must be an int >= 0 (events of look-ahead), got {lag!r}")
    return int(lag)


def smoothed_responsibilities(likelihoods, lag: int, *, stay: float | None = None, hazards=None,
                              prior=None) -> np.ndarray:
    """Fixed-lag smoothing: row ``t`` is ``P(behavior at t | e_0..e_{t+lag})``.

    The same model as :func:`switching_responsibilities` (give ``stay``) or
    :func:`segment_responsibilities` (give ``hazards``), with ``lag`` events of
    look-ahead: the estimate for event ``t`` is available only once event
    ``t + lag`` has arrived, so it is not an online figure. ``lag=0`` is the filter.

    With ``hazards`` the smoother reads the behavior at ``t`` off the filter's state
    at ``t + lag`` (see ``_segment_smoothed``): exact as long as no two switches lie
    within ``lag`` events, so a ``lag`` within which a segment ends with probability
    above 1 % is refused (ValueError).
    """
    lag = _check_lag(lag)
    like = _check_likelihoods(likelihoods)
    T, B = like.shape
    if (stay is None) == (hazards is None):
        raise ValueError("give exactly one of stay (constant switching prior) or hazards (durations)")
    if stay is not None:
        alpha = switching_responsibilities(like, stay, prior)
        if lag == 0:
            return alpha
        move = 0.0 if B == 1 else (1.0 - stay) / (B - 1)
        trans = np.full((B, B), move)
        np.fill_diagonal(trans, stay)
        # beta[t] carries the evidence of e_{t+1..t+lag}; all starting points at once
        beta = np.ones((T, B))
        for j in range(lag, 0, -1):
            u = np.arange(T) + j
            ok = u < T
            beta[ok] = (like[u[ok]] * beta[ok]) @ trans.T
            beta[ok] /= beta[ok].sum(axis=1, keepdims=True)
        post = alpha * beta
        return post / post.sum(axis=1, keepdims=True)
    haz = _check_hazards(hazards, B)
    if lag == 0:
        return segment_responsibilities(like, haz, prior)
    short = 1.0 - np.prod(1.0 - haz[:, :min(lag, haz.shape[1])], axis=1)  # P(segment <= lag events)
    if short.max() > 0.01:
        raise ValueError(f"lag {lag} is too long for these durations: a segment ends within {lag} events "
                         f"with probability up to {short.max():.3g} (the smoother assumes at most one switch "
                         "within the lag); use a shorter lag or the constant switching prior (stay=)")
    return _segment_smoothed(like, haz, _check_prior(prior, B), lag)


def _segment_smoothed(like: np.ndarray, haz: np.ndarray, prior: np.ndarray, lag: int) -> np.ndarray:
    """Fixed-lag smoothing of the explicit-duration filter, from the filter itself.

    At ``u = t + lag`` the state (behavior ``b``, duration ``d``) tells the behavior at
    ``t``: a segment that has lasted ``d > lag`` events covers ``t``; one that started
    after ``t`` followed a segment that ended at ``u - d``, whose behavior is
    distributed as the filter's end mass at that step (any behavior but ``b``). This
    is exact when no segment shorter than ``lag`` lies in between (two switches within
    ``lag`` events), which the duration model makes improbable; otherwise the earlier
    of the two switches is ignored. Cost: one filter pass plus ``O(T·B·lag)``.
    """
    T, B = like.shape
    D = haz.shape[1]
    alpha = np.zeros((B, D))
    alpha[:, 0] = prior
    ends = np.zeros((T, B))  # ends[u]: mass whose segment ends after event u (normalised)
    out = np.empty((T, B))

    def behavior_at(alpha_u: np.ndarray, u: int, back: int) -> np.ndarray:
        """P(behavior at u - back | e_0..e_u) from the filter's state at u."""
        k = min(back, D - 1, u)
        lam = alpha_u[:, k:].sum(axis=1)  # durations > back: the same segment (the capped last bin too)
        if k and B > 1:
            # a segment of b' that has lasted d <= k events began after the target; the one before
            # it ended after event u - d, its behavior distributed as that step's end mass (not b')
            m = alpha_u[:, :k].T                  # (k, B): d = 1..k
            prev = ends[u - 1::-1][:k] if u - 1 >= 0 else np.zeros((0, B))  # ends[u - d], d = 1..k
            excl = prev.sum(axis=1, keepdims=True) - prev
            share = np.divide(m, excl, out=np.zeros_like(m), where=excl > 0)
            lam = lam + (prev * (share.sum(axis=1, keepdims=True) - share)).sum(axis=0)
        return lam / lam.sum() if lam.sum() > 0 else np.full(B, 1.0 / B)

    for u in range(T):
        if u:
            ends[u - 1] = np.einsum("bd,bd->b", alpha, haz)
            alpha = _segment_transition(alpha, haz)
        post = alpha * like[u][:, None]
        total = post.sum()
        alpha = post / total if total > 0 else alpha
        if u >= lag:
            out[u - lag] = behavior_at(alpha, u, lag)
    for t in range(max(0, T - lag), T):  # the last events: as much look-ahead as there is
        out[t] = behavior_at(alpha, T - 1, T - 1 - t)
    return out


def _segment_smoothed_exact(like: np.ndarray, haz: np.ndarray, prior: np.ndarray, lag: int) -> np.ndarray:
    """The same smoothing by a backward pass over every state (O(T·lag·B·D)); for the tests."""
    T, B = like.shape
    D = haz.shape[1]
    alphas = np.empty((T, B, D))
    alpha = np.zeros((B, D))
    alpha[:, 0] = prior
    for t in range(T):
        if t:
            alpha = _segment_transition(alpha, haz)
        post = alpha * like[t][:, None]
        alpha = post / post.sum()
        alphas[t] = alpha
    out = np.empty((T, B))
    for t in range(T):
        beta = np.ones((B, D))
        for u in range(min(T - 1, t + lag), t, -1):
            w = like[u][:, None] * beta
            nxt = np.empty_like(w)
            nxt[:, :-1] = w[:, 1:]
            nxt[:, -1] = w[:, -1]
            start = w[:, 0]
            other = (start.sum() - start) / (B - 1) if B > 1 else start
            beta = (1.0 - haz) * nxt + haz * other[:, None]
            beta /= beta.sum()
        p = (alphas[t] * beta).sum(axis=1)
        out[t] = p / p.sum()
    return out


# --------------------------------------------------------------------------- the recognizer

def _settings_grid(grid: Mapping[str, Sequence] | None, defaults: dict) -> list[dict]:
    keys = ("order", "strength", "temper", "spread", "stay")
    grid = dict(grid or {})
    unknown = set(grid) - set(keys)
    if unknown:
        raise ValueError(f"unknown settings in grid: {sorted(unknown)}; choose from {keys}")
    axes = []
    for k in keys:
        vals = list(grid.get(k, [defaults[k]]))
        if not vals:
            raise ValueError(f"grid[{k!r}] is empty")
        axes.append(vals)
    out = [{}]
    for k, vals in zip(keys, axes):
        out = [{**o, k: v} for o in out for v in vals]
    return out


class SwitchingRecognizer:
    """Behavior recognition from each behavior's PSL predictive likelihood, in a switching filter.

    One :class:`~hpsl.psl.ArbitratedPSL` per behavior (bodies of up to ``order``
    events, all stored), trained on that behavior's demonstrations alone, gives
    ``L_t(b) = P_b(e_t | e_<t)`` (:func:`predictive_likelihoods`, smoothed with
    ``strength``), raised to the power ``temper`` (consecutive events are far from
    independent: a power below 1 counts each as less than one observation). Then:

    - ``durations=True`` (default): the explicit-duration filter
      (:func:`segment_responsibilities`) with log-normal segment lengths fitted to the
      demonstrations (:func:`duration_hazards`, log-sd at least ``spread``);
    - ``durations=False``: the constant switching prior ``stay``
      (:func:`switching_responsibilities`).

    :meth:`fit` with ``grid=`` chooses the settings by leave-one-out over the
    training demonstrations alone: fold ``k`` trains on every demonstration but the
    ``k``-th of each behavior and recognizes those held out, played one after the
    other in the order of ``training`` (a stream whose switches are known). The
    settings with the lowest mean :func:`recognition_error` win; ``cv`` keeps every
    candidate's score.

    Parameters
    ----------
    order
        Longest body (events) of each behavior's library (>= 1).
    strength
        Smoothing strength of the predictive probability (> 0).
    temper
        Exponent of the likelihoods, in (0, 1].
    durations
        Explicit durations (True) or a constant ``stay`` (False).
    spread
        Smallest log-standard deviation of a segment length (durations only).
    stay
        Probability of staying in a behavior from one event to the next (``durations=False``).
    """

    def __init__(self, *, order: int = 2, strength: float = 50.0, temper: float = 1.0,
                 durations: bool = True, spread: float = 0.1, stay: float = 0.9995):
        self.settings = self._checked(dict(order=order, strength=strength, temper=temper,
                                           spread=spread, stay=stay))
        if not isinstance(durations, bool):
            raise ValueError(f"durations must be True or False, got {durations!r}")
        self.durations = durations
        self.behaviors: tuple[str, ...] = ()
        self.models: dict[str, object] = {}
        self.hazards: np.ndarray | None = None
        self.alphabet = 1
        self.cv: list[tuple[dict, float]] = []

    @staticmethod
    def _checked(s: dict) -> dict:
        o = s["order"]
        if isinstance(o, bool) or not isinstance(o, (int, np.integer)) or o < 1:
            raise ValueError(f"order must be an int >= 1, got {o!r}")
        for name, low_open, high in (("strength", True, None), ("temper", True, 1.0), ("spread", True, None)):
            v = s[name]
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not np.isfinite(v) \
                    or v <= 0 or (high is not None and v > high):
                raise ValueError(f"{name} must be a number > 0{'' if high is None else f' and <= {high}'}, "
                                 f"got {v!r}")
        st = s["stay"]
        if isinstance(st, bool) or not isinstance(st, (int, float, np.floating)) or not 0 < st <= 1:
            raise ValueError(f"stay must be a probability in (0, 1], got {st!r}")
        return {**s, "order": int(o)}

    def __repr__(self) -> str:
        kind = "durations" if self.durations else "stay"
        return f"SwitchingRecognizer({kind}, {self.settings}, behaviors={list(self.behaviors)})"

    # ----------------------------------------------------------------- training
    @staticmethod
    def _training(training: Mapping[str, Sequence]) -> dict[str, list[list]]:
        if not isinstance(training, Mapping) or len(training) < 2:
            raise ValueError("training must map at least two behaviors to their demonstrations")
        out = {}
        for name, demos in training.items():
            runs = [list(d) for d in demos]
            if not runs or any(len(r) == 0 for r in runs):
                raise ValueError(f"behavior {name!r} needs at least one non-empty demonstration")
            out[name] = runs
        return out

    def _build(self, training: dict[str, list[list]], settings: dict) -> dict:
        from hpsl.psl.arbitrated import ArbitratedPSL

        models = {}
        for name, runs in training.items():
            models[name] = ArbitratedPSL(eager=settings["order"], max_length=settings["order"])
            models[name].learn_many(runs)
        symbols = {e for runs in training.values() for r in runs for e in r}
        lengths = [[len(r) for r in runs] for runs in training.values()]
        freq = {}
        for name, runs in training.items():
            counts: dict = {}
            for r in runs:
                for e in r:
                    counts[e] = counts.get(e, 0) + 1
            freq[name] = (counts, sum(counts.values()))
        return {"models": models, "alphabet": len(symbols) + 1, "lengths": lengths, "freq": freq,
                "order": settings["order"]}

    @staticmethod
    def _like(built: dict, stream, strength: float) -> np.ndarray:
        """``P_b(e_t | e_<t)``: the library's bodies over the behavior's own event frequencies
        (``(n_b(e) + strength/alphabet) / (N_b + strength)``, the body of no event)."""
        seq = _stream(stream)
        a = built["alphabet"]
        window = built["order"]
        out = np.empty((len(seq), len(built["models"])))
        for b, (name, model) in enumerate(built["models"].items()):
            counts, total = built["freq"][name]
            for t in range(len(seq)):
                e = seq[t]
                base = (counts.get(e, 0) + strength / a) / (total + strength)
                out[t, b] = model.probability(seq[max(0, t - window):t], e, strength=strength, alphabet=a,
                                              base=base)
        return out

    def fit(self, training: Mapping[str, Sequence], *, grid: Mapping[str, Sequence] | None = None
            ) -> "SwitchingRecognizer":
        """Train one library per behavior; with ``grid``, choose the settings first (see the class).

        ``grid`` maps setting names (``order``, ``strength``, ``temper``, ``spread``,
        ``stay``) to candidate values; settings not named keep their current value.
        Leave-one-out needs at least two demonstrations of every behavior.
        """
        runs = self._training(training)
        if grid is not None:
            self.settings, self.cv = self._select(runs, grid)
        built = self._build(runs, self.settings)
        self.behaviors = tuple(runs)
        self._built = built
        self.models = built["models"]
        self.alphabet = built["alphabet"]
        self.hazards = duration_hazards(built["lengths"], self.settings["spread"])
        return self

    def _select(self, runs: dict[str, list[list]], grid) -> tuple[dict, list[tuple[dict, float]]]:
        candidates = [self._checked(c) for c in _settings_grid(grid, self.settings)]
        n = min(len(r) for r in runs.values())
        if n < 2:
            raise ValueError("choosing settings by leave-one-out needs at least two demonstrations per behavior")
        scores = np.zeros(len(candidates))
        for k in range(n):
            train = {b: [r for i, r in enumerate(rs) if i != k] for b, rs in runs.items()}
            stream = [e for rs in runs.values() for e in rs[k]]
            truth = np.zeros((len(stream), len(runs)))
            t0 = 0
            for b, rs in enumerate(runs.values()):
                truth[t0:t0 + len(rs[k]), b] = 1.0
                t0 += len(rs[k])
            built_by_order: dict[int, dict] = {}
            like_cache: dict[tuple, np.ndarray] = {}
            likes = []
            for c in candidates:
                built = built_by_order.get(c["order"])
                if built is None:
                    built = built_by_order[c["order"]] = self._build(train, c)
                key = (c["order"], c["strength"])
                if key not in like_cache:
                    like_cache[key] = self._like(built, stream, c["strength"])
                likes.append(like_cache[key] ** c["temper"])
            if self.durations:  # one batched pass over every candidate
                lengths = next(iter(built_by_order.values()))["lengths"]
                spreads = sorted({c["spread"] for c in candidates})
                horizon = max(duration_hazards(lengths, sp).shape[1] for sp in spreads)
                haz = {sp: duration_hazards(lengths, sp, horizon) for sp in spreads}
                lams = _segment_forward(np.stack(likes), np.stack([haz[c["spread"]] for c in candidates]),
                                        np.full(len(runs), 1.0 / len(runs)))
            else:
                lams = [switching_responsibilities(like, c["stay"]) for like, c in zip(likes, candidates)]
            for i, lam in enumerate(lams):
                scores[i] += recognition_error(lam, truth) / n
        order = np.argsort(scores, kind="stable")
        return candidates[int(order[0])], [(candidates[i], float(scores[i])) for i in order]

    # ----------------------------------------------------------------- recognition
    def _ready(self) -> None:
        if not self.models:
            raise ValueError("the recognizer is not trained; call fit(training) first")

    def likelihoods(self, stream) -> np.ndarray:
        """``L_t(b)`` of every event of ``stream``, tempered, shape (T, B) in behavior order."""
        self._ready()
        return self._like(self._built, stream, self.settings["strength"]) ** self.settings["temper"]

    def responsibilities(self, stream, lag: int = 0) -> np.ndarray:
        """``λ`` (T, B) over ``stream``: online (``lag=0``) or fixed-lag smoothed
        (:func:`smoothed_responsibilities`; row ``t`` then waits for event ``t + lag``)."""
        lag = _check_lag(lag)
        like = self.likelihoods(stream)
        if self.durations:
            if lag == 0:
                return segment_responsibilities(like, self.hazards)
            return smoothed_responsibilities(like, lag, hazards=self.hazards)
        if lag == 0:
            return switching_responsibilities(like, self.settings["stay"])
        return smoothed_responsibilities(like, lag, stay=self.settings["stay"])
