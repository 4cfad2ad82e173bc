"""Hostile files: every loader refuses them with a FileFormatError naming the file and the problem.

The fuzz tests here are seeded and bounded (a few hundred mutants per loader);
``tools/fuzz_loaders.py`` runs the same mutations at larger counts and prints a table.
"""

from __future__ import annotations

import io
import json
import os
import struct
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from hpsl._files import loads_json, read_bytes
from hpsl._mutate import _npy, _read_npz, _write_npz, mutants
from hpsl.demos import Demonstration, load_demonstrations, save_demonstrations
from hpsl.errors import FileFormatError
from hpsl.layers import BayesianContextLayer, ObservationLayer, ObservationParams, PSLContextLayer
from hpsl.psl import ArbitratedPSL, DiscretePSL, FuzzyPSL
from hpsl.robots import KompaiLike
from hpsl.stack import Replay, Stack
from hpsl.testing import rotation_demonstrations, rotation_events
from hpsl.worlds import WorldDescription, WorldDescriptionError, room

sys.path.insert(0, str(Path(__file__).parent))


# ------------------------------------------------------------------ helpers
def _rebuild(path: Path, header: dict, arrays: dict, out: Path | None = None, text: str | None = None) -> Path:
    """Write an .npz with ``header`` (or raw JSON ``text``) and ``arrays``, as a hand-edited file would be."""
    blob = (text if text is not None else json.dumps(header)).encode()
    members = [("__hpsl_meta__.npy", _npy(np.frombuffer(blob, dtype=np.uint8)))]
    members += [(f"{k}.npy", _npy(v)) for k, v in arrays.items()]
    out = out or path.with_name("edited.npz")
    out.write_bytes(_write_npz(members))
    return out


def _parts(path: Path) -> tuple[dict, dict]:
    return _read_npz(path.read_bytes())


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    """One small valid file per .npz loader: name -> (path, load)."""
    folder = tmp_path_factory.mktemp("samples")
    rng = np.random.default_rng(0)
    fuzzy = FuzzyPSL(0.3)
    fuzzy.learn(rng.normal(size=(30, 2)), context="a")
    fuzzy.learn(rng.normal(size=(20, 2)), context="b")
    seq = list("abcabdabcabd" * 3)
    discrete, arbitrated = DiscretePSL(), ArbitratedPSL()
    discrete.learn(seq)
    arbitrated.learn(seq)
    stack = Stack([ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer(),
                   PSLContextLayer(period=5)]).train(rotation_demonstrations(20))
    out = {}
    for name, obj, load in (("FuzzyPSL", fuzzy, FuzzyPSL.load), ("DiscretePSL", discrete, DiscretePSL.load),
                            ("ArbitratedPSL", arbitrated, ArbitratedPSL.load), ("Stack", stack, Stack.load)):
        obj.save(folder / f"{name}.npz")
        out[name] = (folder / f"{name}.npz", load)
    layout = KompaiLike().layout
    demos = [Demonstration("a", rng.normal(size=(5, layout.dim)), layout, 20.0),
             Demonstration("b", rng.normal(size=(4, layout.dim)), layout, 10.0, step_labels=list("wxyz"))]
    save_demonstrations(folder / "demos.npz", demos)
    out["Demonstrations"] = (folder / "demos.npz", load_demonstrations)
    return out


# ------------------------------------------------------------------ fuzz: every .npz loader
@pytest.mark.parametrize("name", ["FuzzyPSL", "DiscretePSL", "ArbitratedPSL", "Stack", "Demonstrations"])
def test_npz_loaders_survive_a_seeded_fuzz(samples, tmp_path, name):
    path, load = samples[name]
    original = path.read_bytes()
    target = tmp_path / "mutant.npz"
    outcomes = {"loaded": 0, "refused": 0}
    escaped = []
    for i, (family, data) in enumerate(mutants(original, 120, seed=12)):
        target.write_bytes(data)
        try:
            load(target)
            outcomes["loaded"] += 1
        except FileFormatError as exc:
            assert str(target) in str(exc), f"mutant {i}: the message does not name the file: {exc}"
            outcomes["refused"] += 1
        except Exception as exc:  # noqa: BLE001 - what the fuzz looks for
            escaped.append(f"mutant {i} ({family}): {type(exc).__name__}: {exc}"[:300])
    assert not escaped, "\n".join(escaped)
    assert outcomes["refused"] > 60  # the mutations do damage; most files must be refused


