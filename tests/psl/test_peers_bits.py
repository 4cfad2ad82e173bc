"""The information bars of the peers module: symbol coding, order-0 entropy, PPMd's bits per symbol.

``symbol_codes`` and ``entropy_bits`` are checked against values worked out by hand.
``ppmd_bits_per_symbol``'s own logic (which orders it tries, how it turns a size into
bits per symbol, what it refuses) is checked with a stand-in for the optional ``pyppmd``
compressor whose output size is known; the real compressor, when installed, must also
give a bound above the order-0 entropy's floor for a deterministic cycle.
"""

from __future__ import annotations

import math
import sys
import types

import pytest

from hpsl.psl.peers import PPMD_ORDERS, entropy_bits, ppmd_bits_per_symbol, symbol_codes


def test_symbols_are_numbered_in_order_of_first_appearance():
    assert symbol_codes(["b", "a", "b", "c"]) == (bytes([0, 1, 0, 2]), 4, 3)
    # demonstrations are concatenated in order
    assert symbol_codes([["x", "y"], ["y", "z"]]) == (bytes([0, 1, 1, 2]), 4, 3)
    # a list of tuples is one stream of tuple events, not demonstrations
    assert symbol_codes([(1, 2), (1, 2), (3,)]) == (bytes([0, 0, 1]), 3, 2)
    assert symbol_codes(["only"]) == (b"\x00", 1, 1)
    with pytest.raises(ValueError, match="at least 1"):
        symbol_codes([])


def test_more_than_256_symbols_take_two_bytes_big_endian():
    data, n, k = symbol_codes(list(range(256)))
    assert (n, k, len(data)) == (256, 256, 256) and data[-1] == 255
    data, n, k = symbol_codes(list(range(257)) + [0])
    assert (n, k, len(data)) == (258, 257, 516)
    assert data[:4] == b"\x00\x00\x00\x01" and data[512:514] == b"\x01\x00" and data[-2:] == b"\x00\x00"


def test_more_than_65536_symbols_are_refused():
    assert symbol_codes(list(range(65536)))[2] == 65536
    with pytest.raises(ValueError, match="65537 distinct symbols"):
        symbol_codes(list(range(65537)))


def test_order0_entropy():
    assert entropy_bits(["a", "a", "a"]) == 0.0
    assert entropy_bits(list("abab")) == pytest.approx(1.0)
    assert entropy_bits(list("aaab")) == pytest.approx(-(0.75 * math.log2(0.75) + 0.25 * math.log2(0.25)))
    assert entropy_bits([list("ab"), list("cd")]) == pytest.approx(2.0)
    # two-byte codes are counted per symbol, not per byte: 300 equally frequent symbols
    assert entropy_bits(list(range(300)) * 2) == pytest.approx(math.log2(300))


@pytest.fixture
def fake_ppmd(monkeypatch):
    calls = []

    def compress(data, max_order, mem_size, variant):
        calls.append((max_order, mem_size, variant))
        # a size that is smallest at order 8 (10 bytes) and larger elsewhere
        return b"x" * (10 + abs(max_order - 8))

    monkeypatch.setitem(sys.modules, "pyppmd", types.SimpleNamespace(compress=compress))
    return calls


def test_ppmd_takes_the_best_order_and_counts_bits_per_symbol(fake_ppmd):
    seq = list("abcd") * 10  # 40 symbols
    bits, order = ppmd_bits_per_symbol(seq)
    assert order == 8 and bits == pytest.approx(8.0 * 10 / 40)
    assert [c[0] for c in fake_ppmd] == list(PPMD_ORDERS) == [2, 4, 8, 16, 32, 64]
    assert {c[1:] for c in fake_ppmd} == {(16 << 20, "H")}
    fake_ppmd.clear()
    bits, order = ppmd_bits_per_symbol(seq, orders=(2, 64))
    assert order == 2 and bits == pytest.approx(8.0 * 16 / 40)  # 16 bytes at 2, 66 at 64
    assert ppmd_bits_per_symbol(seq, orders=[64]) == (pytest.approx(8.0 * 66 / 40), 64)


@pytest.mark.parametrize("orders", [(), (1,), (65,), (2, True), (4.0,), (2, 0)])
def test_ppmd_refuses_orders_outside_2_to_64(fake_ppmd, orders):
    with pytest.raises(ValueError, match="orders must be ints in 2..64"):
        ppmd_bits_per_symbol(list("abab"), orders=orders)
    assert not fake_ppmd


def test_real_ppmd_on_a_cycle_is_far_below_the_order0_entropy():
    pytest.importorskip("pyppmd")
    seq = list("abcd") * 500
    bits, order = ppmd_bits_per_symbol(seq)
    assert order in PPMD_ORDERS
    assert 0 < bits < 0.25 * entropy_bits(seq)  # the cycle is predictable; order 0 says 2 bits


def test_entropy_at_the_one_and_two_byte_boundary():
    assert entropy_bits(list(range(256)) * 2) == pytest.approx(8.0)            # one byte each
    assert entropy_bits(list(range(257)) * 2) == pytest.approx(math.log2(257))  # two bytes each


def test_without_pyppmd_the_error_says_what_to_install(monkeypatch):
    from hpsl.errors import DependencyNotInstalled

    monkeypatch.setitem(sys.modules, "pyppmd", None)  # import pyppmd now raises ImportError
    with pytest.raises(DependencyNotInstalled,
                       match=r"'pyppmd' is needed for PPMd's bits per symbol .*pip install 'hpsl\[peers\]'"):
        ppmd_bits_per_symbol(list("abab"))
