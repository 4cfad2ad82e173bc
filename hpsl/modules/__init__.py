"""Forward and inverse modules, the reactive fallback and the arbiter (SPEC section 5).

Modules follow the layer contract of :mod:`hpsl.layers.base`.
"""

from hpsl.modules.arbiter import ArbiterParams, TrustArbiter
from hpsl.modules.cloning import CloningParams, NearestNeighbourInverse
from hpsl.modules.fallback import FallbackParams, ReactiveFallback
from hpsl.modules.forward import ForwardModule, ForwardParams
from hpsl.modules.gmr import GMRInverse, GMRParams
from hpsl.modules.inverse import InverseParams, PSLInverse
from hpsl.modules.seek import SeekParams, ViewSeeker

__all__ = [
    "ArbiterParams", "CloningParams", "FallbackParams", "ForwardModule", "ForwardParams", "GMRInverse",
    "GMRParams", "InverseParams",
    "NearestNeighbourInverse", "PSLInverse", "ReactiveFallback", "SeekParams", "TrustArbiter", "ViewSeeker",
    "default_modules",
]


def default_modules() -> list:
    """PSL inverse, view seeker, reactive fallback, trust arbiter and forward module, wired to the
    default names: the arbiter takes the inverse model's command when it is trusted, else the
    seeker's turn towards a familiar view when it has one, else the fallback's."""
    return [PSLInverse(), ViewSeeker(), ReactiveFallback(),
            TrustArbiter(candidates=("inverse/command", "seek/command", "fallback/command")), ForwardModule()]
