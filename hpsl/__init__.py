"""hpsl — hierarchical Predictive Sequence Learning.

The public names of the subpackages are available here, imported on first use so that
``import hpsl`` stays light and never pulls in dartpy or rerun (the DART world and the
rerun sink import them only when they are used).

>>> import hpsl
>>> psl = hpsl.FuzzyPSL(0.5)
"""

from __future__ import annotations

import importlib
from typing import Any

from hpsl.errors import DependencyNotInstalled, FileFormatError, HpslError

__version__ = "0.1.0"

# public name -> module that defines it
_EXPORTS = {
    **dict.fromkeys(("DiscretePSL", "FuzzyPSL", "LearningTrace", "bayes_responsibility",
                     "bayesian_responsibilities", "psle_responsibilities", "pslh_responsibilities",
                     "recognition_error", "template"), "hpsl.psl"),
    **dict.fromkeys(("Stack", "Replay", "RunResult"), "hpsl.stack"),
    **dict.fromkeys(("Session", "SessionError", "Tick"), "hpsl.session"),
    **dict.fromkeys(("Bus", "Topic", "Message", "WiringError"), "hpsl.bus"),
    **dict.fromkeys(("ObservationLayer", "ObservationParams", "BayesianContextLayer", "ContextParams",
                     "PSLContextLayer", "PSLContextParams", "OrderLayer", "OrderParams", "LayerBase"), "hpsl.layers"),
    **dict.fromkeys(("PSLInverse", "NearestNeighbourInverse", "ForwardModule", "ReactiveFallback",
                     "TrustArbiter", "default_modules"), "hpsl.modules"),
    **dict.fromkeys(("EventLayout", "Environment", "KompaiLike", "KheperaLike"), "hpsl.robots"),
    **dict.fromkeys(("WorldDescription", "FakeWorld", "apartment", "corridor", "room"), "hpsl.worlds"),
    **dict.fromkeys(("Teacher", "apartment_behaviors", "apartment_routines", "corridor_tasks"), "hpsl.teacher"),
    **dict.fromkeys(("Demonstration", "save_demonstrations", "load_demonstrations"), "hpsl.demos"),
    "RerunSink": "hpsl.viz",
    "check_contract": "hpsl.testing",
}

__all__ = ["DependencyNotInstalled", "FileFormatError", "HpslError", "__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'hpsl' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
