"""What a learner predicted while it learned one demonstration."""

from __future__ import annotations

import attrs
import numpy as np


@attrs.frozen(eq=False)
class LearningTrace:
    """Trace of one :meth:`FuzzyPSL.learn` pass.

    ``predictions[t]`` is the event predicted for ``events[t + 1]`` *before* learning from
    it (``None`` where nothing matched); ``trust[t]`` its trust.
    """

    predictions: list = attrs.field(repr=False)
    trust: np.ndarray = attrs.field(repr=False)
    created: int
    """Hypotheses added during this pass."""
    context: str

    @property
    def coverage(self) -> float:
        """Share of steps with a prediction (trust > 0)."""
        return float(np.mean(self.trust > 0)) if self.trust.size else 0.0

    def errors(self, events, eps) -> np.ndarray:
        """Per-step prediction error: max over dimensions of ``|ê - e| / eps`` (NaN where no prediction)."""
        ev = np.asarray(events, dtype=np.float64)
        inv = 1.0 / np.broadcast_to(np.asarray(eps, dtype=np.float64), (ev.shape[1],))
        out = np.full(len(self.predictions), np.nan)
        for t, p in enumerate(self.predictions):
            if p is not None:
                out[t] = float(np.max(np.abs(p - ev[t + 1]) * inv))
        return out
