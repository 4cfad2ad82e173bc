"""Fuzzy Predictive Sequence Learning with contexts (SPEC section 3; Papers VI and VII).

The library is a forest: a new hypothesis either is a root ``(e_t) => e_{t+1}`` or
extends an existing one by one *older* condition, so its match is
``alpha(child) = min(alpha(parent), E_child(e_{t-|child|+1}))``. Hypotheses are stored
level by level (level = body length); matching walks down the levels with numpy,
evaluating only the children of parents that matched. Per-context confidences are
two columns (numerator, denominator) per context of one array.

The root level is what costs: nearly every hypothesis of a noisy robot library is a
root. Under ``min``/``product`` a grid index gives the candidate roots; under
``mean``/``rms`` with a match floor each root keeps a lower bound of its distance from
the events seen (triangle inequality: the distance at its last evaluation, less how far
the events moved since), so consecutive events skip most roots. With numba (the
``fast`` extra) one compiled pass replaces both: a lower bound of every root's
distance from one byte per coordinate, then the exact float64 reduction of the few
roots it leaves (``_kernels.root_scan``). All are exact: a root left out cannot match;
``_reference_match`` is the plain scan the tests compare against.
"""

from __future__ import annotations

import itertools
import math
import numbers
import os
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import attrs
import numpy as np

from hpsl.psl import _kernels
from hpsl.psl._io import MALFORMED, load_arrays, load_cap, save_arrays
from hpsl.psl.trace import LearningTrace

CONJUNCTIONS = ("min", "product", "mean", "rms")
#: The narrowest cone width accepted: events are divided by ``eps``, and a width near
#: the smallest floats (1e-320) overflows that to infinity, so the library never predicts.
MIN_EPS = 1e-12
SELECTIONS = ("longest", "best-match")
STRATEGIES = ("paper7", "paper6", "contexts")

_FILE_KIND = "FuzzyPSL"
_FILE_VERSION = 1

# Memberships at or below this count as no match, so that a condition exactly on the
# edge of its cone (or of the match floor) does not match by a rounding error; values
# this close are also ties (in the match set and in center-of-max).
_TOL = 1e-12
# Pruning leaves a condition out only when its distance exceeds the match radius by this
# much (in units of eps, summed over dimensions): far above any rounding error, far below
# any distance that matters.
_MARGIN = 1e-7
# A scan over at least this many conditions runs dimension by dimension (mean, rms).
_ROWWISE_FROM = 2048
# A root level this large is scanned by the compiled kernel where numba is there.
_COMPILED_FROM = 1024
# The root bounds of the numpy path are re-based when the events have moved this far in
# all (bounds the rounding error of the running sum).
_REBASE_AT = 64.0


class _Rows:
    """A growable 2-D (or 1-D) numpy array with amortised O(1) appends."""

    __slots__ = ("data", "n")

    def __init__(self, width: int | None, dtype=np.float64, capacity: int = 64):
        shape = (capacity,) if width is None else (capacity, width)
        self.data = np.zeros(shape, dtype=dtype)
        self.n = 0

    def append(self, row) -> int:
        if self.n == self.data.shape[0]:
            grown = np.zeros((2 * self.n,) + self.data.shape[1:], dtype=self.data.dtype)
            grown[: self.n] = self.data[: self.n]
            self.data = grown
        self.data[self.n] = row
        self.n += 1
        return self.n - 1

    def view(self) -> np.ndarray:
        return self.data[: self.n]


class _Cols:
    """A growable (D, n) array, one column per row appended: reductions over the
    dimensions then run across contiguous rows of D, which is what numpy does fastest."""

    __slots__ = ("data", "n")

    def __init__(self, dim: int, capacity: int = 64, dtype=np.float64):
        self.data = np.zeros((dim, capacity), dtype=dtype)
        self.n = 0

    def append(self, col) -> int:
        if self.n == self.data.shape[1]:
            grown = np.zeros((self.data.shape[0], 2 * self.n), dtype=self.data.dtype)
            grown[:, : self.n] = self.data[:, : self.n]
            self.data = grown
        self.data[:, self.n] = col
        self.n += 1
        return self.n - 1

    def view(self) -> np.ndarray:
        return self.data[:, : self.n]


def _in_order(op: np.ufunc, d: np.ndarray) -> np.ndarray:
    """``op`` folded over the rows of ``d`` (D, n) one after the other, for every column:
    the order the compiled kernel adds in and the reference scan's. (numpy's own
    reduction over axis 0 picks its order by the array's shape: for a few columns it
    adds eight partial sums, which rounds differently.)"""
    out = d[0].copy()
    for row in d[1:]:
        op(out, row, out=out)
    return out


def _cells(x: np.ndarray) -> np.ndarray:
    """Grid cells (unit cells of scaled coordinates) as int64; coordinates beyond 2**60
    are clipped first (clipping keeps neighbouring cells neighbours; a cast of a larger
    float to int64 is undefined)."""
    return np.floor(np.clip(x, -2.0 ** 60, 2.0 ** 60)).astype(np.int64)


