"""One-file, pickle-free persistence: named numpy arrays plus a JSON header in an ``.npz``.

Writes are atomic (a temporary file in the same folder, flushed and renamed over the
target), so an interrupted save never destroys what was saved before. Loading uses
``allow_pickle=False``: it cannot execute code.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from hpsl.errors import FileFormatError

FORMAT = "hpsl"
_META = "__hpsl_meta__"


def save_arrays(path: str | os.PathLike, kind: str, version: int, meta: dict[str, Any],
                arrays: dict[str, np.ndarray]) -> Path:
    """Write ``arrays`` and the JSON-serialisable ``meta`` to ``path`` atomically.

    ``kind`` names what the file holds (e.g. ``"FuzzyPSL"``) and is checked on load.
    """
    path = Path(path)
    if _META in arrays:
        raise ValueError(f"array name {_META!r} is reserved")
    for name, arr in arrays.items():
        if np.asarray(arr).dtype == object:
            raise TypeError(f"array {name!r} has dtype object, which cannot be saved without pickle")
    header = {"format": FORMAT, "kind": kind, "version": version, "meta": meta}
    blob = np.frombuffer(json.dumps(header, allow_nan=False).encode("utf-8"), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **{_META: blob}, **{k: np.asarray(v) for k, v in arrays.items()})
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp creates the file for its owner only; give it the mode a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def load_arrays(path: str | os.PathLike, kind: str,
                versions: tuple[int, ...] = (1,)) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read a file written by :func:`save_arrays`; return ``(meta, arrays)``.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    FileFormatError
        The file is truncated or corrupt, not an hpsl file, holds another ``kind``,
        or has an unsupported version.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    try:
        npz_or_array = np.load(path, allow_pickle=False)
        if not isinstance(npz_or_array, np.lib.npyio.NpzFile):  # a bare .npy array
            raise FileFormatError(f"{path} is not an hpsl file (a single numpy array, not an archive)")
        with npz_or_array as npz:
            if _META not in npz.files:
                raise FileFormatError(f"{path} is not an hpsl file (no hpsl header)")
            header = json.loads(npz[_META].tobytes().decode("utf-8"))
            arrays = {name: npz[name] for name in npz.files if name != _META}
    except FileFormatError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, UnicodeDecodeError, KeyError) as exc:
        raise FileFormatError(f"{path} is truncated, corrupt or not an hpsl file: {exc}") from exc
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise FileFormatError(f"{path} is not an hpsl file (bad header)")
    if header.get("kind") != kind:
        raise FileFormatError(f"{path} holds a {header.get('kind')!r}, not a {kind!r}")
    if header.get("version") not in versions:
        raise FileFormatError(
            f"{path} has {kind} format version {header.get('version')!r}; supported: {versions}")
    return header.get("meta", {}), arrays
