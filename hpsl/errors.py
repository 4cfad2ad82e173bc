"""Exceptions shared across hpsl, and the guard for optional heavy dependencies."""

from __future__ import annotations

import importlib
from types import ModuleType


class HpslError(Exception):
    """Base class of every error hpsl raises on purpose."""


class FileFormatError(HpslError, ValueError):
    """A file is truncated, corrupt, of another kind, or not an hpsl file at all."""


class DependencyNotInstalled(HpslError, ImportError):
    """An optional heavy dependency (dartpy, rerun) is needed but cannot be imported."""


def require(module: str, package: str | None = None, purpose: str = "") -> ModuleType:
    """Import ``module`` or raise :class:`DependencyNotInstalled` saying what to install.

    Parameters
    ----------
    module
        The importable name, e.g. ``"dartpy"`` or ``"rerun"``.
    package
        The name to give to ``pip install`` when it differs (``"rerun-sdk"``).
    purpose
        What the caller wanted to do, for the message.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - depends on the environment
        what = f" for {purpose}" if purpose else ""
        raise DependencyNotInstalled(
            f"{module!r} is needed{what} but cannot be imported ({exc}); "
            f"install it with: pip install {package or module}"
        ) from exc