# ------------------------------------------------------------------ finding 3: odd exceptions
def test_a_member_that_is_not_npy_is_refused(samples, tmp_path):
    path, _ = samples["FuzzyPSL"]
    raw = {}
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            raw[info.filename] = zf.read(info)
    raw["cond.npy"] = b"plain text, no numpy magic"
    bad = tmp_path / "bad.npz"
    bad.write_bytes(_write_npz(list(raw.items())))
    with pytest.raises(FileFormatError, match=r"array 'cond' is not a valid \.npy array"):
        FuzzyPSL.load(bad)


def test_a_header_nested_100000_deep_is_refused(samples):
    path, _ = samples["DiscretePSL"]
    _, arrays = _parts(path)
    bad = _rebuild(path, {}, arrays, text="[" * 100_000 + "]" * 100_000)
    with pytest.raises(FileFormatError, match="nested deeper than 64 levels"):
        DiscretePSL.load(bad)


@pytest.mark.parametrize("literal", ["1e400", "Infinity", "NaN", "9" * 400])
def test_non_finite_or_huge_numbers_in_a_header_are_refused(samples, literal):
    path, _ = samples["Demonstrations"]
    header, arrays = _parts(path)
    text = json.dumps(header).replace('"rate": 20.0', f'"rate": {literal}', 1)
    assert literal in text
    with pytest.raises(FileFormatError, match="JSON (number|holds|integer)"):
        load_demonstrations(_rebuild(path, header, arrays, text=text))


def test_fuzzy_dim_of_10_to_the_12_and_odd_parents_are_refused(samples):
    path, _ = samples["FuzzyPSL"]
    header, arrays = _parts(path)
    huge = json.loads(json.dumps(header))
    huge["meta"]["dim"] = 10 ** 12
    empty = {k: v[:0] for k, v in arrays.items()}
    with pytest.raises(FileFormatError, match=r"dim=1000000000000 is not a whole number"):
        FuzzyPSL.load(_rebuild(path, huge, empty))
    with pytest.raises(FileFormatError, match=r"array 'parent' must be 1-D integer, got 0-D"):
        FuzzyPSL.load(_rebuild(path, header, {**arrays, "parent": np.array(3)}))
    parent = arrays["parent"].astype(float)
    parent[3] = np.inf
    with pytest.raises(FileFormatError, match=r"array 'parent' must be 1-D integer, got 1-D float64"):
        FuzzyPSL.load(_rebuild(path, header, {**arrays, "parent": parent}))


def test_version_true_is_not_version_1(samples):
    path, _ = samples["ArbitratedPSL"]
    header, arrays = _parts(path)
    header["version"] = True
    with pytest.raises(FileFormatError, match="format version True"):
        ArbitratedPSL.load(_rebuild(path, header, arrays))


def _set_method(data: bytes, method: int) -> bytes:
    """Patch the compression method of every member (local headers and central directory)."""
    buf = bytearray(data)
    for sig, offset in ((b"PK\x03\x04", 8), (b"PK\x01\x02", 10)):
        i = buf.find(sig)
        while i >= 0:
            buf[i + offset:i + offset + 2] = struct.pack("<H", method)
            i = buf.find(sig, i + 4)
    return bytes(buf)


@pytest.mark.parametrize("method", [99, zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA])
def test_unsupported_compression_is_refused_before_reading(samples, tmp_path, method):
    path, _ = samples["DiscretePSL"]
    bad = tmp_path / "m.npz"
    bad.write_bytes(_set_method(path.read_bytes(), method))
    with pytest.raises(FileFormatError, match=f"compression method {method}"):
        DiscretePSL.load(bad)


