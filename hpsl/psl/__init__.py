"""The PSL learners: pure numpy, no robot, no rerun.

- :class:`DiscretePSL` — discrete PSL over hashable events (SPEC section 2).
- :class:`FuzzyPSL` — fuzzy PSL with named contexts (SPEC section 3).
- :func:`bayes_responsibility` and the recognition tools (SPEC section 4).
"""

from hpsl.psl.arbitrated import ArbitratedPSL
from hpsl.psl.discrete import DiscreteHypothesis, DiscretePSL, DiscreteTrace
from hpsl.psl.fuzzy import FuzzyHypothesis, FuzzyPrediction, FuzzyPSL
from hpsl.psl.recognition import (
    SwitchingRecognizer,
    activation_profile,
    bayes_responsibility,
    bayesian_responsibilities,
    duration_hazards,
    evidence_lags,
    fuzzy_likelihoods,
    predictive_likelihoods,
    psle_responsibilities,
    pslh_responsibilities,
    recognition_error,
    segment_responsibilities,
    segment_step,
    smoothed_responsibilities,
    switch_lags,
    switching_recognition,
    switching_responsibilities,
    template,
)
from hpsl.psl.peers import BackoffMarkov
from hpsl.psl.trace import LearningTrace

__all__ = [
    "ArbitratedPSL", "BackoffMarkov", "DiscreteHypothesis", "DiscretePSL", "DiscreteTrace",
    "FuzzyHypothesis", "FuzzyPrediction", "FuzzyPSL", "LearningTrace",
    "activation_profile", "bayes_responsibility", "bayesian_responsibilities",
    "psle_responsibilities", "pslh_responsibilities", "recognition_error", "template",
    "fuzzy_likelihoods", "predictive_likelihoods", "switch_lags", "switching_recognition",
    "switching_responsibilities", "SwitchingRecognizer", "duration_hazards", "evidence_lags", "segment_responsibilities", "segment_step",
    "smoothed_responsibilities",
]