class _Level:
    """All hypotheses of one body length, with contiguous arrays for vectorised matching.

    The root level also keeps, for ``mean``/``rms``, a distance bound per condition (see
    :meth:`prune`).

    A large level also keeps a grid index over a few well-spread dimensions of its
    (scaled) condition centers: under the ``min`` or ``product`` conjunction a condition
    can only match an event within distance ``1 - match_floor`` in *every* dimension, so
    only the grid cells around the event need evaluating. The index is rebuilt (and its
    dimensions re-chosen) each time the level doubles, so inserts stay amortised O(1).
    """

    __slots__ = ("ids", "cond", "rows", "parent_pos", "indexed", "grid", "key_dims", "rebuild_at",
                 "lower", "anchor", "drift", "metric", "scratch", "out_idx", "out_s",
                 "quant", "qorder")

    INDEX_FROM = 512      # rows before a level is indexed
    KEY_DIMS = 3          # dimensions in the grid key

    def __init__(self, dim: int, indexed: bool = False):
        self.ids = _Rows(None, np.int64)          # hypothesis index
        self.cond = _Cols(dim)                    # scaled centers of the level's own (oldest) conditions
        self.rows = _Rows(dim)                    # the same, row-major (the compiled kernel reads these)
        self.parent_pos = _Rows(None, np.int64)   # position of the parent in the level above
        # the grid: None (not wanted), False (wanted, built when the numpy path first
        # needs it), True (built and kept up to date; ``grid`` None if no dimension prunes)
        self.indexed: bool | None = False if indexed else None
        self.grid: dict[tuple, list[int]] | None = None
        self.key_dims: np.ndarray | None = None
        self.rebuild_at = self.INDEX_FROM
        # distance bounds (mean/rms roots, the numpy path): lower[p] - drift <= distance of
        # condition p from the event last matched (``anchor``)
        self.lower = _Rows(None)
        self.anchor: np.ndarray | None = None
        self.drift = 0.0
        self.metric: str | None = None   # the conjunction whose metric the bounds are in
        self.scratch = np.zeros(0)   # all zeros between calls (see children)
        self.out_idx = np.zeros(0, np.int64)   # the compiled kernel's output buffers
        self.out_s = np.zeros(0)
        self.quant: _Cols | None = None   # the compiled kernel's quantized centers (_kernels.quantize)
        self.qorder: np.ndarray | None = None   # ... their dimensions, in the order the kernel takes them

    def appended(self, pos: int) -> None:
        """Keep the grid up to date after row ``pos`` was appended (the root bounds and
        the quantized centers catch up when next used)."""
        if self.indexed:
            if self.grid is not None:
                key = tuple(_cells(self.cond.data[self.key_dims, pos]).tolist())
                self.grid.setdefault(key, []).append(pos)
            if self.ids.n >= self.rebuild_at:
                self._rebuild()

    def _rebuild(self) -> None:
        cond = self.cond.view().T
        spread = cond.std(axis=0)
        dims: list[int] = []
        corr = np.corrcoef(cond, rowvar=False) if cond.shape[1] > 1 else np.ones((1, 1))
        corr = np.nan_to_num(np.abs(np.atleast_2d(corr)))
        score = spread.copy()
        for _ in range(min(self.KEY_DIMS, cond.shape[1])):
            j = int(np.argmax(score))
            if score[j] <= 0.5:  # a dimension narrower than a cone prunes nothing
                break
            dims.append(j)
            score = score * (1.0 - corr[j])  # prefer dimensions unlike the chosen ones
            score[dims] = -1.0
        self.rebuild_at = 2 * self.ids.n
        self.indexed = True
        if not dims:
            self.grid, self.key_dims = None, None
            return
        self.key_dims = np.array(dims)
        keys = _cells(cond[:, self.key_dims])
        grid: dict[tuple, list[int]] = {}
        for pos, key in enumerate(map(tuple, keys.tolist())):
            grid.setdefault(key, []).append(pos)
        self.grid = grid

    def prune(self, psl: "FuzzyPSL", e_s: np.ndarray, bound: float) -> tuple[np.ndarray | None, np.ndarray]:
        """The reductions of the conditions that can be within ``bound`` of ``e_s`` (mean/rms),
        and their positions (``None``: every condition, in order).

        Every condition keeps a lower bound of its distance from the last event matched,
        and the distance the events moved since is added up in ``drift``: by the triangle
        inequality a condition whose bound, less the drift, is still ``>= bound`` cannot
        match. The conditions evaluated get their exact distance as the new bound.
        """
        n = self.ids.n
        if self.lower.n < n:  # conditions added since: unknown, evaluated now
            self.lower.data = np.resize(self.lower.data, max(n, self.lower.data.shape[0]))
            self.lower.data[self.lower.n:n] = -np.inf
            self.lower.n = n
        if self.metric != psl.conjunction:  # bounds in another metric (or none yet): forget them
            self.lower.view()[:] = -np.inf
            self.anchor, self.drift, self.metric = None, 0.0, psl.conjunction
        if self.anchor is not None:
            # a hair more than moved: the running sum then never undercounts by rounding
            self.drift += psl._event_distance(e_s, self.anchor) * (1.0 + 1e-12) + 1e-12
        cols = self.cond.view()
        lower = self.lower.view()
        cand = None
        if self.anchor is not None:
            cand = np.flatnonzero(lower < bound + self.drift)
            if cand.size > n // 2:
                cand = None
        s = psl._scan(cols, e_s, cand)
        dist = psl._metric(s)
        if cand is None:
            np.add(dist, self.drift, out=lower)
        else:
            lower[cand] = dist + self.drift
        self.anchor = e_s.copy()
        if self.drift > _REBASE_AT:
            lower -= self.drift
            self.drift = 0.0
        return cand, s

    def compiled_scan(self, psl: "FuzzyPSL", e_s: np.ndarray, limit: float) -> tuple[np.ndarray, np.ndarray]:
        """The compiled kernel's root scan (``_kernels.root_scan``): the positions
        (ascending) of the conditions whose quantized bound is below ``limit`` and their
        exact reductions (``FuzzyPSL._reduce``)."""
        n = self.ids.n
        mode = _kernels.MODES[psl.conjunction]
        if self.quant is None:
            # first use: the most spread dimensions first (they rule most roots out soonest)
            self.qorder = np.argsort(-self.cond.view().std(axis=1), kind="stable")
            self.quant = _Cols(e_s.size, 0, np.uint8)
        if self.quant.data.shape[1] < n:  # room for the conditions added (the kernel quantizes them)
            grown = np.zeros((e_s.size, self.cond.data.shape[1]), np.uint8)
            grown[:, : self.quant.n] = self.quant.view()
            self.quant.data = grown
        if self.out_s.size < n:
            cap = self.rows.data.shape[0]
            self.out_idx, self.out_s = np.empty(cap, np.int64), np.empty(cap)
        dim = e_s.size
        # dimensions bounded for every root before only the roots still in reach go on:
        # enough that a root a whole cone off in each is past the radius (one for a max)
        if mode >= 2:
            first = min(dim, 2)
        else:
            first = min(dim, int(limit // (_kernels.UNITS if mode == 0 else _kernels.UNITS ** 2)) + 3)
        k = _kernels.root_scan()(self.quant.data, self.quant.n, n, self.qorder, self.cond.data, self.rows.data,
                                 e_s, first, mode, limit, self.out_idx, self.out_s)
        self.quant.n = n
        return self.out_idx[:k].copy(), self.out_s[:k].copy()

    def children(self, parent: "_Level", pos: np.ndarray, val: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (ascending) of this level's rows whose parent (in level ``parent``) is
        one of ``pos``, and the parents' α (``val``) for each."""
        if parent.scratch.size < parent.ids.n:
            parent.scratch = np.zeros(parent.ids.data.shape[0])
        scratch = parent.scratch
        scratch[pos] = val
        pa = scratch[self.parent_pos.view()]
        scratch[pos] = 0.0
        cand = np.flatnonzero(pa)
        return cand, pa[cand]

    def candidates(self, e_s: np.ndarray, reach: float) -> np.ndarray | None:
        """Rows that can lie within ``reach`` of ``e_s`` in every key dimension (None: no index)."""
        if self.indexed is False and self.ids.n >= self.INDEX_FROM:
            self._rebuild()
        if self.grid is None:
            return None
        # a margin far above rounding: a larger candidate set is always safe
        lo = _cells(e_s[self.key_dims] - reach - 1e-9).tolist()
        hi = _cells(e_s[self.key_dims] + reach + 1e-9).tolist()
        get = self.grid.get
        found = [rows for key in itertools.product(*(range(a, b + 1) for a, b in zip(lo, hi)))
                 if (rows := get(key)) is not None]
        if not found:
            return np.zeros(0, np.int64)
        return np.fromiter(itertools.chain.from_iterable(found), dtype=np.int64)


@attrs.frozen(eq=False)
class FuzzyHypothesis:
    """One hypothesis of a :class:`FuzzyPSL` library (a read-only view)."""

    index: int
    body: np.ndarray = attrs.field(repr=False)
    """Condition centers, shape ``(|h|, D)``, oldest first."""
    head: np.ndarray = attrs.field(repr=False)
    """Head center, shape ``(D,)``."""
    parent: int | None
    """Index of the hypothesis this one extends, or ``None`` for a root."""
    _library: "FuzzyPSL" = attrs.field(repr=False, alias="library")

    @property
    def length(self) -> int:
        return self.body.shape[0]

    def confidence(self, context: str) -> float:
        """``C(h)`` within ``context`` (SPEC section 3); 0 where never matched there."""
        k = self._library._context_index(context)
        return float(self._library._confidence_matrix(np.array([self.index]))[0, k])


@attrs.frozen(eq=False)
class FuzzyPrediction:
    """A prediction of the next event: the aggregated fuzzy set and its defuzzified center."""

    event: np.ndarray | None
    """Defuzzified predicted event ``(D,)``, or ``None`` when nothing matched."""
    trust: float
    """``exp(sum M(h) log2 M(h))`` over weighted hypotheses; 0 when there is no prediction."""
    hypothesis: int | None
    """Index of the top-weighted hypothesis, or ``None``."""
    weights: np.ndarray = attrs.field(repr=False)
    """Weights ``M(h)`` of the hypotheses that take part (aligned with ``hypotheses``)."""
    hypotheses: np.ndarray = attrs.field(repr=False)
    """Indices of the hypotheses that take part."""
    _heads_scaled: np.ndarray = attrs.field(repr=False, alias="heads_scaled")
    _library: "FuzzyPSL" = attrs.field(repr=False, alias="library")

    def membership(self, event) -> float:
        """The aggregated prediction set evaluated at ``event``: ``max_h M(h) E_h(event)``."""
        if self.weights.size == 0:
            e = np.asarray(event, dtype=np.float64)
            if e.ndim != 1 or not np.all(np.isfinite(e)):
                raise ValueError(f"event must be a finite 1-D vector, got {event!r}")
            return 0.0
        e = self._library._check_event(event, "event")
        m = self._library._membership(self._heads_scaled, e * self._library._inv_eps)
        return float(np.max(self.weights * m))


def _no_prediction(library: "FuzzyPSL") -> FuzzyPrediction:
    return FuzzyPrediction(None, 0.0, None, np.zeros(0), np.zeros(0, np.int64),
                           np.zeros((0, library.dim or 0)), library)


class FuzzyPSL:
    """Fuzzy PSL learner with named contexts.

    Parameters
    ----------
    eps
        Cone widths: a scalar (same for every dimension) or one positive width per
        dimension. The membership of a value falls to 0 at distance ``eps``.
    alpha_hat
        Precision ``α̂``: a prediction whose membership of the true next event is below
        it counts as wrong during learning, and a head "fits" when its membership is at
        least this.
    conjunction
        How per-dimension memberships combine into one: ``"min"`` (the papers),
        ``"product"``, ``"mean"`` or ``"rms"``.
    match_floor
        Memberships below this count as no match; above it they are rescaled to
        ``(m - b) / (1 - b)``.
    head_floor
        The floor applied to *head* memberships (does a head fit the next event, the
        confidence update, the prediction's membership ``Ê(e)``): ``None`` (default)
        uses ``match_floor``, as before; ``0`` uses the raw membership, so that a head
        fits at ``alpha_hat`` itself (with ``b = 0.65`` and ``α̂ = 0.9`` the floored
        head fits only at a raw membership of 0.965).
    saturation
        During learning, no hypothesis is grown from ``h̄`` when its confidence is at
        least this (1 in the papers; ``alpha_hat`` in the controller preset).
    selection
        ``"longest"`` (Paper VII: longest matching, then best match) or ``"best-match"``
        (best match, then longest).
    strategy
        ``"paper7"`` (match set of Paper VII, center-of-max), ``"paper6"`` (per distinct
        head the best-matching then longest hypothesis, weights ``α·C̃``, squared
        center-of-sum defuzzification) or ``"contexts"`` (one match per context: the
        matching hypothesis with the highest ``α(h)·C(h)`` in that context, ties to the
        longest; the combined prediction weighs each context's choice by ``λ(C)·C(h)``,
        so the responsibilities decide which hypothesis drives; center of max;
        ``selection`` does not apply; learning grows ``h̄`` from any trusted match whose
        head fits). The controller preset uses ``"contexts"``: under ``"paper7"`` the
        match set is one hypothesis whatever ``λ`` says, and ``λ`` only scales the trust.
    dim
        The event dimension; inferred from ``eps`` when it is a vector, otherwise fixed by
        the first demonstration.
    """

    def __init__(self, eps, alpha_hat: float = 0.95, *, conjunction: str = "min",
                 match_floor: float = 0.0, saturation: float = 1.0,
                 selection: str = "longest", strategy: str = "paper7",
                 dim: int | None = None, head_floor: float | None = None):
        given = np.asarray(eps)
        if given.dtype.kind not in "iuf":
            raise TypeError(f"eps must be a number or a vector of numbers, got {eps!r}")
        eps_arr = given.astype(np.float64)
        if eps_arr.ndim > 1 or eps_arr.size == 0:
            raise ValueError(f"eps must be a positive scalar or a 1-D vector, got shape {eps_arr.shape}")
        if not np.all(np.isfinite(eps_arr)) or np.any(eps_arr < MIN_EPS):
            raise ValueError(f"eps must be finite and >= {MIN_EPS:g} in every dimension (a narrower cone "
                             f"never matches), got {eps_arr.tolist()}")
        for pname, value in (("alpha_hat", alpha_hat), ("match_floor", match_floor), ("saturation", saturation),
                             ("head_floor", head_floor)):
            if not (value is None and pname == "head_floor") and (
                    isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real)):
                raise TypeError(f"{pname} must be a number, got {value!r}")
        if dim is not None and (isinstance(dim, (bool, np.bool_)) or not isinstance(dim, numbers.Integral)):
            raise TypeError(f"dim must be a whole number or None, got {dim!r}")
        if not (0.0 < float(alpha_hat) <= 1.0):
            raise ValueError(f"alpha_hat must be in (0, 1], got {alpha_hat!r}")
        if conjunction not in CONJUNCTIONS:
            raise ValueError(f"unknown conjunction {conjunction!r}; choose one of {CONJUNCTIONS}")
        if not (0.0 <= float(match_floor) < 1.0):
            raise ValueError(f"match_floor must be in [0, 1), got {match_floor!r}")
        if head_floor is not None and not (0.0 <= float(head_floor) < 1.0):
            raise ValueError(f"head_floor must be None or in [0, 1), got {head_floor!r}")
        if not (0.0 < float(saturation) <= 1.0):
            raise ValueError(f"saturation must be in (0, 1], got {saturation!r}")
        if selection not in SELECTIONS:
            raise ValueError(f"unknown selection {selection!r}; choose one of {SELECTIONS}")
        if strategy not in STRATEGIES:
            raise ValueError(f"unknown strategy {strategy!r}; choose one of {STRATEGIES}")
        if conjunction in ("mean", "rms") and match_floor == 0.0:
            warnings.warn(
                f"conjunction={conjunction!r} with match_floor=0: almost every hypothesis matches "
                "a little, so 'longest first' always selects the single longest hypothesis; "
                "set match_floor (e.g. 0.65 as in FuzzyPSL.controller_preset)", stacklevel=2)
        self.alpha_hat = float(alpha_hat)
        self.conjunction = conjunction
        self.match_floor = float(match_floor)
        self.head_floor = None if head_floor is None else float(head_floor)
        self.saturation = float(saturation)
        self.selection = selection
        self.strategy = strategy
        # how far (scaled) a condition can be from an event in any one dimension and still
        # match: only bounded for min/product, which is what lets the root grid prune
        self._reach = 1.0 - self.match_floor if conjunction in ("min", "product") else None
        self._eps_given = eps_arr
        self._dim: int | None = None
        self._levels: list[_Level] = []
        self._contexts: list[str] = []
        self._context_pos: dict[str, int] = {}
        # True: match with the reference scan (tests, benchmarks); the results are identical
        self._reference = False
        self._ref_cache: tuple[int, list] | None = None
        # use the compiled kernel where numba is there (False: the numpy path; identical results)
        self._compiled = True
        if eps_arr.ndim == 1:
            if dim is not None and dim != eps_arr.size:
                raise ValueError(f"dim={dim} does not match eps of length {eps_arr.size}")
            self._init_dim(eps_arr.size)
        elif dim is not None:
            self._init_dim(int(dim))

    @property
    def _head_b(self) -> float:
        """The floor of head memberships in effect."""
        return self.match_floor if self.head_floor is None else self.head_floor

    # ------------------------------------------------------------------ presets
    @classmethod
    def controller_preset(cls, eps, alpha_hat: float = 0.9, **kwargs) -> "FuzzyPSL":
        """The documented controller preset: mean conjunction, match floor 0.65,
        saturation at ``alpha_hat`` (SPEC section 3) and per-context match sets
        (``strategy="contexts"``), so that the responsibilities steer."""
        kwargs.setdefault("conjunction", "mean")
        kwargs.setdefault("match_floor", 0.65)
        kwargs.setdefault("saturation", alpha_hat)
        kwargs.setdefault("strategy", "contexts")
        return cls(eps, alpha_hat, **kwargs)

    # ------------------------------------------------------------------ storage
    def _init_dim(self, dim: int) -> None:
        if dim < 1:
            raise ValueError(f"event dimension must be >= 1, got {dim}")
        self._dim = dim
        eps = np.broadcast_to(self._eps_given, (dim,)).astype(np.float64)
        self.eps = eps
        self._inv_eps = 1.0 / eps
        self._parent = _Rows(None, np.int64)
        self._length = _Rows(None, np.int64)
        self._level_pos = _Rows(None, np.int64)
        self._cond = _Rows(dim)          # raw center of each hypothesis' own (oldest) condition
        self._head = _Rows(dim)          # raw head centers
        self._head_s = _Rows(dim)        # scaled head centers
        self._num = np.zeros((64, 4))    # per-context numerator of C(h)
        self._den = np.zeros((64, 4))    # per-context denominator of C(h)
        self._levels: list[_Level] = []

    @property
    def dim(self) -> int | None:
        """Event dimension ``D`` (``None`` until known)."""
        return self._dim

    @property
    def contexts(self) -> tuple[str, ...]:
        """Context names in creation order."""
        return tuple(self._contexts)

    @property
    def max_length(self) -> int:
        """Length of the longest hypothesis (the history a prediction needs)."""
        return len(self._levels)

    def __len__(self) -> int:
        return 0 if self._dim is None else self._parent.n

    @property
    def hypotheses(self) -> "_HypothesisView":
        """The library in creation order (read-only records)."""
        return _HypothesisView(self)

    def add_context(self, name: str) -> int:
        """Create a context (no-op if it exists); return its column."""
        if not isinstance(name, str) or not name:
            raise TypeError(f"context names are non-empty strings, got {name!r}")
        if name in self._context_pos:
            return self._context_pos[name]
        if self._dim is None:
            raise ValueError("the event dimension is not known yet; learn a demonstration first "
                             "or pass dim= / a vector eps")
        k = len(self._contexts)
        if k == self._num.shape[1]:
            self._num = np.concatenate([self._num, np.zeros_like(self._num)], axis=1)
            self._den = np.concatenate([self._den, np.zeros_like(self._den)], axis=1)
        self._contexts.append(name)
        self._context_pos[name] = k
        return k

    def _context_index(self, name: str) -> int:
        try:
            return self._context_pos[name]
        except (KeyError, TypeError):
            raise KeyError(f"unknown context {name!r}; known contexts: {self.contexts}") from None

    def _add_hypothesis(self, parent: int | None, cond: np.ndarray, head: np.ndarray) -> int:
        idx = self._parent.n
        if idx == self._num.shape[0]:
            pad = np.zeros_like(self._num)
            self._num = np.concatenate([self._num, pad])
            self._den = np.concatenate([self._den, pad])
        length = 1 if parent is None else int(self._length.data[parent]) + 1
        if length > len(self._levels):
            self._levels.append(_Level(self._dim, indexed=length == 1 and self._reach is not None))
        level = self._levels[length - 1]
        pos = level.ids.append(idx)
        scaled = cond * self._inv_eps
        level.cond.append(scaled)
        level.rows.append(scaled)
        level.parent_pos.append(-1 if parent is None else self._level_pos.data[parent])
        self._parent.append(-1 if parent is None else parent)
        self._length.append(length)
        self._level_pos.append(pos)
        self._cond.append(cond)
        self._head.append(head)
        self._head_s.append(head * self._inv_eps)
        level.appended(pos)
        return idx

    # ------------------------------------------------------------------ input checks
    def _check_events(self, events, what: str, min_rows: int = 1) -> np.ndarray:
        try:
            arr = np.asarray(events)
        except ValueError as exc:  # ragged rows
            raise ValueError(f"{what} must be a 2-D array (T, D): {exc}") from None
        if arr.dtype.kind not in "fiub":
            raise TypeError(f"{what} must be numeric, got dtype {arr.dtype}")
        arr = np.asarray(arr, dtype=np.float64)
        if arr.ndim != 2:
            raise ValueError(f"{what} must be a 2-D array (T, D), got shape {arr.shape}")
        if arr.shape[0] < min_rows:
            raise ValueError(f"{what} is empty: it needs at least {min_rows} event(s), got {arr.shape[0]}")
        if self._dim is not None and arr.shape[1] != self._dim:
            raise ValueError(f"{what} has dimension {arr.shape[1]}, this library expects D={self._dim}")
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise ValueError(f"{what} contains NaN or inf (first at row {bad[0]}, column {bad[1]})")
        return arr

    def _check_event(self, event, what: str) -> np.ndarray:
        e = np.asarray(event, dtype=np.float64)
        if e.shape != (self._dim,):
            raise ValueError(f"{what} must have shape ({self._dim},), got {e.shape}")
        if not np.all(np.isfinite(e)):
            raise ValueError(f"{what} contains NaN or inf")
        return e

    def _lambda(self, responsibilities) -> np.ndarray:
        k = len(self._contexts)
        if responsibilities is None:
            return np.full(k, 1.0 / k)
        lam = np.zeros(k)
        if isinstance(responsibilities, Mapping):
            for name, w in responsibilities.items():
                lam[self._context_index(name)] = w
        else:
            arr = np.asarray(responsibilities, dtype=np.float64)
            if arr.shape != (k,):
                raise ValueError(f"responsibilities must be a mapping or a vector of length {k} "
                                 f"(contexts {self.contexts}), got shape {arr.shape}")
            lam[:] = arr
        if not np.all(np.isfinite(lam)) or np.any(lam < 0) or lam.sum() <= 0:
            raise ValueError(f"responsibilities must be finite, >= 0 and not all 0, got {lam.tolist()}")
        return lam / lam.sum()

    # ------------------------------------------------------------------ core math
    def _reduce(self, d: np.ndarray, axis: int) -> np.ndarray:
        """Per-conjunction reduction of scaled absolute distances ``d`` (overwritten) over
        ``axis``: the max (min), the product of ``max(0, 1 - d)`` (product), or the sum of
        ``min(d, 1)`` (mean) or of its square (rms)."""
        conj = self.conjunction
        if conj == "min":
            return d.max(axis=axis)
        if conj == "product":
            np.subtract(1.0, d, out=d)
            np.maximum(d, 0.0, out=d)
            return _in_order(np.multiply, d) if axis == 0 and d.ndim == 2 else d.prod(axis=axis)
        np.minimum(d, 1.0, out=d)  # mean of max(0, 1 - d) = 1 - mean of min(d, 1)
        if conj == "rms":          # rms of the per-dimension misses min(d, 1)
            np.multiply(d, d, out=d)
        return _in_order(np.add, d) if axis == 0 and d.ndim == 2 else d.sum(axis=axis)

    def _finish(self, s: np.ndarray, floor: float | None = None) -> np.ndarray:
        """Membership from the reduction ``s`` of :meth:`_reduce`, under the floor (the match
        floor unless ``floor`` is given)."""
        conj = self.conjunction
        if conj == "min":
            m = 1.0 - s
        elif conj == "product":
            m = s
        elif conj == "mean":
            m = 1.0 - s / self._dim
        else:
            m = 1.0 - np.sqrt(s / self._dim)
        b = self.match_floor if floor is None else floor
        if b > 0.0:
            return np.where(m > b + _TOL, (m - b) / (1.0 - b), 0.0)
        return np.where(m > _TOL, m, 0.0)

    def _cone(self, d: np.ndarray, axis: int, floor: float | None = None) -> np.ndarray:
        """Membership from scaled absolute distances ``d`` (overwritten), dimensions along
        ``axis``: the cone of SPEC section 3 under the chosen conjunction and floor."""
        return self._finish(self._reduce(d, axis), floor)

    def _membership(self, centers_s: np.ndarray, e_s: np.ndarray) -> np.ndarray:
        """Membership of scaled event ``e_s`` in each head of ``centers_s`` (n, D), under the head floor."""
        return self._cone(np.abs(centers_s - e_s), axis=1, floor=self._head_b)

    def _condition_membership(self, cols: np.ndarray, e_s: np.ndarray) -> np.ndarray:
        """Membership of scaled event ``e_s`` in each column of ``cols`` (D, n)."""
        d = np.subtract(cols, e_s[:, None])
        np.abs(d, out=d)
        return self._cone(d, axis=0)

    # ------------------------------------------------------------------ matching
    def _bound(self) -> float | None:
        """For ``mean``/``rms``: the radius, in the metric of :meth:`_metric`, beyond which a
        condition cannot match (with a margin far above rounding); ``None`` when every
        condition could match (no floor)."""
        if self.conjunction not in ("mean", "rms") or self.match_floor <= 0.0:
            return None
        if self.conjunction == "mean":
            return self._dim * (1.0 - self.match_floor) + _MARGIN
        return math.sqrt(self._dim) * (1.0 - self.match_floor) + _MARGIN

    def _quantized_limit(self) -> float | None:
        """The match radius in the compiled kernel's integer units (``_kernels.root_scan``):
        a root whose quantized bound is not below it cannot match; ``None`` when any
        condition could match (``mean``/``rms`` without a floor)."""
        if self._reach is not None:
            return self._reach * _kernels.UNITS
        bound = self._bound()
        if bound is None:
            return None
        if self.conjunction == "rms":
            return (bound * _kernels.UNITS) ** 2
        return bound * _kernels.UNITS

    def _metric(self, s: np.ndarray | float):
        """The distance behind the reduction ``s`` of ``mean`` (``s`` itself: the sum of the
        truncated distances) or ``rms`` (its square root): each a metric on events, so a
        condition's distance from one event bounds it from the next (triangle inequality)."""
        return np.sqrt(s) if self.conjunction == "rms" else s

    def _event_distance(self, x: np.ndarray, y: np.ndarray) -> float:
        d = np.abs(x - y)
        return float(self._metric(self._reduce(d, axis=0)))

    def _scan(self, cols: np.ndarray, e_s: np.ndarray, cand: np.ndarray | None) -> np.ndarray:
        """The reduction :meth:`_reduce` of the columns ``cand`` of ``cols`` (D, n; every
        column for ``None``) against ``e_s``, with the operations of
        :meth:`_condition_membership` in the same order, so that the memberships are
        identical to the bit. A large set is accumulated dimension by dimension over
        contiguous rows (into preallocated buffers, which keeps the working set in cache),
        a small one as one block."""
        n = cols.shape[1] if cand is None else cand.size
        if n < _ROWWISE_FROM or self.conjunction not in ("mean", "rms"):
            if cand is None:
                d = np.subtract(cols, e_s[:, None])
            else:
                d = cols[:, cand]
                np.subtract(d, e_s[:, None], out=d)
            np.abs(d, out=d)
            return self._reduce(d, axis=0)
        rms = self.conjunction == "rms"
        acc = np.empty(n)
        t = np.empty(n)
        for j in range(self._dim):
            if cand is None:
                np.subtract(cols[j], e_s[j], out=t)
            else:
                np.take(cols[j], cand, out=t)
                np.subtract(t, e_s[j], out=t)
            np.abs(t, out=t)
            np.minimum(t, 1.0, out=t)
            if rms:
                np.multiply(t, t, out=t)
            if j == 0:
                acc[:] = t
            else:
                np.add(acc, t, out=acc)
        return acc

    def _match_roots(self, e_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (ascending) and α of the root conditions that match scaled event ``e_s``.

        ``min``/``product``: the grid index gives the candidates. ``mean``/``rms`` with a
        match floor: every root keeps a lower bound of its distance from the events seen
        (the exact distance when it was last evaluated, less how far the events have
        moved since: triangle inequality), so only roots whose bound is within the match
        radius are evaluated; consecutive events of a demonstration or a run are close,
        so most roots are skipped. Exact either way: a root left out cannot match.
        """
        first = self._levels[0]
        cols = first.cond.view()
        limit = self._quantized_limit()
        if limit is not None and self._compiled and first.ids.n >= _COMPILED_FROM and _kernels.root_scan():
            idx, s = first.compiled_scan(self, e_s, limit)
            m = self._finish(s)
            nz = np.flatnonzero(m)
            return idx[nz], m[nz]
        if self._reach is not None:
            cand = first.candidates(e_s, self._reach)
            if cand is not None and cand.size == 0:
                return cand, np.zeros(0)
            if cand is None:
                idx, s = None, self._scan(cols, e_s, None)
            else:
                cand.sort()
                idx, s = cand, self._scan(cols, e_s, cand)
        else:
            bound = self._bound()
            if bound is None:
                idx, s = None, self._scan(cols, e_s, None)
            else:
                idx, s = first.prune(self, e_s, bound)
        m = self._finish(s)
        nz = np.flatnonzero(m)
        return (nz if idx is None else idx[nz]), m[nz]

    def _match_sparse(self, hist_s: np.ndarray, newest: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """α of the matching hypotheses, per level: ``(positions, alphas)`` with positions
        ascending within the level, against the scaled history ending at row ``newest``.

        Deeper levels are left out once a level has no match or the history runs out.
        """
        levels = self._levels
        if not levels:
            return []
        if self._reference:
            return [(nz, a[nz]) for a in self._reference_match(hist_s, newest) for nz in [np.flatnonzero(a)]]
        pos, val = self._match_roots(hist_s[newest])
        out = [(pos, val)]
        depth = min(len(levels), newest + 1)
        for ell in range(1, depth):
            if pos.size == 0:
                break
            level = levels[ell]
            cand, pa = level.children(levels[ell - 1], pos, val)
            if cand.size:
                m = self._condition_membership(level.cond.data[:, cand], hist_s[newest - ell])
                a = np.minimum(pa, m)
                nz = np.flatnonzero(a)
                pos, val = cand[nz], a[nz]
            else:
                pos, val = cand, pa
            out.append((pos, val))
        return out

    def _match(self, hist_s: np.ndarray, newest: int) -> list[np.ndarray]:
        """α of every hypothesis, per level (dense: level ℓ's array aligned with its ``ids``),
        against the scaled history ending at row ``newest``; see :meth:`_match_sparse`."""
        out = []
        for level, (pos, val) in zip(self._levels, self._match_sparse(hist_s, newest)):
            a = np.zeros(level.ids.n)
            a[pos] = val
            out.append(a)
        return out

    def _reference_match(self, hist_s: np.ndarray, newest: int) -> list[np.ndarray]:
        """The straightforward scan the tests and ``benchmarks/bench_fuzzy.py`` check the fast
        path against: every condition of every hypothesis, each evaluated once (condition
        ``i`` of all hypotheses at least ``i`` long as one ``(D, n)`` block), no index, no
        bound, no skipping of children; α = the min over a hypothesis' conditions. Same
        format as :meth:`_match`."""
        levels = self._levels
        if not levels:
            return []
        n = len(self)
        if self._ref_cache is None or self._ref_cache[0] != n:
            length, parent = self._length.view(), self._parent.view()
            cond_s = self._cond.view() * self._inv_eps
            blocks = []
            for i in range(int(length.max())):   # condition i + 1, newest first
                idx = np.flatnonzero(length > i)
                # condition i + 1 of h is the own condition of its ancestor at level i + 1
                a = np.arange(n)
                for _ in range(int(length.max()) - i - 1):
                    up = length[a] > i + 1
                    a[up] = parent[a[up]]
                blocks.append((idx, np.ascontiguousarray(cond_s[a[idx]].T)))
            self._ref_cache = (n, blocks)
        blocks = self._ref_cache[1]
        depth = min(len(levels), newest + 1)
        alpha = np.ones(n)
        for i in range(depth):
            idx, cols = blocks[i]
            m = self._condition_membership(cols, hist_s[newest - i])
            alpha[idx] = np.minimum(alpha[idx], m)
        out = []   # levels[:depth] only: a hypothesis longer than the history is never in them
        for level in levels[:depth]:
            a = alpha[level.ids.view()]
            out.append(a)
            if not a.any():
                break
        return out

    def _confidence_matrix(self, ids: np.ndarray) -> np.ndarray:
        k = len(self._contexts)
        num = self._num[ids, :k]
        den = self._den[ids, :k]
        out = np.zeros_like(num)
        np.divide(num, den, out=out, where=den > 0)
        return out

    def _match_set(self, alphas: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
        """Hypotheses taking part in the prediction and their α.

        Paper VII: the longest matching with the highest α (or the reverse order with
        ``selection="best-match"``). Paper VI: per distinct head, the best-matching then
        longest hypothesis.
        """
        empty = (np.zeros(0, np.int64), np.zeros(0))
        if self.strategy == "paper6":
            ids_l, a_l, len_l = [], [], []
            for ell, (nz, a) in enumerate(alphas):
                if nz.size:
                    ids_l.append(self._levels[ell].ids.data[nz])
                    a_l.append(a)
                    len_l.append(np.full(nz.size, ell + 1))
            if not ids_l:
                return empty
            ids = np.concatenate(ids_l)
            al = np.concatenate(a_l)
            ln = np.concatenate(len_l)
            _, group = np.unique(self._head.data[ids], axis=0, return_inverse=True)
            group = group.reshape(-1)
            order = np.lexsort((ids, -ln, -al, group))
            first = np.ones(order.size, dtype=bool)
            first[1:] = group[order][1:] != group[order][:-1]
            keep = np.sort(order[first])
            return ids[keep], al[keep]
        if self.selection == "longest":
            for ell in range(len(alphas) - 1, -1, -1):
                nz, a = alphas[ell]
                if nz.size:
                    sel = np.flatnonzero(a >= a.max() - _TOL)
                    return self._levels[ell].ids.data[nz[sel]], a[sel]
            return empty
        # best-match: highest α anywhere, then the longest among those
        best = 0.0
        for _, a in alphas:
            if a.size:
                best = max(best, float(a.max()))
        if best <= 0.0:
            return empty
        for ell in range(len(alphas) - 1, -1, -1):
            nz, a = alphas[ell]
            sel = np.flatnonzero(a >= best - _TOL)
            if sel.size:
                return self._levels[ell].ids.data[nz[sel]], a[sel]
        return empty  # pragma: no cover

    def _matches(self, alphas: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
        """Every matching hypothesis and its α, longest first (creation order within a length)."""
        ids_l, a_l = [], []
        for ell in range(len(alphas) - 1, -1, -1):
            nz, a = alphas[ell]
            if nz.size:
                ids_l.append(self._levels[ell].ids.data[nz])
                a_l.append(a)
        if not ids_l:
            return np.zeros(0, np.int64), np.zeros(0)
        if len(ids_l) == 1:
            return ids_l[0], a_l[0]
        return np.concatenate(ids_l), np.concatenate(a_l)

    def _context_match_sets(self, alphas: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
        """One hypothesis per context (``strategy="contexts"``): the matching hypothesis
        with the highest ``α(h)·C(h)`` in that context (ties: the longest, then the
        earliest created); a context that trusts no matching hypothesis has none.

        Returns the chosen hypotheses ``ids`` (distinct, sorted) and ``member``
        (|ids|, K), True where a hypothesis is a context's choice.
        """
        k = len(self._contexts)
        ids, alpha = self._matches(alphas)
        if ids.size == 0:
            return ids, np.zeros((0, k), dtype=bool)
        score = alpha[:, None] * self._confidence_matrix(ids)       # (n, K)
        top = score.max(axis=0)
        first = np.argmax(score >= top - _TOL, axis=0)              # longest among the (near) ties
        has = top > 0.0
        chosen = ids[first[has]]
        out = np.unique(chosen)
        member = np.zeros((out.size, k), dtype=bool)
        member[np.searchsorted(out, chosen), np.flatnonzero(has)] = True
        return out, member

    def _context_weights(self, ids: np.ndarray, member: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """Weights under ``strategy="contexts"``: each column of ``lam`` (K, J) mixes the
        contexts' choices by ``λ(C)·C(h)``, normalised over the contexts that chose any
        (a context without a prediction does not dilute the others). Returns (|ids|, J)."""
        conf = np.where(member, self._confidence_matrix(ids), 0.0)
        has = member.any(axis=0).astype(float)                   # (K,)
        total = has @ lam                                         # (J,)
        w = conf @ lam
        np.divide(w, total, out=w, where=total > 0)
        w[:, total <= 0] = 0.0
        return w

    def _weights(self, ids: np.ndarray, alpha: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """Weights ``M(h)`` for each hypothesis in the match set under each column of ``lam``.

        ``lam`` has shape (K, J): J responsibility vectors; returns (|ids|, J).
        """
        w = self._confidence_matrix(ids) @ lam
        if self.strategy == "paper6":
            w = w * alpha[:, None]
        return w

    def _prediction(self, ids: np.ndarray, w: np.ndarray, pair: np.ndarray | None) -> FuzzyPrediction:
        """Defuzzify one weight vector ``w`` over match-set hypotheses ``ids``."""
        out = self._defuzzify(ids, w, pair)
        if out is None:
            return _no_prediction(self)
        event, trust, top, ids, w = out
        return FuzzyPrediction(event, trust, int(ids[top]), w, ids, self._head_s.data[ids], self)

    def _defuzzify(self, ids: np.ndarray, w: np.ndarray, pair: np.ndarray | None):
        """The predicted event, trust, top position and the taking-part ``ids``/``w`` (those
        with ``w > 0``) of :meth:`_prediction`; ``None`` when no weight is positive."""
        pos = w > 0.0
        if not pos.any():
            return None
        if not pos.all():
            ids, w = ids[pos], w[pos]
        heads = self._head.data[ids]
        trust = math.exp(float(np.sum(w * np.log2(w))))
        top = int(np.argmax(w))
        if self.strategy == "paper6":
            # E(e_j) at each head center, squared center-of-sum (Paper VI)
            e_at = np.max(w[:, None] * pair[np.ix_(pos, pos)], axis=0)
            sq = e_at * e_at
            event = (sq @ heads) / sq.sum()
        elif w.size == 1:
            event = heads[0]
        else:
            tops = w >= w[top] - _TOL
            if tops.sum() == 1:
                event = heads[top].copy()
            else:  # center of max: midpoint of the extreme head centers reaching the maximum
                event = 0.5 * (heads[tops].min(axis=0) + heads[tops].max(axis=0))
        return event, trust, top, ids, w

    def _pairwise(self, ids: np.ndarray) -> np.ndarray | None:
        """``pair[h, j] = E_h(center of head j)`` for the Paper VI defuzzification."""
        if self.strategy != "paper6" or ids.size == 0:
            return None
        heads_s = self._head_s.data[ids]
        n = ids.size
        pair = np.empty((n, n))
        rows = max(1, 2_000_000 // (n * self._dim))  # bound the (rows, n, D) temporary
        for lo in range(0, n, rows):
            d = np.abs(heads_s[lo:lo + rows, None, :] - heads_s[None, :, :])
            pair[lo:lo + rows] = self._cone(d, axis=2, floor=self._head_b)
        return pair

    # ------------------------------------------------------------------ prediction
    def _weighted(self, hist_s: np.ndarray, lam: np.ndarray):
        """The hypotheses taking part in predicting what follows ``hist_s``, their weights
        under each column of ``lam`` (K, J), and the Paper VI head memberships; ``None``
        when nothing matches."""
        alphas = self._match_sparse(hist_s, hist_s.shape[0] - 1)
        if self.strategy == "contexts":
            ids, member = self._context_match_sets(alphas)
            return (ids, self._context_weights(ids, member, lam), None) if ids.size else None
        ids, alpha = self._match_set(alphas)
        if ids.size == 0:
            return None
        return ids, self._weights(ids, alpha, lam), self._pairwise(ids)

    def _prepare(self, history) -> np.ndarray | None:
        """The scaled part of ``history`` matching can use; ``None`` for an empty library."""
        hist = self._check_events(history, "history")
        if self._dim is None or not self._contexts or len(self) == 0:
            return None
        keep = max(1, self.max_length)
        return hist[-keep:] * self._inv_eps

    def predict(self, history, responsibilities=None) -> FuzzyPrediction:
        """Predict the event that follows ``history`` (rows oldest first, newest last).

        ``responsibilities`` maps context names to weights (normalised here); default:
        all contexts equal.
        """
        hist_s = self._prepare(history)
        if hist_s is None:
            return _no_prediction(self)
        lam = self._lambda(responsibilities)
        weighted = self._weighted(hist_s, lam[:, None])
        if weighted is None:
            return _no_prediction(self)
        ids, w, pair = weighted
        return self._prediction(ids, w[:, 0], pair)

    def predict_with_contexts(self, history, responsibilities=None
                              ) -> tuple[FuzzyPrediction, dict[str, FuzzyPrediction]]:
        """The combined prediction and one per context (as if ``λ(C) = 1``), from one matching pass."""
        hist_s = self._prepare(history)
        if hist_s is None:
            none = _no_prediction(self)
            return none, {c: none for c in self._contexts}
        k = len(self._contexts)
        lam = self._lambda(responsibilities)
        weighted = self._weighted(hist_s, np.concatenate([lam[:, None], np.eye(k)], axis=1))
        if weighted is None:
            none = _no_prediction(self)
            return none, {c: none for c in self._contexts}
        ids, w, pair = weighted
        combined = self._prediction(ids, w[:, 0], pair)
        per = {c: self._prediction(ids, w[:, j + 1], pair) for j, c in enumerate(self._contexts)}
        return combined, per

    def explain(self, history, event) -> int | None:
        """The hypothesis selected to explain ``event`` after ``history`` (PSLH, Paper V).

        Among the matching hypotheses whose head fits ``event`` (membership >= ``alpha_hat``):
        the longest, then the best-matching, then the earliest created; ``None`` if none.
        """
        hist_s = self._prepare(history)
        if hist_s is None or len(self) == 0:
            return None
        e_s = self._check_event(event, "event") * self._inv_eps
        alphas = self._match_sparse(hist_s, hist_s.shape[0] - 1)
        for ell in range(len(alphas) - 1, -1, -1):
            nz, a = alphas[ell]
            if nz.size == 0:
                continue
            ids = self._levels[ell].ids.data[nz]
            ok = self._membership(self._head_s.data[ids], e_s) >= self.alpha_hat
            if ok.any():
                a = a[ok]
                return int(ids[ok][np.flatnonzero(a == a.max())[0]])
        return None

    # ------------------------------------------------------------------ learning
    def _exists(self, alphas: list[tuple[np.ndarray, np.ndarray]], parent: int, cond: np.ndarray,
                head: np.ndarray) -> bool:
        """Whether the hypothesis (parent, cond) => head is in the library already.

        As in discrete PSL, a hypothesis is never added twice. It can only exist among
        this step's matches (its condition equals the event, so it matched); this
        happens when it was learned in another context and has no confidence in the
        active one yet — the confidence update then gives it one instead.
        """
        level = 0 if parent < 0 else int(self._length.data[parent])
        if level >= len(alphas):
            return False
        pos, alpha = alphas[level]
        if parent < 0:  # a root whose condition is the event is at distance 0: α = 1 exactly
            pos = pos[alpha >= 1.0]
        ids = self._levels[level].ids.data[pos]
        if parent >= 0:
            ids = ids[self._parent.data[ids] == parent]
        if ids.size == 0:
            return False
        same = np.all(self._cond.data[ids] == cond, axis=1) & np.all(self._head.data[ids] == head, axis=1)
        return bool(same.any())

    def learn(self, events, context: str = "default") -> LearningTrace:
        """Learn one demonstration under one context (``λ = 1`` for it, 0 for the rest).

        Returns the trace of what was predicted for each ``events[t+1]`` before learning from it.
        """
        ev = self._check_events(events, "demonstration", min_rows=2)
        if not isinstance(context, str) or not context:
            raise TypeError(f"context names are non-empty strings, got {context!r}")
        if self._dim is None:  # only once the demonstration is known to be valid
            self._init_dim(ev.shape[1])
        k = self.add_context(context)
        ev_s = ev * self._inv_eps
        T = ev.shape[0]
        predictions: list[np.ndarray | None] = [None] * (T - 1)
        trust = np.zeros(T - 1)
        n_before = len(self)
        alpha_hat, saturation = self.alpha_hat, self.saturation
        contexts, paper6 = self.strategy == "contexts", self.strategy == "paper6"
        head = self._head
        for t in range(T - 1):
            alphas = self._match_sparse(ev_s, t)
            nxt_s = ev_s[t + 1]
            # every match (longest first), its confidence in the active context and how its
            # head fits the next event: the confidence update needs all of them
            all_ids, all_alpha = self._matches(alphas)
            if all_ids.size:
                num_k, den_k = self._num[all_ids, k], self._den[all_ids, k]
                all_conf = np.zeros(all_ids.size)
                np.divide(num_k, den_k, out=all_conf, where=den_k > 0)
                all_fit = self._membership(self._head_s.data[all_ids], nxt_s)
            if contexts:
                # every match the active context trusts takes part in finding h̄; the
                # prediction is the best of them by α·C (see _context_match_sets)
                if all_ids.size:
                    trusted = np.flatnonzero(all_conf > 0.0)
                    ids, alpha = all_ids[trusted], all_alpha[trusted]
                    w, head_fit = all_conf[trusted], all_fit[trusted]
                else:
                    ids = all_ids
            else:
                ids, alpha = self._match_set(alphas)
                if ids.size:
                    num_k, den_k = self._num[ids, k], self._den[ids, k]
                    w = np.zeros(ids.size)
                    np.divide(num_k, den_k, out=w, where=den_k > 0)
                    head_fit = self._membership(self._head_s.data[ids], nxt_s)
            new_alpha = 0.0
            new_idx = -1
            fit_best = 0.0
            if ids.size:
                if paper6:
                    w = w * alpha
                if contexts:  # the one best α·C drives (ties: the longest)
                    rank = alpha * w
                    top = int(np.argmax(rank >= rank.max() - _TOL))
                    w_top = w[top:top + 1]
                    if w_top[0] > 0.0:  # as _prediction of that one hypothesis
                        predictions[t] = head.data[ids[top]].copy()
                        trust[t] = math.exp(float(np.sum(w_top * np.log2(w_top))))
                    fit_best = float(w[top] * head_fit[top])
                else:
                    rank = w
                    pred = self._defuzzify(ids, w, self._pairwise(ids))
                    if pred is not None:
                        predictions[t], trust[t] = pred[0], pred[1]
                    fit_best = float(np.max(w * head_fit))
            if fit_best < alpha_hat:
                fitting = np.flatnonzero((w > 0.0) & (head_fit >= alpha_hat)) if ids.size else ()
                if len(fitting) == 0:
                    if not self._exists(alphas, -1, ev[t], ev[t + 1]):
                        new_idx = self._add_hypothesis(None, ev[t], ev[t + 1])
                        new_alpha = 1.0
                else:
                    j = fitting[int(np.argmax(rank[fitting]))]
                    hbar = int(ids[j])
                    conf = self._num[hbar, k] / self._den[hbar, k] if self._den[hbar, k] > 0 else 0.0
                    older = t - int(self._length.data[hbar])
                    if conf < saturation and older >= 0 and \
                            not self._exists(alphas, hbar, ev[older], ev[t + 1]):
                        new_idx = self._add_hypothesis(hbar, ev[older], ev[t + 1])
                        new_alpha = float(alpha[j])
            # confidence update (SPEC section 3) of every hypothesis that matched
            if all_ids.size:
                self._num[all_ids, k] += all_alpha * all_fit
                self._den[all_ids, k] += all_alpha
            if new_idx >= 0:  # its own creation step: matched with α, head fits exactly
                self._num[new_idx, k] += new_alpha
                self._den[new_idx, k] += new_alpha
        return LearningTrace(predictions=predictions, trust=trust,
                             created=len(self) - n_before, context=context)

    # ------------------------------------------------------------------ condensing
    def condensed(self, fit: float = 0.8, *, strict: Sequence[int] = (), tolerance: float = 2.0,
                  keep: Any = None, max_passes: int = 50) -> "FuzzyPSL":
        """A smaller library that predicts what this one learned: condensed nearest
        neighbours (Hart's rule) over the hypotheses.

        The points to keep right are the condition sequences of this library's
        hypotheses; at each, every context's choice (what ``strategy="contexts"``
        predicts there under ``λ = 1`` for that context) is the label. A set of
        hypotheses *covers* a point when, in every context that has a choice there in
        this library, the set's choice has a head whose raw membership of the label's
        head (this library's conjunction, no floor) is at least ``fit``, and that lies
        within ``tolerance`` cone widths of it in each dimension listed in ``strict``
        (e.g. the action dimensions: with the mean conjunction over many sensor
        dimensions, a head can fit in the mean while its command is another one).

        Starting from the hypotheses ``keep`` names (a boolean mask or indices into this
        library; none by default), passes over the points in creation order keep, for
        each point the kept hypotheses do not cover, the hypotheses this library
        chooses there (with their ancestors, which their conditions need); they stop
        when a pass keeps none more, so that every point is covered by the result. The
        kept hypotheses keep their confidences; this library is not changed. Learning
        on the result goes on as on any library. Only for ``strategy="contexts"`` (the
        controller preset), whose per-context choice is what the coverage asks about.
        """
        if self.strategy != "contexts":
            raise ValueError(f"condensed() needs strategy='contexts' (the per-context choice it checks), "
                             f"this library has strategy={self.strategy!r}")
        if isinstance(fit, (bool, np.bool_)) or not isinstance(fit, numbers.Real) or not 0.0 < fit <= 1.0:
            raise ValueError(f"fit must be a number in (0, 1], got {fit!r}")
        if isinstance(tolerance, (bool, np.bool_)) or not isinstance(tolerance, numbers.Real) \
                or not tolerance >= 0.0:
            raise ValueError(f"tolerance must be a number >= 0 (cone widths), got {tolerance!r}")
        if isinstance(max_passes, (bool, np.bool_)) or not isinstance(max_passes, numbers.Integral) \
                or max_passes < 1:
            raise ValueError(f"max_passes must be a whole number >= 1, got {max_passes!r}")
        n = len(self)
        dims = np.asarray(list(strict)) if len(strict) else np.zeros(0, np.int64)
        if dims.dtype.kind not in "iu" or dims.ndim != 1:
            raise TypeError(f"strict must be whole-number dimension indices, got {list(strict)!r}")
        if dims.size and (self._dim is None or dims.min() < 0 or dims.max() >= self._dim):
            raise ValueError(f"strict dimensions {dims.tolist()} are not all in range(dim={self._dim})")
        seed = np.zeros(n, dtype=bool)
        if keep is not None:
            given = np.asarray(keep)
            if given.dtype == bool:
                if given.shape != (n,):
                    raise ValueError(f"keep as a mask needs shape ({n},) (one per hypothesis), got {given.shape}")
                seed = given.copy()
            elif given.dtype.kind in "iu" and given.ndim == 1:
                if given.size and (given.min() < 0 or given.max() >= n):
                    raise ValueError(f"keep indices must be in range({n}), got {given.min()}..{given.max()}")
                seed[given] = True
            else:
                raise TypeError(f"keep must be a boolean mask or 1-D whole-number indices, got {given.dtype} "
                                f"of shape {given.shape}")
        if n == 0:
            return self._subset(seed)
        parent = self._parent.view()
        k = len(self._contexts)
        chains, labels = [], []  # per point: the condition sequence (scaled, oldest first); (context, choice)
        for h in range(n):
            rows, j = [], h
            while j >= 0:
                rows.append(self._cond.data[j])
                j = int(parent[j])
            chains.append(np.array(rows) * self._inv_eps)
            labels.append(self._choices(chains[-1]))
        saved = self._num[:n, :k].copy()
        keep = np.zeros(n, dtype=bool)

        def take(h: int) -> int:
            """Keep ``h`` and its ancestors (back to their confidences); how many were new."""
            added = 0
            while h >= 0 and not keep[h]:
                keep[h] = True
                self._num[h, :k] = saved[h]
                added += 1
                h = int(parent[h])
            return added

        try:
            self._num[:n, :k] = 0.0  # a hypothesis with no confidence anywhere is never a context's choice
            for h in np.flatnonzero(seed).tolist():
                take(h)
            for _ in range(max_passes):
                added = 0
                for h in range(n):
                    if labels[h] and not self._covers(chains[h], labels[h], fit, dims, tolerance):
                        for _, chosen in labels[h]:
                            added += take(chosen)
                if added == 0:
                    break
            else:
                raise RuntimeError(f"condensed(): still keeping hypotheses after {max_passes} passes "
                                   f"({int(keep.sum())} of {n}); raise max_passes")
        finally:
            self._num[:n, :k] = saved
        return self._subset(keep)

    def _choices(self, chain_s: np.ndarray) -> list[tuple[int, int]]:
        """``(context, hypothesis)`` for every context that chooses a hypothesis after the
        scaled history ``chain_s`` (``strategy="contexts"``), among those with confidence."""
        ids, member = self._context_match_sets(self._match_sparse(chain_s, chain_s.shape[0] - 1))
        return [(int(c), int(ids[member[:, c]][0])) for c in np.flatnonzero(member.any(axis=0))]

    def _covers(self, chain_s: np.ndarray, labels: list[tuple[int, int]], fit: float, dims: np.ndarray,
                tolerance: float) -> bool:
        """Whether the hypotheses with confidence now choose, after ``chain_s``, heads that
        fit each context's label (see :meth:`condensed`)."""
        now = dict(self._choices(chain_s))
        for c, label in labels:
            if c not in now:
                return False
            d = np.abs(self._head_s.data[now[c]] - self._head_s.data[label])
            if dims.size and float(d[dims].max()) > tolerance:
                return False
            if float(self._cone(d[None, :], axis=1, floor=0.0)[0]) < fit:
                return False
        return True

    def _subset(self, keep: np.ndarray) -> "FuzzyPSL":
        """A new library of the hypotheses where ``keep`` (which holds the ancestors of each),
        in creation order, with their confidences and this library's parameters and contexts."""
        with warnings.catch_warnings():  # the parameters were checked (and warned about) already
            warnings.simplefilter("ignore")
            lib = FuzzyPSL(self._eps_given, dim=self._dim, **self._params())
        for name in self._contexts:
            lib.add_context(name)
        parent = self._parent.view() if len(self) else np.zeros(0, np.int64)
        idx = np.flatnonzero(keep)
        new_id = np.full(len(self), -1, dtype=np.int64)
        for h in idx.tolist():
            p = int(parent[h])
            new_id[h] = lib._add_hypothesis(None if p < 0 else int(new_id[p]), self._cond.data[h], self._head.data[h])
        k = len(self._contexts)
        lib._num[:idx.size, :k] = self._num[idx, :k]
        lib._den[:idx.size, :k] = self._den[idx, :k]
        lib._compiled = self._compiled
        return lib

    # ------------------------------------------------------------------ persistence
    def _params(self) -> dict[str, Any]:
        return {"alpha_hat": self.alpha_hat, "conjunction": self.conjunction,
                "match_floor": self.match_floor, "head_floor": self.head_floor, "saturation": self.saturation,
                "selection": self.selection, "strategy": self.strategy}

    def save(self, path: str | os.PathLike) -> None:
        """Write the library, its per-context statistics and parameters to one ``.npz`` file."""
        n, k = len(self), len(self._contexts)
        meta = {"params": self._params(), "contexts": list(self._contexts), "dim": self._dim,
                "eps_given": self._eps_given.tolist()}
        arrays = {}
        if self._dim is not None:
            arrays = {"parent": self._parent.view(), "cond": self._cond.view(),
                      "head": self._head.view(), "num": self._num[:n, :k], "den": self._den[:n, :k]}
        save_arrays(path, _FILE_KIND, _FILE_VERSION, meta, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "FuzzyPSL":
        """Read a library written by :meth:`save`."""
        from hpsl.errors import FileFormatError

        meta, arrays = load_arrays(path, _FILE_KIND, (_FILE_VERSION,),
                                   allowed=("parent", "cond", "head", "num", "den"))
        try:
            dim = meta["dim"]
            if dim is not None and (isinstance(dim, bool) or not isinstance(dim, int) or dim < 1
                                    or dim * 8 * 64 * 8 > load_cap()):
                raise FileFormatError(f"{path}: dim={dim!r} is not a whole number a library can hold")
            for name, kinds, ndim in (("parent", "iu", 1), ("cond", "f", 2), ("head", "f", 2), ("num", "f", 2),
                                      ("den", "f", 2)):
                if dim is not None and (arrays[name].dtype.kind not in kinds or arrays[name].ndim != ndim):
                    raise FileFormatError(f"{path}: array {name!r} must be {ndim}-D "
                                          f"{'integer' if kinds == 'iu' else 'float'}, got {arrays[name].ndim}-D "
                                          f"{arrays[name].dtype}")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                lib = cls(meta["eps_given"], dim=meta["dim"], **meta["params"])
            contexts = meta["contexts"]
            if not isinstance(contexts, list) or len(set(map(repr, contexts))) != len(contexts):
                raise FileFormatError(f"{path}: contexts {contexts!r} is not a list of distinct names")
            for name in contexts:
                lib.add_context(name)
            if meta["dim"] is not None:
                parent, cond, head = arrays["parent"], arrays["cond"], arrays["head"]
                num, den = arrays["num"], arrays["den"]
                n, k = parent.shape[0], len(meta["contexts"])
                if cond.shape != (n, meta["dim"]) or head.shape != cond.shape or num.shape != (n, k) \
                        or den.shape != (n, k):
                    raise FileFormatError(f"{path}: array shapes are inconsistent")
                for i in range(n):
                    p = int(parent[i])
                    if not -1 <= p < i:
                        raise FileFormatError(f"{path}: hypothesis {i} has invalid parent {p}")
                    lib._add_hypothesis(None if p < 0 else p, cond[i], head[i])
                for name, arr in (("cond", cond), ("head", head), ("num", num), ("den", den)):
                    if not np.all(np.isfinite(arr)):
                        raise FileFormatError(f"{path}: array {name!r} holds NaN or inf")
                if np.any(den < 0) or np.any(num < -1e-9) or np.any(num > den * (1 + 1e-9) + 1e-12):
                    raise FileFormatError(f"{path}: confidences outside 0 <= num <= den")
                lib._num[:n, :k] = num
                lib._den[:n, :k] = den
        except MALFORMED as exc:
            if isinstance(exc, FileFormatError):
                raise
            raise FileFormatError(f"{path}: malformed FuzzyPSL file ({type(exc).__name__}: {exc})") from exc
        return lib

    def __repr__(self) -> str:
        return (f"FuzzyPSL(dim={self._dim}, hypotheses={len(self)}, contexts={self.contexts}, "
                f"strategy={self.strategy!r}, conjunction={self.conjunction!r})")


class _HypothesisView(Sequence):
    """Lazy, read-only sequence of :class:`FuzzyHypothesis` records in creation order."""

    def __init__(self, library: FuzzyPSL):
        self._lib = library

    def __len__(self) -> int:
        return len(self._lib)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"hypothesis index {i} out of range for a library of {n}")
        i = i % n
        lib = self._lib
        conds = []
        j = i
        while j >= 0:  # own condition is the oldest; walk up to the root (the newest)
            conds.append(lib._cond.data[j])
            j = int(lib._parent.data[j])
        parent = int(lib._parent.data[i])
        return FuzzyHypothesis(i, np.array(conds), lib._head.data[i].copy(),
                               None if parent < 0 else parent, lib)
