"""hpsl — hierarchical Predictive Sequence Learning.

The PSL core (:mod:`hpsl.psl`) is pure numpy; the DART worlds and the rerun sink
import their heavy dependencies only when used.
"""

from hpsl.errors import DependencyNotInstalled, FileFormatError, HpslError

__version__ = "0.1.0"

__all__ = ["DependencyNotInstalled", "FileFormatError", "HpslError", "__version__"]
