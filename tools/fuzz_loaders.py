"""Fuzz every hpsl file loader with seeded mutants; print how each one ended.

    python tools/fuzz_loaders.py                 # 2,000 mutants per .npz loader, 1,000 per model format
    python tools/fuzz_loaders.py --npz 200 --xml 100 --seed 3
    python tools/fuzz_loaders.py --chains 1000,5000,10000   # dartpy on long chains, unchecked

Each mutant of a valid file (bit flips, truncations, field edits; see :mod:`hpsl._mutate`)
must load or raise :class:`hpsl.errors.FileFormatError`. The table counts, per loader:
``loaded`` (identical to the original or not), ``FileFormatError``, and ``other`` - any
other exception, a hang or a crash, which is a bug (listed below the table). The exit
status is 1 when there is any ``other``.
"""

from __future__ import annotations

import argparse
import collections
import sys
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

from hpsl._mutate import mutants, xml_chain, xml_mutant
from hpsl.errors import FileFormatError


def npz_samples(folder: Path) -> dict:
    """One small valid file per .npz loader: name -> (path, load function)."""
    from hpsl.demos import load_demonstrations, save_demonstrations
    from hpsl.layers import BayesianContextLayer, ObservationLayer, ObservationParams, PSLContextLayer
    from hpsl.psl import ArbitratedPSL, DiscretePSL, FuzzyPSL
    from hpsl.stack import Stack
    from hpsl.testing import record_demonstration, rotation_demonstrations, rotation_events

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
        path = folder / f"{name}.npz"
        obj.save(path)
        out[name] = (path, load)
    path = folder / "demos.npz"
    save_demonstrations(path, [d for d in _demos()])
    out["Demonstrations"] = (path, load_demonstrations)
    return out


def _demos():
    from hpsl.demos import Demonstration
    from hpsl.robots import KompaiLike

    layout = KompaiLike().layout
    rng = np.random.default_rng(1)
    return [Demonstration("a", rng.normal(size=(5, layout.dim)), layout, 20.0),
            Demonstration("b", rng.normal(size=(4, layout.dim)), layout, 10.0, step_labels=list("wxyz")),
            Demonstration("c", rng.normal(size=(3, layout.dim)), layout, 20.0, poses=rng.normal(size=(3, 3)),
                          timestamps=[0.0, 0.05, 0.1], world="apartment", start="2", start_pose=(1.0, 2.0, 0.5),
                          seed=7, spawn_key=(1,))]


def fuzz_one(load, original: bytes, path: Path, n: int, seed: int, structural, problems: list,
             name: str, verbose: bool = False) -> collections.Counter:
    counts: collections.Counter = collections.Counter()
    for i, (family, data) in enumerate(mutants(original, n, seed, structural)):
        path.write_bytes(data)
        try:
            load(path)
            counts["loaded"] += 1
        except FileFormatError as exc:
            counts["FileFormatError"] += 1
            text = str(exc)
            if "dartpy crashed" in text:
                counts["crash caught"] += 1
            elif "did not finish" in text:
                counts["timeout caught"] += 1
            elif "dartpy" in text:
                counts["dartpy refused"] += 1
            if verbose:
                print(f"{name} mutant {i} ({family}): {text[:300]}")
        except Exception as exc:  # noqa: BLE001 - this is what the fuzz looks for
            counts["other"] += 1
            problems.append(f"{name} mutant {i} ({family}): {type(exc).__name__}: {exc}"[:400]
                            + "\n" + "".join(traceback.format_exc(limit=-3)))
    return counts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--npz", type=int, default=2000, help="mutants per .npz loader")
    parser.add_argument("--xml", type=int, default=1000, help="mutants per model format (URDF, SDF, .skel)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", default=None, help="run only the loaders whose name contains this")
    parser.add_argument("--verbose", action="store_true", help="print every refusal's message")
    parser.add_argument("--chains", default=None, metavar="N,N,...",
                        help="instead: time dartpy (in its separate process, without the checks) on URDF and "
                             ".skel chains of N links, the measurement behind the 1,000-link cap")
    args = parser.parse_args(argv)
    if args.chains:
        return chains([int(n) for n in args.chains.split(",")])
    problems: list[str] = []
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        loaders = dict(npz_samples(folder)) if args.npz else {}
        if args.xml:
            loaders.update(xml_samples(folder))
        for name, (path, load) in loaders.items():
            if args.only and args.only not in name:
                continue
            original = path.read_bytes()
            xml = path.suffix != ".npz"
            n = args.xml if xml else args.npz
            t0 = time.perf_counter()
            counts = fuzz_one(load, original, folder / f"mutant{path.suffix}", n, args.seed,
                              xml_mutant if xml else _npz_structural(), problems, name, args.verbose)
            rows.append((name, n, counts, time.perf_counter() - t0))
    print(f"{'loader':<16}{'mutants':>8}{'loaded':>8}{'FileFormatError':>17}{'of which: dartpy':>18}"
          f"{'crash':>7}{'timeout':>9}{'other':>7}{'seconds':>9}")
    for name, n, c, dt in rows:
        dart = c["dartpy refused"] + c["crash caught"] + c["timeout caught"]
        print(f"{name:<16}{n:>8}{c['loaded']:>8}{c['FileFormatError']:>17}{dart:>18}{c['crash caught']:>7}"
              f"{c['timeout caught']:>9}{c['other']:>7}{dt:>9.1f}")
    print("\nFileFormatError counts every clean refusal; 'of which: dartpy' are those dartpy itself "
          "reported\n(in its separate process): 'crash' a crash (e.g. SIGSEGV) and 'timeout' a parse "
          "killed after the time limit,\nboth caught without harm to this process. 'other' is any other "
          "outcome (a bug).")
    for p in problems[:30]:
        print("\n" + p)
    return 1 if problems else 0


def chains(sizes: list[int]) -> int:
    """Time dartpy on chain models of each size, bypassing the checks (which cap at 1,000 links)."""
    from hpsl.worlds._model_child import parse_isolated
    from hpsl.worlds.description import WorldDescriptionError

    print(f"{'format':<8}{'links':>8}{'seconds':>9}  outcome")
    for kind in ("urdf", "skel"):
        for n in sizes:
            t0 = time.perf_counter()
            try:
                reply = parse_isolated(xml_chain(kind, n), "." + kind, f"chain-{n}.{kind}")
                outcome = f"parsed, {len(reply['shapes'])} shapes"
            except WorldDescriptionError as exc:
                outcome = str(exc).split(": ", 1)[1][:100]
            print(f"{kind:<8}{n:>8}{time.perf_counter() - t0:>9.1f}  {outcome}")
    return 0


def _npz_structural():
    from hpsl._mutate import npz_mutant

    return npz_mutant


def xml_samples(folder: Path) -> dict:
    """The model files: name -> (path, description_from_file)."""
    try:
        from hpsl.worlds.dart import description_from_file
    except ImportError:  # pragma: no cover
        return {}
    from hpsl.worlds.validate import SAMPLES

    out = {}
    for suffix, text in SAMPLES.items():
        path = folder / f"model{suffix}"
        path.write_text(text)
        out[f"model{suffix}"] = (path, lambda p: description_from_file(p, ignore_other_shapes=True))
    return out


if __name__ == "__main__":
    sys.exit(main())
