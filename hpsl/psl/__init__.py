"""The PSL learners: pure numpy, no robot, no rerun.

- :class:`DiscretePSL` — discrete PSL over hashable events (SPEC section 2).
- :class:`FuzzyPSL` — fuzzy PSL with named contexts (SPEC section 3).
- :func:`bayes_responsibility` and the recognition tools (SPEC section 4).
"""

from hpsl.psl.discrete import DiscreteHypothesis, DiscretePSL, DiscreteTrace
from hpsl.psl.fuzzy import FuzzyHypothesis, FuzzyPrediction, FuzzyPSL
from hpsl.psl.recognition import (
    activation_profile,
    bayes_responsibility,
    bayesian_responsibilities,
    psle_responsibilities,
    pslh_responsibilities,
    recognition_error,
    template,
)
from hpsl.psl.trace import LearningTrace

__all__ = [
    "DiscreteHypothesis", "DiscretePSL", "DiscreteTrace",
    "FuzzyHypothesis", "FuzzyPrediction", "FuzzyPSL", "LearningTrace",
    "activation_profile", "bayes_responsibility", "bayesian_responsibilities",
    "psle_responsibilities", "pslh_responsibilities", "recognition_error", "template",
]