# ------------------------------------------------------------------ finding 4: zip bombs
def test_a_stray_member_is_refused_before_it_is_read(samples, tmp_path, monkeypatch):
    path, _ = samples["DiscretePSL"]
    header, arrays = _parts(path)
    # 100 MB of zeros deflates to ~100 kB: a small file that would cost 100 MB to read
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("__hpsl_meta__.npy", _npy(np.frombuffer(json.dumps(header).encode(), np.uint8)))
        for k, v in arrays.items():
            zf.writestr(f"{k}.npy", _npy(v))
        with zf.open("stray.npy", "w", force_zip64=True) as fh:
            fh.write(b"\x93NUMPY")
            chunk = bytes(1 << 20)
            for _ in range(100):
                fh.write(chunk)
    bad = tmp_path / "bomb.npz"
    bad.write_bytes(out.getvalue())
    assert bad.stat().st_size < 2_000_000
    read = []
    real_open = zipfile.ZipFile.open
    monkeypatch.setattr(zipfile.ZipFile, "open",
                        lambda self, name, *a, **k: read.append(getattr(name, "filename", name))
                        or real_open(self, name, *a, **k))
    with pytest.raises(FileFormatError, match="stray member 'stray'"):
        DiscretePSL.load(bad)
    assert "stray.npy" not in read  # refused from the directory, never decompressed


def test_declared_sizes_are_checked_against_the_cap_before_reading(samples, tmp_path, monkeypatch):
    path, _ = samples["FuzzyPSL"]
    header, arrays = _parts(path)
    big = {**arrays, "cond": np.zeros((200_000, 2)), "head": np.zeros((200_000, 2))}  # 6.4 MB declared
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("__hpsl_meta__.npy", _npy(np.frombuffer(json.dumps(header).encode(), np.uint8)))
        for k, v in big.items():
            zf.writestr(f"{k}.npy", _npy(v))
    bad = tmp_path / "big.npz"
    bad.write_bytes(out.getvalue())
    monkeypatch.setenv("HPSL_MAX_LOAD_BYTES", str(1_000_000))
    with pytest.raises(FileFormatError, match="declares more than 1000000 bytes of arrays"):
        FuzzyPSL.load(bad)


def test_an_npy_header_declaring_10_to_the_12_entries_is_refused_unread(samples, tmp_path):
    from hpsl._mutate import _fake_npy_header

    path, _ = samples["DiscretePSL"]
    header, arrays = _parts(path)
    members = [("__hpsl_meta__.npy", _npy(np.frombuffer(json.dumps(header).encode(), np.uint8)))]
    members += [(f"{k}.npy", _npy(v) if k != "hits" else _fake_npy_header((10 ** 12,), "<i8"))
                for k, v in arrays.items()]
    bad = tmp_path / "huge.npz"
    bad.write_bytes(_write_npz(members))
    t0 = time.perf_counter()
    with pytest.raises(FileFormatError, match=r"array 'hits' declares shape \(1000000000000,\)"):
        DiscretePSL.load(bad)
    assert time.perf_counter() - t0 < 5  # nothing near 8 TB was allocated (a generous bound, not a timing)


