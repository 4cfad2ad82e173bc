"""The rules of ``hpsl.psl._io`` one at a time: the mode a saved file gets, the clean-up of
killed saves' temporary files, what :func:`save_arrays` refuses and writes, and the
checks :func:`load_arrays` makes before it reads a byte of data.

Written for the mutants of ``_io.py`` that survived the rest of the suite (docs/testing.md):
each test fails when the rule it names is broken.
"""

from __future__ import annotations

import io
import json
import os
import re
import stat
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from hpsl.errors import FileFormatError
from hpsl.psl import _io
from hpsl.psl._io import MemoryFile, load_arrays, plain_file_mode, save_arrays, temp_next_to


@pytest.fixture
def umask():
    """Set the process umask for a test and put the old one back."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda value: os.umask(value)
    os.umask(old)


# ------------------------------------------------------------------ plain_file_mode
@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002, 0o077])
def test_plain_file_mode_is_0666_less_the_umask_without_touching_the_umask(umask, monkeypatch, mask):
    if not os.path.exists("/proc/self/status"):
        pytest.skip("no /proc/self/status here")
    umask(mask)

    def no_umask(_):  # the /proc path must not set the umask (not thread-safe)
        raise AssertionError("os.umask called although /proc/self/status gives the umask")

    monkeypatch.setattr(_io.os, "umask", no_umask)
    assert plain_file_mode() == 0o666 & ~mask


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002])
def test_plain_file_mode_without_proc_reads_the_umask_and_puts_it_back(umask, monkeypatch, mask):
    umask(mask)
    real_open = open

    def no_proc(name, *args, **kwargs):
        if str(name).startswith("/proc"):
            raise FileNotFoundError(name)
        return real_open(name, *args, **kwargs)

    monkeypatch.setattr(_io, "open", no_proc, raising=False)
    assert plain_file_mode() == 0o666 & ~mask
    assert os.umask(mask) == mask  # left as it was


def test_a_saved_file_gets_the_plain_mode(tmp_path, umask):
    umask(0o027)
    path = save_arrays(tmp_path / "a.npz", "Thing", 1, {}, {"x": np.arange(3)})
    assert stat.S_IMODE(path.stat().st_mode) == 0o640


# ------------------------------------------------------------------ temp_next_to
DEAD = None


def _dead_pid() -> int:
    """The pid of a child that has exited and been reaped (no process has it now)."""
    global DEAD
    if DEAD is None:
        child = subprocess.Popen([sys.executable, "-c", "pass"])
        child.wait()
        DEAD = child.pid
    try:
        os.kill(DEAD, 0)
    except ProcessLookupError:
        return DEAD
    pytest.skip("the exited child's pid was reused")


@pytest.fixture
def writer():
    """A running process: the writer of a temp file that is still in use."""
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    yield child
    child.kill()
    child.wait()


def _leftovers(folder: Path, age: float, alive: int) -> dict[str, Path]:
    """Candidate leftovers beside ``folder/lib.npz``; all but ``fresh`` are ``age`` seconds old."""
    dead = _dead_pid()
    names = {
        "other": f".other.npz.{dead}.aaa.tmp",        # another target's
        "word": ".lib.npz.notapid.bbb.tmp",            # no pid where the pid goes
        "bak": f".lib.npz.{dead}.ccc.bak",             # not a .tmp
        "upper": f".lib.npz.{dead}.ddd.TMP",           # not a .tmp either
        "huge": f".lib.npz.{10 ** 30}.eee.tmp",        # a pid os.kill cannot take
        "fresh": f".lib.npz.{dead}.fff.tmp",           # too recent to judge
        "alive": f".lib.npz.{alive}.ggg.tmp",          # its writer still runs
        "dead": f".lib.npz.{dead}.hhh.tmp",            # stale: removed
        "dead2": f".lib.npz.{dead}.iii.tmp",           # stale: removed
    }
    paths = {}
    past = time.time() - age
    for key, name in names.items():
        p = folder / name
        p.write_bytes(b"x")
        if key != "fresh":
            os.utime(p, (past, past))
        paths[key] = p
    return paths


def _in_order(monkeypatch, keys_first: list[Path]):
    """Make os.scandir list the given entries first, in that order (every kind of entry
    that is kept then comes before the stale ones, so a loop that stops early shows)."""
    real = os.scandir

    def ordered(folder):
        entries = list(real(folder))
        rank = {p.name: i for i, p in enumerate(keys_first)}
        return iter(sorted(entries, key=lambda e: rank.get(e.name, len(rank))))

    monkeypatch.setattr(_io.os, "scandir", ordered)


def test_stale_temp_files_of_the_same_target_are_removed_and_nothing_else(tmp_path, monkeypatch, writer):
    left = _leftovers(tmp_path, age=2 * _io.STALE_TEMP_S, alive=writer.pid)
    kept = ["other", "word", "bak", "upper", "huge", "fresh", "alive"]
    _in_order(monkeypatch, [left[k] for k in kept] + [left["dead"], left["dead2"]])
    fd, name = temp_next_to(tmp_path / "lib.npz")
    os.close(fd)
    assert not left["dead"].exists() and not left["dead2"].exists()
    assert all(left[k].exists() for k in kept)
    # the new one: beside the target, named .<target>.<this pid>.<random>.tmp
    new = Path(name)
    assert new.parent == tmp_path and new.exists()
    assert new.name.startswith(f".lib.npz.{os.getpid()}.") and new.name.endswith(".tmp")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([left[k].name for k in kept] + [new.name])


def test_a_live_writer_is_only_probed_not_signalled(tmp_path, writer):
    left = tmp_path / f".lib.npz.{writer.pid}.abc.tmp"
    left.write_bytes(b"x")
    past = time.time() - 2 * _io.STALE_TEMP_S
    os.utime(left, (past, past))
    fd, _ = temp_next_to(tmp_path / "lib.npz")
    os.close(fd)
    assert left.exists()
    with pytest.raises(subprocess.TimeoutExpired):  # still running: no signal reached it
        writer.wait(timeout=0.5)


def test_a_temp_file_exactly_stale_temp_s_old_is_stale(tmp_path, monkeypatch):
    now = 1_700_000_000.0
    dead = tmp_path / f".lib.npz.{_dead_pid()}.abc.tmp"
    younger = tmp_path / f".lib.npz.{_dead_pid()}.def.tmp"
    dead.write_bytes(b"x")
    younger.write_bytes(b"x")
    os.utime(dead, (now - _io.STALE_TEMP_S, now - _io.STALE_TEMP_S))
    os.utime(younger, (now - _io.STALE_TEMP_S + 0.5, now - _io.STALE_TEMP_S + 0.5))
    monkeypatch.setattr(time, "time", lambda: now)
    fd, name = temp_next_to(tmp_path / "lib.npz")
    os.close(fd)
    assert not dead.exists() and younger.exists()


def test_the_age_is_the_link_s_own_not_its_target_s(tmp_path):
    target = tmp_path / "old-target"
    target.write_bytes(b"x")
    past = time.time() - 10 * _io.STALE_TEMP_S
    os.utime(target, (past, past))
    link = tmp_path / f".lib.npz.{_dead_pid()}.abc.tmp"
    link.symlink_to(target)  # just made: too recent to judge, however old its target
    fd, _ = temp_next_to(tmp_path / "lib.npz")
    os.close(fd)
    assert link.is_symlink() and target.exists()


def test_an_unreadable_folder_listing_still_gives_a_temp_file(tmp_path, monkeypatch):
    def refused(folder):
        raise PermissionError(13, "Permission denied", str(folder))

    monkeypatch.setattr(_io.os, "scandir", refused)
    fd, name = temp_next_to(tmp_path / "lib.npz")
    os.close(fd)
    assert Path(name).parent == tmp_path and Path(name).name.startswith(f".lib.npz.{os.getpid()}.")


def test_a_leftover_that_cannot_be_removed_is_left(tmp_path, monkeypatch):
    dead = tmp_path / f".lib.npz.{_dead_pid()}.abc.tmp"
    dead.write_bytes(b"x")
    past = time.time() - 2 * _io.STALE_TEMP_S
    os.utime(dead, (past, past))
    real_unlink = os.unlink

    def busy(path, *args, **kwargs):
        if Path(path) == dead:
            raise PermissionError(13, "Permission denied", str(path))
        return real_unlink(path, *args, **kwargs)

    monkeypatch.setattr(_io.os, "unlink", busy)
    fd, name = temp_next_to(tmp_path / "lib.npz")
    os.close(fd)
    assert dead.exists() and Path(name).exists()


# ------------------------------------------------------------------ save_arrays
class _OtherPath:
    """An os.PathLike whose str() is not its path."""

    def __init__(self, path: Path):
        self.path = path

    def __fspath__(self) -> str:
        return str(self.path)

    def __str__(self) -> str:
        return "not-the-path"


def test_save_arrays_takes_any_path_like_and_makes_the_folders(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    target = tmp_path / "a" / "b" / "c" / "lib.npz"
    out = save_arrays(_OtherPath(target), "Thing", 3, {"k": [1, 2]}, {"x": np.arange(4)})
    assert out == target and target.exists() and not (tmp_path / "not-the-path").exists()
    meta, arrays = load_arrays(target, "Thing", versions=(3,))
    assert meta == {"k": [1, 2]} and arrays["x"].tolist() == [0, 1, 2, 3]
    assert sorted(p.name for p in target.parent.iterdir()) == ["lib.npz"]  # no temp file left


def test_save_arrays_writes_a_strict_json_header(tmp_path):
    path = save_arrays(tmp_path / "a.npz", "Thing", 2, {"v": 1.5, "s": "é"}, {})
    with zipfile.ZipFile(path) as zf:
        blob = np.load(io.BytesIO(zf.read(_io._META + ".npy")))
    assert blob.dtype == np.uint8
    header = json.loads(blob.tobytes().decode("utf-8"))
    assert header == {"format": "hpsl", "kind": "Thing", "version": 2, "meta": {"v": 1.5, "s": "é"}}
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValueError, match="JSON compliant"):
            save_arrays(tmp_path / "b.npz", "Thing", 1, {"v": bad}, {})
    assert not (tmp_path / "b.npz").exists()


def test_save_arrays_refuses_the_reserved_name_and_objects_with_their_messages(tmp_path):
    with pytest.raises(ValueError, match=re.escape(f"array name {_io._META!r} is reserved")):
        save_arrays(tmp_path / "a.npz", "Thing", 1, {}, {_io._META: np.zeros(1)})
    with pytest.raises(TypeError, match=re.escape("array 'o' has dtype object, which cannot be saved "
                                                  "without pickle")):
        save_arrays(tmp_path / "a.npz", "Thing", 1, {}, {"o": np.array([{}], dtype=object)})
    assert list(tmp_path.iterdir()) == []


def test_save_arrays_into_a_memory_file_writes_no_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    buf = MemoryFile(name="embedded")
    out = save_arrays(buf, "Thing", 1, {"a": 1}, {"x": np.arange(2)})
    assert out == Path("embedded") and list(tmp_path.iterdir()) == []
    meta, arrays = load_arrays(MemoryFile(buf.getvalue()), "Thing")
    assert meta == {"a": 1} and arrays["x"].tolist() == [0, 1]


# ------------------------------------------------------------------ load_arrays: allowed names
def test_allowed_names_as_a_pattern_a_callable_and_a_collection(tmp_path):
    path = save_arrays(tmp_path / "a.npz", "Thing", 1, {"n": 2}, {"w0": np.zeros(1), "w1": np.ones(1)})
    assert sorted(load_arrays(path, "Thing", allowed=re.compile(r"w\d"))[1]) == ["w0", "w1"]
    with pytest.raises(FileFormatError, match="stray member 'w1'"):
        load_arrays(path, "Thing", allowed=re.compile(r"w0"))
    with pytest.raises(FileFormatError, match="stray member 'w0'"):
        load_arrays(path, "Thing", allowed=re.compile(r"w"))  # matched in full, not as a prefix
    seen = []
    assert sorted(load_arrays(path, "Thing", allowed=lambda name, meta: seen.append((name, meta)) or True)[1]) \
        == ["w0", "w1"]
    assert sorted(seen) == [("w0", {"n": 2}), ("w1", {"n": 2})]
    with pytest.raises(FileFormatError, match="stray member 'w0'"):
        load_arrays(path, "Thing", allowed=lambda name, meta: 0)  # any falsy answer refuses
    with pytest.raises(FileFormatError, match="stray member 'w1', which a Thing file does not hold"):
        load_arrays(path, "Thing", allowed=("w0",))


# ------------------------------------------------------------------ load_arrays: each member's .npy header
def _header_member() -> bytes:
    header = {"format": "hpsl", "kind": "Thing", "version": 1, "meta": {}}
    out = io.BytesIO()
    np.save(out, np.frombuffer(json.dumps(header).encode(), dtype=np.uint8))
    return out.getvalue()


def _file(tmp_path: Path, member: bytes) -> Path:
    """An hpsl file of kind ``Thing`` whose one array ``x`` is the raw ``.npy`` bytes ``member``."""
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as zf:
        zf.writestr(_io._META + ".npy", _header_member())
        zf.writestr("x.npy", member)
    path = tmp_path / "f.npz"
    path.write_bytes(out.getvalue())
    return path


def _npy(text: str, data: bytes = b"", version: tuple[int, int] = (1, 0)) -> bytes:
    """A ``.npy`` member with the header text ``text`` (padded to nothing) and ``data``."""
    import struct

    size = struct.pack("<H" if version[0] == 1 else "<I", len(text))
    return b"\x93NUMPY" + bytes(version) + size + text.encode("latin1") + data


def test_a_version_2_npy_member_loads(tmp_path):
    buf = io.BytesIO()
    arr = np.arange(6.0).reshape(2, 3)
    np.lib.format.write_array(buf, arr, version=(2, 0))
    assert buf.getvalue()[6:8] == b"\x02\x00"
    loaded = load_arrays(_file(tmp_path, buf.getvalue()), "Thing")[1]["x"]
    np.testing.assert_array_equal(loaded, arr)


@pytest.mark.parametrize("version", [(1, 0), (2, 0)])
def test_an_npy_header_may_be_10000_characters_not_more(tmp_path, version):
    data = np.arange(3.0).tobytes()
    base = "{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }"
    at_limit = base + " " * (10000 - len(base) - 1) + "\n"
    assert len(at_limit) == 10000
    assert load_arrays(_file(tmp_path, _npy(at_limit, data, version)), "Thing")[1]["x"].tolist() == [0, 1, 2]
    over = " " + at_limit
    with pytest.raises(FileFormatError, match=r"array 'x' is not a valid \.npy array \(ValueError: Header info"):
        load_arrays(_file(tmp_path, _npy(over, data, version)), "Thing")


def test_an_unknown_npy_version_is_named(tmp_path):
    text = "{'descr': '<f8', 'fortran_order': False, 'shape': (0,), }\n"
    with pytest.raises(FileFormatError, match=re.escape("array 'x' is not a valid .npy array "
                                                        "(ValueError: unsupported .npy version (3, 0))")):
        load_arrays(_file(tmp_path, _npy(text, version=(3, 0))), "Thing")


@pytest.mark.parametrize("descr", ["<M8[s]", "<m8[s]", "|V8", "<U0", "|S0"])
def test_only_plain_numbers_and_text_of_at_least_one_byte_are_read(tmp_path, descr):
    text = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': (2,), }}\n"
    size = np.dtype(descr).itemsize * 2
    with pytest.raises(FileFormatError, match=re.escape(f"array 'x' has dtype {np.dtype(descr)}; only plain "
                                                        "numbers and text are allowed (never objects, which "
                                                        "would need pickle)")):
        load_arrays(_file(tmp_path, _npy(text, b"\0" * size)), "Thing")


@pytest.mark.parametrize("shape", ["(-1,)", "(2, -3)"])
def test_a_negative_dimension_is_an_invalid_shape(tmp_path, shape):
    text = f"{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}\n"
    with pytest.raises(FileFormatError, match=re.escape(f"array 'x' has an invalid shape {shape}")):
        load_arrays(_file(tmp_path, _npy(text)), "Thing")


# ------------------------------------------------------------------ load_arrays: the archive's directory
def _zip(tmp_path: Path, members: list[tuple[str, bytes]], method: int = zipfile.ZIP_STORED,
         flag_bits: int = 0, header: bool = True) -> Path:
    """An archive holding the hpsl header (when ``header``) and ``members``."""
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as zf:
        if header:
            zf.writestr(_io._META + ".npy", _header_member())
        for name, blob in members:
            info = zipfile.ZipInfo(name, (1980, 1, 1, 0, 0, 0))
            info.compress_type = method
            zf.writestr(info, blob)
            info.flag_bits |= flag_bits
    path = tmp_path / "z.npz"
    path.write_bytes(out.getvalue())
    return path


def _npy_of(arr) -> bytes:
    out = io.BytesIO()
    np.save(out, np.asarray(arr))
    return out.getvalue()


def test_a_file_of_a_folder_names_what_it_should_be(tmp_path):
    with pytest.raises(FileFormatError, match=re.escape(f"{tmp_path} is a directory, not a hpsl file")):
        load_arrays(tmp_path, "Thing")


def test_the_load_cap_of_a_memory_file_is_its_size(monkeypatch):
    buf = MemoryFile(name="embedded")
    save_arrays(buf, "Thing", 1, {}, {"x": np.arange(3)})
    data = buf.getvalue()
    size = len(data)
    monkeypatch.setenv("HPSL_MAX_LOAD_BYTES", str(size))
    again = MemoryFile(data, name="embedded")
    again.seek(0, 2)
    assert load_arrays(again, "Thing")[1]["x"].tolist() == [0, 1, 2]  # read from its start, wherever it stood
    monkeypatch.setenv("HPSL_MAX_LOAD_BYTES", str(size - 1))
    with pytest.raises(FileFormatError, match=re.escape(f"embedded holds {size} bytes, more than the load cap "
                                                        f"of {size - 1}")):
        load_arrays(MemoryFile(data, name="embedded"), "Thing")


def test_a_single_npy_array_in_memory_is_named_as_such():
    with pytest.raises(FileFormatError, match=re.escape("embedded is not an hpsl file (a single numpy array, "
                                                        "not an archive)")):
        load_arrays(MemoryFile(_npy_of(np.arange(3)), name="embedded"), "Thing")


def test_at_most_max_members(tmp_path, monkeypatch):
    monkeypatch.setattr(_io, "MAX_MEMBERS", 3)
    two = [("a.npy", _npy_of([1])), ("b.npy", _npy_of([2]))]
    assert sorted(load_arrays(_zip(tmp_path, two), "Thing")[1]) == ["a", "b"]
    with pytest.raises(FileFormatError, match=re.escape("z.npz holds 4 members; at most 3 are accepted")):
        load_arrays(_zip(tmp_path, two + [("c.npy", _npy_of([3]))]), "Thing")


def test_the_declared_sizes_of_all_members_add_up_to_the_cap(tmp_path, monkeypatch):
    # deflated zeros: the file is small, the arrays it declares are large
    members = [("a.npy", _npy_of(np.zeros(5000))), ("b.npy", _npy_of(np.zeros(3000)))]
    path = _zip(tmp_path, members, method=zipfile.ZIP_DEFLATED)
    with zipfile.ZipFile(path) as zf:
        total = sum(info.file_size for info in zf.infolist())
    assert path.stat().st_size < 8000 < total
    monkeypatch.setenv("HPSL_MAX_LOAD_BYTES", str(total))
    assert load_arrays(path, "Thing")[1]["a"].shape == (5000,)
    monkeypatch.setenv("HPSL_MAX_LOAD_BYTES", str(total - 1))
    with pytest.raises(FileFormatError, match=re.escape(f"declares more than {total - 1} bytes of arrays (the "
                                                        "load cap; set HPSL_MAX_LOAD_BYTES to raise it)")):
        load_arrays(path, "Thing")


def test_member_names_end_in_npy_and_are_at_most_1024_characters(tmp_path):
    longest = "a" * 1020 + ".npy"
    assert list(load_arrays(_zip(tmp_path, [(longest, _npy_of([1]))]), "Thing")[1]) == ["a" * 1020]
    for name in ("a" + longest, "x.txt", "x"):
        with pytest.raises(FileFormatError, match=re.escape(f"member {name!r} is not a .npy array")):
            load_arrays(_zip(tmp_path, [(name, _npy_of([1]))]), "Thing")


def test_an_encrypted_member_is_refused_and_other_flags_are_not(tmp_path):
    with pytest.raises(FileFormatError, match=re.escape("member 'a.npy' is encrypted")):
        load_arrays(_zip(tmp_path, [("a.npy", _npy_of([1]))], flag_bits=0x1), "Thing")
    # bit 1 (a compression option) means nothing for a stored member
    assert load_arrays(_zip(tmp_path, [("a.npy", _npy_of([1]))], flag_bits=0x2), "Thing")[1]["a"].tolist() == [1]


def test_only_stored_and_deflate_members_are_read(tmp_path):
    with pytest.raises(FileFormatError, match=re.escape("member 'a.npy' uses compression method 12; only stored "
                                                        "and deflate are accepted")):
        load_arrays(_zip(tmp_path, [("a.npy", _npy_of([1]))], method=zipfile.ZIP_BZIP2), "Thing")


def test_a_stored_member_must_declare_equal_sizes(tmp_path):
    path = _zip(tmp_path, [("a.npy", _npy_of(np.arange(4)))])
    data = bytearray(path.read_bytes())
    # the central directory entry of a.npy: its compressed size (offset 20) one less than its size
    at = data.rindex(b"PK\x01\x02")
    size = int.from_bytes(data[at + 24:at + 28], "little")
    data[at + 20:at + 24] = (size - 1).to_bytes(4, "little")
    path.write_bytes(bytes(data))
    with pytest.raises(FileFormatError, match=re.escape("member 'a.npy' declares sizes that do not fit the file")):
        load_arrays(path, "Thing")


def test_a_member_whose_data_does_not_fit_its_header_says_how_much_it_holds(tmp_path):
    text = "{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }\n"
    with pytest.raises(FileFormatError, match=re.escape("array 'x' declares shape (3,) of float64 (24 bytes) but "
                                                        "the member holds 16 bytes of data")):
        load_arrays(_file(tmp_path, _npy(text, b"\0" * 16)), "Thing")


# ------------------------------------------------------------------ load_arrays: the hpsl header
def _with_header(tmp_path: Path, blob: bytes, members: list[tuple[str, bytes]] = ()) -> Path:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as zf:
        zf.writestr(_io._META + ".npy", blob)
        for name, data in members:
            zf.writestr(name, data)
    path = tmp_path / "h.npz"
    path.write_bytes(out.getvalue())
    return path


def test_the_header_may_be_max_meta_bytes_not_more(tmp_path, monkeypatch):
    blob = _header_member()
    path = _with_header(tmp_path, blob)
    monkeypatch.setattr(_io, "MAX_META_BYTES", len(blob))
    assert load_arrays(path, "Thing") == ({}, {})
    monkeypatch.setattr(_io, "MAX_META_BYTES", len(blob) - 1)
    with pytest.raises(FileFormatError, match=re.escape(f"h.npz: the hpsl header is larger than {len(blob) - 1} "
                                                        "bytes")):
        load_arrays(path, "Thing")


@pytest.mark.parametrize("header", [
    lambda text: np.frombuffer(text, np.uint8).reshape(1, -1),          # bytes, but 2-D
    lambda text: np.frombuffer(text, np.uint8).astype(np.int16),        # 1-D, not bytes
])
def test_the_header_must_be_one_row_of_bytes(tmp_path, header):
    text = json.dumps({"format": "hpsl", "kind": "Thing", "version": 1, "meta": {}}).encode()
    with pytest.raises(FileFormatError, match=re.escape("h.npz is not an hpsl file (the header is not bytes)")):
        load_arrays(_with_header(tmp_path, _npy_of(header(text))), "Thing")


def test_a_header_without_meta_gives_an_empty_meta(tmp_path):
    text = json.dumps({"format": "hpsl", "kind": "Thing", "version": 1}).encode()
    path = _with_header(tmp_path, _npy_of(np.frombuffer(text, np.uint8)), [("x.npy", _npy_of([1, 2]))])
    meta, arrays = load_arrays(path, "Thing", allowed=lambda name, meta: isinstance(meta, dict))
    assert meta == {} and arrays["x"].tolist() == [1, 2]


def test_a_corrupt_member_is_named_with_the_error(tmp_path):
    arr = np.random.default_rng(0).random(20000)  # larger than one read: the CRC is checked in the data
    path = _with_header(tmp_path, _header_member(), [("a.npy", _npy_of(arr))])
    data = bytearray(path.read_bytes())
    data[data.rindex(b"PK\x01\x02") - 2000] ^= 1
    path.write_bytes(bytes(data))
    with pytest.raises(FileFormatError, match=re.escape("h.npz is truncated, corrupt or not an hpsl file: "
                                                        "BadZipFile: Bad CRC-32 for file 'a.npy'")):
        load_arrays(path, "Thing")


def test_a_fortran_ordered_array_loads_with_its_shape_and_values(tmp_path):
    arr = np.asfortranarray(np.arange(24.0).reshape(2, 3, 4))
    buf = io.BytesIO()
    np.lib.format.write_array(buf, arr)
    assert b"'fortran_order': True" in buf.getvalue()[:128]
    loaded = load_arrays(_file(tmp_path, buf.getvalue()), "Thing")[1]["x"]
    assert loaded.shape == (2, 3, 4)
    np.testing.assert_array_equal(loaded, arr)


def test_a_member_whose_data_ends_early_is_truncated(tmp_path):
    # a deflated member that declares the size its .npy header needs, but whose stream
    # (with a matching CRC) ends 16 bytes early: zipfile itself does not notice
    full = _npy_of(np.arange(8.0))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as zf:
        zf.writestr(_io._META + ".npy", _header_member())
        zf.writestr("x.npy", full[:-16], compress_type=zipfile.ZIP_DEFLATED)
    data = bytearray(out.getvalue())
    short = (len(full) - 16).to_bytes(4, "little")
    for sig, at in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):   # local header, central directory
        pos = data.rindex(sig)
        assert data[pos + at:pos + at + 4] == short
        data[pos + at:pos + at + 4] = len(full).to_bytes(4, "little")
    path = tmp_path / "t.npz"
    path.write_bytes(bytes(data))
    with pytest.raises(FileFormatError, match=re.escape("t.npz: array 'x' is truncated")):
        load_arrays(path, "Thing")
