"""A systematic Cauchy Reed-Solomon erasure code over GF(2^8), in numpy (no other package).

k data blocks of equal length and up to 256 - k parity blocks. Parity block i is
sum_j C[i, j] * data[j] with the Cauchy matrix C[i, j] = 1 / (x_i + y_j), x_i = k + i, y_j = j,
in GF(2^8) with the polynomial x^8 + x^4 + x^3 + x^2 + 1 (0x11d): + is XOR, * and 1/ by log
tables. Every square submatrix of a Cauchy matrix is invertible, so any k of the k + r blocks
give back the data (an MDS code), and parity block i depends only on i and k, not on how many
parity blocks are sent. Decoding solves the lost blocks from as many parity blocks (the Cauchy
submatrix, Gauss-Jordan). ``benchmarks/bench_fec_codes.py`` measures it against other codes.
"""

from __future__ import annotations

import functools

import numpy as np

POLY = 0x11D
FIELD = 256
BLOCKS_MAX = FIELD  # data + parity blocks of one code


def _tables() -> tuple[np.ndarray, np.ndarray]:
    exp = np.zeros(2 * FIELD, dtype=np.int32)
    log = np.zeros(FIELD, dtype=np.int32)
    x = 1
    for i in range(FIELD - 1):
        exp[i] = x
        log[x] = i
        x <<= 1
        if x & FIELD:
            x ^= POLY
    exp[FIELD - 1 : 2 * (FIELD - 1)] = exp[: FIELD - 1]
    return exp, log


_EXP, _LOG = _tables()
_a = np.arange(FIELD)
MUL = np.where(
    (_a[:, None] == 0) | (_a[None, :] == 0), 0, _EXP[_LOG[_a][:, None] + _LOG[_a][None, :]]
).astype(np.uint8)
"""MUL[a, b] = a * b in GF(2^8) (64 KiB)."""
INV = np.zeros(FIELD, dtype=np.uint8)
INV[1:] = _EXP[(FIELD - 1 - _LOG[1:]) % (FIELD - 1)]


@functools.lru_cache(maxsize=64)
def cauchy(k: int, r: int) -> np.ndarray:
    """(r, k) parity matrix of the code with k data blocks."""
    if k <= 0 or r < 0 or k + r > BLOCKS_MAX:
        raise ValueError(f"a GF(256) code has at most {BLOCKS_MAX} blocks, asked {k} + {r}")
    x = np.arange(k, k + r)[:, None]
    y = np.arange(k)[None, :]
    m: np.ndarray = INV[x ^ y]
    m.setflags(write=False)
    return m


def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, m) x (m, L) over GF(2^8): one (n, L) table gather per column of ``a`` (twice as
    fast as one (n, m, L) gather and a reduction)."""
    out = np.zeros((a.shape[0], b.shape[1]), dtype=np.uint8)
    for j in range(a.shape[1]):
        out ^= MUL[a[:, j]][:, b[j]]
    return out


def encode(data: np.ndarray, r: int) -> np.ndarray:
    """(r, L) parity blocks of the (k, L) uint8 data blocks."""
    k = data.shape[0]
    if r == 0:
        return np.zeros((0, data.shape[1]), dtype=np.uint8)
    return _matmul(cauchy(k, r), data)


def _inverse(m: np.ndarray) -> np.ndarray:
    """Inverse of a square GF(2^8) matrix (Gauss-Jordan); raises on a singular one."""
    n = m.shape[0]
    a = np.concatenate([m.astype(np.uint8), np.eye(n, dtype=np.uint8)], axis=1)
    for col in range(n):
        pivots = np.flatnonzero(a[col:, col])
        if pivots.size == 0:
            raise ValueError("singular matrix")
        p = col + pivots[0]
        if p != col:
            a[[col, p]] = a[[p, col]]
        a[col] = MUL[INV[a[col, col]], a[col]]
        factors = a[:, col].copy()
        factors[col] = 0
        a ^= MUL[factors[:, None], a[col][None, :]]
    return a[:, n:]


def recover(k: int, blocks: dict[int, np.ndarray]) -> np.ndarray:
    """The (k, L) data blocks from any k of the code's blocks, keyed by block number (data
    0..k-1, parity i = k + i); raises ValueError if fewer than k."""
    have = sorted(blocks)
    if len(have) < k:
        raise ValueError(f"{len(have)} blocks cannot rebuild {k} data blocks")
    known = [j for j in have if j < k]
    missing = [j for j in range(k) if j not in blocks]
    length = len(next(iter(blocks.values())))
    data = np.zeros((k, length), dtype=np.uint8)
    for j in known:
        data[j] = blocks[j]
    if not missing:
        return data
    parity = [i - k for i in have if i >= k][: len(missing)]
    c = cauchy(k, max(parity) + 1)[parity]
    syndrome = np.stack([blocks[k + i] for i in parity])
    if known:
        syndrome = syndrome ^ _matmul(c[:, known], data[known])
    data[missing] = _matmul(_inverse(c[:, missing]), syndrome)
    return data