def test_duplicate_members_and_object_arrays_are_refused(samples, tmp_path):
    path, _ = samples["DiscretePSL"]
    header, arrays = _parts(path)
    members = [("__hpsl_meta__.npy", _npy(np.frombuffer(json.dumps(header).encode(), np.uint8)))]
    members += [(f"{k}.npy", _npy(v)) for k, v in arrays.items()]
    bad = tmp_path / "dup.npz"
    bad.write_bytes(_write_npz(members + [members[1]]))
    with pytest.raises(FileFormatError, match="appears twice"):
        DiscretePSL.load(bad)
    pickled = io.BytesIO()
    np.save(pickled, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    bad.write_bytes(_write_npz([(n, pickled.getvalue() if n == "hits.npy" else b) for n, b in members]))
    with pytest.raises(FileFormatError, match="dtype object; only plain numbers and text"):
        DiscretePSL.load(bad)


def test_the_cap_can_be_set_in_the_environment(monkeypatch, samples):
    path, load = samples["FuzzyPSL"]
    monkeypatch.setenv("HPSL_MAX_LOAD_BYTES", "100")
    with pytest.raises(FileFormatError, match="more than the 100 bytes"):
        load(path)
    monkeypatch.setenv("HPSL_MAX_LOAD_BYTES", "lots")
    with pytest.raises(ValueError, match="HPSL_MAX_LOAD_BYTES='lots' must be a whole number"):
        load(path)


# ------------------------------------------------------------------ finding 5: Stack.load checks everything
@pytest.fixture(scope="module")
def robot_stack(tmp_path_factory):
    from test_stack import SPIN_START, WANDER_START, spin, wander

    from hpsl.modules import NearestNeighbourInverse, default_modules
    from hpsl.testing import record_demonstration
    from hpsl.worlds import FakeWorld

    demos = [record_demonstration(FakeWorld(room(), seed=1), wander, 60, "wander", seed=1, start=WANDER_START),
             record_demonstration(FakeWorld(room(), seed=2), spin, 40, "spin", seed=2, start=SPIN_START)]
    stack = Stack([ObservationLayer(), BayesianContextLayer()],
                  [NearestNeighbourInverse(), *default_modules()[1:]]).train(demos)
    path = tmp_path_factory.mktemp("stack") / "stack.npz"
    stack.save(path)
    return path


def _edited_stack(path, edit_header=None, edit_arrays=None):
    header, arrays = _parts(path)
    if edit_header:
        edit_header(header["meta"])
    if edit_arrays:
        edit_arrays(arrays)
    return _rebuild(path, header, arrays)


def _drop(*keys):
    return lambda a: [a.pop(k) for k in keys]


def _contexts(names):
    return lambda m: m["nodes"]["context"]["meta"].__setitem__("contexts", names)


@pytest.mark.parametrize("edit_header, edit_arrays, message", [
    (None, _drop("observation.library"), "has eps but no library"),
    (None, _drop("observation.library", "observation.eps"), "holds no library"),
    (None, lambda a: a.__setitem__("observation.eps", np.full(22, np.nan)), "'observation.eps' holds NaN"),
    (None, lambda a: a.__setitem__("observation.eps", np.ones(3)), r"eps must be 22 finite positive widths"),
    (None, lambda a: a.__setitem__("observation.eps", -np.ones(22)), r"eps must be 22 finite positive widths"),
    (_contexts(["x", "y"]), None, r"knows contexts \['x', 'y'\], but 'observation' below it reports"),
    (_contexts(["wander"]), None, r"reports \['spin'\] too"),
    (_contexts(["wander", "wander"]), None, "distinct"),
    (None, lambda a: a.__setitem__("inverse.observations", np.full((98, 20), np.nan)), "holds NaN"),
    (None, lambda a: a.__setitem__("inverse.scale", np.ones(2)), "training pairs do not fit"),
    (None, lambda a: a.__setitem__("observation.library", a["observation.library"].astype(float)),
     "must be a 1-D uint8 array"),
    (None, lambda a: a.__setitem__("zzz.x", np.zeros(3)), "stray member 'zzz.x'"),
    (None, lambda a: a.__setitem__("context.extra", np.zeros(3)), r"holds arrays \['extra'\], its class keeps \[\]"),
    (lambda m: m["nodes"]["context"].__setitem__("trained", False), None, "marked untrained but"),
    (lambda m: m["nodes"]["arbiter"].__setitem__("trained", False), None, r"\['arbiter'\] are untrained"),
    (lambda m: m["nodes"]["inverse"]["meta"].__setitem__("n_action", True), None, "n_action must be a whole"),
    (lambda m: m["stack"]["modules"][2]["params"].__setitem__("cruise_speed", "fast"), None,
     r"modules\[2\] \('reactive-fallback'\) params"),
])
def test_stack_load_refuses_learned_state_that_would_fail_later(robot_stack, edit_header, edit_arrays, message):
    with pytest.raises(FileFormatError, match=message):
        Stack.load(_edited_stack(robot_stack, edit_header, edit_arrays))


def test_stack_load_refuses_nan_module_parameters(robot_stack):
    header, arrays = _parts(robot_stack)
    text = json.dumps(header).replace('"cruise_speed": 0.3', '"cruise_speed": NaN')
    with pytest.raises(FileFormatError, match="JSON holds NaN"):
        Stack.load(_rebuild(robot_stack, header, arrays, text=text))


def test_an_intact_stack_file_still_loads_and_runs_the_same(robot_stack):
    from hpsl.bus import messages_equal

    again = Stack.load(_edited_stack(robot_stack))  # rewritten by the test's own zip writer
    first = Stack.load(robot_stack)
    assert messages_equal(first.snapshot(), again.snapshot())


def test_a_three_layer_stack_round_trips(samples):
    path, _ = samples["Stack"]
    loaded = Stack.load(path)
    events = rotation_events(1, 20)
    fresh = Stack([ObservationLayer(ObservationParams(eps=0.3)), BayesianContextLayer(),
                   PSLContextLayer(period=5)]).train(rotation_demonstrations(20))
    np.testing.assert_array_equal(loaded.run(Replay(events), 20).responsibility["psl-context"],
                                  fresh.run(Replay(events), 20).responsibility["psl-context"])


# ------------------------------------------------------------------ finding 6: world JSON
def test_world_errors_are_file_format_errors():
    assert issubclass(WorldDescriptionError, FileFormatError) and issubclass(WorldDescriptionError, ValueError)


@pytest.mark.parametrize("content, message", [
    ("[" * 100_000 + "]" * 100_000, "nested deeper than 16 levels"),
    (json.dumps({**room().to_json(), "bounds": [int("9" * 400), 0, 1, 1]}), "integer with 400 digits"),
    (json.dumps({**room().to_json(), "bounds": [0, 0, 1, 1e300]}).replace("1e+300", "1e400"), "1e400 does not fit"),
    (json.dumps({**room().to_json(), "bounds": [0, 0, 1, 1e300]}).replace("1e+300", "NaN"), "holds NaN"),
    (json.dumps({**room().to_json(), "version": True}), r"world.version True is not supported"),
    (json.dumps({**room().to_json(), "version": 1.0}), r"world.version 1.0 is not supported"),
])
def test_hostile_world_json_is_refused(tmp_path, content, message):
    path = tmp_path / "w.json"
    path.write_text(content)
    with pytest.raises(WorldDescriptionError, match=message):
        WorldDescription.load(path)


def test_world_files_must_be_regular_and_small(tmp_path, monkeypatch):
    with pytest.raises(WorldDescriptionError, match="is a directory"):
        WorldDescription.load(tmp_path)
    if hasattr(os, "mkfifo"):
        fifo = tmp_path / "pipe.json"
        os.mkfifo(fifo)
        with pytest.raises(WorldDescriptionError, match=r"is a FIFO \(named pipe\)"):
            WorldDescription.load(fifo)  # refused at once: a FIFO with no writer would block forever
    if os.path.exists("/dev/zero"):
        with pytest.raises(WorldDescriptionError, match="is a device"):
            WorldDescription.load("/dev/zero")
    import hpsl.worlds.description as description

    monkeypatch.setattr(description, "MAX_FILE_BYTES", 1000)
    path = room().save(tmp_path / "room.json")
    with pytest.raises(WorldDescriptionError, match="more than the 1000 bytes"):
        WorldDescription.load(path)
    with pytest.raises(FileNotFoundError):
        WorldDescription.load(tmp_path / "missing.json")


def test_python_built_boxes_with_huge_ints_are_refused_cleanly():
    from hpsl.worlds import Box

    with pytest.raises(WorldDescriptionError, match="center must hold finite numbers"):
        Box("b", (10 ** 400, 0), (1, 1, 1))


# ------------------------------------------------------------------ the shared helpers
def test_loads_json_limits():
    assert loads_json('{"a": [1, 2.5, "[[["]}', "x") == {"a": [1, 2.5, "[[["]}
    assert loads_json("[" * 64 + "]" * 64, "x") == loads_json("[" * 64 + "]" * 64, "x")
    with pytest.raises(FileFormatError, match="x: JSON nested deeper than 64"):
        loads_json("[" * 65 + "]" * 65, "x")
    with pytest.raises(FileFormatError, match="x is not valid JSON"):
        loads_json("{", "x")
    with pytest.raises(FileFormatError, match="x is not UTF-8"):
        loads_json(b"\xff", "x")


def test_read_bytes_refuses_what_is_not_a_small_regular_file(tmp_path):
    path = tmp_path / "f"
    path.write_bytes(b"12345")
    assert read_bytes(path, 5) == b"12345"
    with pytest.raises(FileFormatError, match="more than the 4 bytes"):
        read_bytes(path, 4)


@pytest.mark.parametrize("value", [False, -3, 2.5, 1e300])
def test_arbitrated_pruned_total_must_be_a_count(samples, value):
    path, _ = samples["ArbitratedPSL"]
    header, arrays = _parts(path)
    header["meta"]["pruned_total"] = value
    with pytest.raises(FileFormatError, match="pruned_total must be a whole number"):
        ArbitratedPSL.load(_rebuild(path, header, arrays))
