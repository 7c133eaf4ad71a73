"""The counter-based generator (dftc.engine.noise): Philox4x64-10 against numpy's Philox and the
Random123 known answers, statistical bounds of its uniforms and normals, independence of
streams that differ in one key field, and determinism."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from scipy import stats

from dftc.engine.noise import normal, normals, philox4x64, to_unit, uniform, uniforms

MASK64 = 2**64 - 1
N = 200_000


def _words(value: int, n: int) -> list[int]:
    """Little-endian 64-bit words of a non-negative integer (mod 2**(64 n))."""
    return [(value >> (64 * i)) & MASK64 for i in range(n)]


def _philox(ctr: list[int], key: list[int]) -> list[int]:
    u = np.uint64
    return [int(w) for w in philox4x64(*(u(c) for c in ctr), *(u(k) for k in key))]


# numpy's Philox(counter=c, key=k) adds 1 to the 256-bit little-endian counter c before each
# block and returns the four words of the block in order: raw[4 b + j] = philox(c + 1 + b, k)[j].
NUMPY_CASES = [
    (0, 0),
    (1, 12345),
    (2**64 - 1, 0),                                   # carry into word 1 on the first block
    (2**64 - 2, 2**64 - 1),                           # carry on the second block
    (2**128 - 1, 2**127 + 3),                         # carry across two words, key high bit set
    (2**256 - 2, 2**128 - 1),                         # wraps to 0 on the second block
    (0x243F6A8885A308D3_13198A2E03707344, 0xFEDCBA9876543210_0123456789ABCDEF),
    (7 << 192 | 5 << 128 | 3 << 64 | 1, 2**63 << 64 | 2**63),
]


@pytest.mark.parametrize("counter,key", NUMPY_CASES, ids=[f"case{i}" for i, _ in enumerate(NUMPY_CASES)])
def test_philox_matches_numpy(counter, key):
    blocks = 3
    bg = np.random.Philox(counter=np.array(_words(counter, 4), dtype=np.uint64),
                          key=np.array(_words(key, 2), dtype=np.uint64))
    raw = [int(w) for w in bg.random_raw(4 * blocks)]
    ours = []
    for b in range(blocks):
        ours += _philox(_words(counter + 1 + b, 4), _words(key, 2))
    assert ours == raw


# Random123 examples/kat_vectors, philox4x64 with 10 rounds: counter (4 words), key (2 words),
# expected output (4 words).
KAT = """
0000000000000000 0000000000000000 0000000000000000 0000000000000000 0000000000000000 0000000000000000 16554d9eca36314c db20fe9d672d0fdc d7e772cee186176b 7e68b68aec7ba23b
ffffffffffffffff ffffffffffffffff ffffffffffffffff ffffffffffffffff ffffffffffffffff ffffffffffffffff 87b092c3013fe90b 438c3c67be8d0224 9cc7d7c69cd777b6 a09caebf594f0ba0
243f6a8885a308d3 13198a2e03707344 a4093822299f31d0 082efa98ec4e6c89 452821e638d01377 be5466cf34e90c6c a528f45403e61d95 38c72dbd566e9788 a5a1610e72fd18b5 57bd43b5e52b7fe6
0000000000000001 0000000000000000 0000000000000000 0000000000000000 0000000000000001 0000000000000000 4db6a27b756282df d944fa03babe0e2f 27f872e577060d32 07f697696a0482a2
0000000000000000 0000000000000000 0000000000000000 ffffffffffffffff 0000000000000001 0000000000000000 e3de832dbefa4f20 9d8e387753e80554 3f942711126531ab cbac59ef8a8facfc
0000000000000000 0000000000000000 8000000000000000 0000000000000000 0000000000000000 0000000000000001 fc66f7ed4a80f91a 26321095c87d4593 b7c965253657e98f 9ec415f9832e5a5b
0000000000000000 ffffffffffffffff 0000000000000000 0000000000000000 0000000000000000 ffffffffffffffff 610763733452c58c 782a055afc18c1b2 9a6f11fd37bba6b7 7230bfcc8a5f81b8
243f6a8885a308d3 13198a2e03707344 a4093822299f31d0 082efa98ec4e6c89 0000000000000000 8000000000000000 79b0012fa80e5ad7 15b81f9bf706cc38 6586b6802ea9ba1c 1bba4ac847739bca
"""


KAT_LINES = KAT.strip().splitlines()


@pytest.mark.parametrize("line", KAT_LINES, ids=[f"kat{i}" for i, _ in enumerate(KAT_LINES)])
def test_philox_known_answers(line):
    w = [int(x, 16) for x in line.split()]
    assert _philox(w[0:4], w[4:6]) == w[6:10]


def test_normal_moments_and_distribution():
    z = normals(12345, 0, 1, 2, 0, N)
    assert abs(z.mean()) < 5.0 / math.sqrt(N)
    assert abs(z.var() - 1.0) < 5.0 * math.sqrt(2.0 / N)
    assert stats.kstest(z, "norm").pvalue > 1e-4
    assert np.all(np.isfinite(z)) and np.abs(z).max() < math.sqrt(-2.0 * math.log(2.0**-53)) + 1e-12


@pytest.mark.parametrize("key", [(0, 0, 0, 0), (1, 7, 3, 5), (2**63 - 1, 2**40, 6, 9)])
def test_uniform_mean_and_ks(key):
    u = uniforms(*key, 0, N)
    assert u.min() > 0.0 and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 5.0 * math.sqrt(1.0 / 12.0 / N)
    assert stats.kstest(u, "uniform").pvalue > 1e-4


@pytest.mark.parametrize("other", [(2024, 4, 2, 1), (2024, 3, 3, 1), (2024, 3, 2, 2), (2025, 3, 2, 1)],
                         ids=["run", "joint", "signal", "seed_low_bit"])
def test_streams_of_neighbouring_keys_are_uncorrelated(other):
    base = normals(2024, 3, 2, 1, 0, N)
    z = normals(*other, 0, N)
    assert abs(np.corrcoef(base, z)[0, 1]) < 5.0 / math.sqrt(N)
    assert not np.array_equal(base, z)


def test_stream_has_no_lag_one_correlation():
    z = normals(99, 1, 0, 0, 0, N + 1)
    assert abs(np.corrcoef(z[:-1], z[1:])[0, 1]) < 5.0 / math.sqrt(N)


@njit
def _scalar_loop(seed, run, joint, signal, start, count):
    out = np.empty((count, 2))
    for i in range(count):
        out[i, 0] = uniform(seed, run, joint, signal, start + i)
        out[i, 1] = normal(seed, run, joint, signal, start + i)
    return out


def test_same_bits_from_python_and_compiled_code():
    key = (31337, 2, 5, 3)
    start, count = 1_000_000, 64
    py = np.array([[uniform(*key, start + i), normal(*key, start + i)] for i in range(count)])
    again = np.array([[uniform(*key, start + i), normal(*key, start + i)] for i in range(count)])
    jit = _scalar_loop(*key, start, count)
    assert np.array_equal(py.view(np.uint64), again.view(np.uint64))
    assert np.array_equal(py.view(np.uint64), jit.view(np.uint64))
    assert np.array_equal(py[:, 0], uniforms(*key, start, count))
    assert np.array_equal(py[:, 1], normals(*key, start, count))
    # A value depends on its counter only, not on where a batch starts.
    assert np.array_equal(normals(*key, 0, 50)[20:], normals(*key, 20, 30))


def test_uniform_and_normal_use_the_first_words_of_one_block():
    seed, run, joint, signal, counter = 2**63 - 1, 11, 4, 2, 2**40 + 3
    w = philox4x64(counter, joint, signal, 0, seed, run)
    assert uniform(seed, run, joint, signal, counter) == to_unit(w[0])
    z = math.sqrt(-2.0 * math.log(to_unit(w[0]))) * math.cos(2.0 * math.pi * to_unit(w[1]))
    assert normal(seed, run, joint, signal, counter) == pytest.approx(z, rel=1e-15, abs=1e-15)


def test_to_unit_is_open_and_exact_at_the_extremes():
    lo, hi = to_unit(np.uint64(0)), to_unit(np.uint64(MASK64))
    assert lo == 2.0**-53 and hi == 1.0 - 2.0**-53
    assert 0.0 < lo and hi < 1.0
    assert to_unit(np.uint64(1 << 12)) - lo == 2.0**-52          # 52-bit grid
    for w in (0, 1 << 12, 0x8000000000000000, 0x0123456789ABCDEF, MASK64):
        assert to_unit(np.uint64(w)) + to_unit(np.uint64(MASK64 ^ w)) == 1.0  # symmetric about 1/2
