"""Forward erasure coding of the image stream's chunks (docs/image-protocol.md, "Parity").

A frame's ``packets`` data chunks (equal-length blocks, the last zero padded) are split into
``groups(packets)`` interleaved groups (data chunk i is in group i % G) of at most
:data:`GROUP_MAX_DATA` chunks. Each group is a systematic Cauchy Reed-Solomon code over GF(2^8)
(:mod:`core.camera.erasure_code`, numpy only, MIT like the project): any ``k`` of its chunks,
data or parity, give back its ``k`` data chunks. Parity chunk p (0, 1, 2, ...) belongs to group
p % G as that group's parity block ``p // G``; block j of a group does not depend on how many
parity blocks are sent, so a receiver needs only ``packets`` (from the handshake) and each
chunk's seqnr.

Parity chunks are ENCAPSULATED_DATA messages with seqnr = 0x8000 | tag << 11 | p, where
tag = the frame's CAMERA_TRIGGER seq mod 16: above any data seqnr, and naming their frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from core.camera import erasure_code

GROUP_MAX_DATA = 128
"""Data chunks per group at most; with parity <= data, a group has <= 256 blocks."""
BLOCKS_MAX = erasure_code.BLOCKS_MAX  # k + parity blocks of one group
PARITY_BASE = 0x8000  # seqnr of parity chunks have this bit set
TAG_SHIFT = 11
TAG_MASK = 0xF
PARITY_MAX = 1 << TAG_SHIFT
"""Parity chunks per frame at most (p has 11 bits)."""


def fec_possible(packets: int) -> bool:
    """Whether a frame of ``packets`` data chunks can carry parity (its seqnr stay below
    :data:`PARITY_BASE`)."""
    return 0 < packets <= PARITY_BASE


def groups(packets: int) -> int:
    """Number of interleaved groups for ``packets`` data chunks."""
    return math.ceil(packets / GROUP_MAX_DATA)


def group_size(packets: int, group: int) -> int:
    """Data chunks in ``group``: those i < packets with i % groups == group."""
    g = groups(packets)
    return (packets - group + g - 1) // g


def frame_tag(seq: int) -> int:
    """The 4-bit frame tag carried by parity seqnr (CAMERA_TRIGGER seq mod 16)."""
    return seq & TAG_MASK


def parity_per_group(packets: int, fraction: float) -> int:
    """Parity blocks per group for a parity ``fraction`` in [0, 1] of the data chunks."""
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"parity fraction must be in [0, 1], got {fraction}")
    if fraction == 0.0 or not fec_possible(packets):
        return 0
    g = groups(packets)
    return min(math.ceil(fraction * math.ceil(packets / g)), PARITY_MAX // g)


def parity_seqnr(tag: int, p: int) -> int:
    """The seqnr of parity chunk ``p`` of a frame with ``tag``."""
    return PARITY_BASE | (tag & TAG_MASK) << TAG_SHIFT | p


def split_parity_seqnr(seqnr: int) -> tuple[int, int]:
    """(tag, p) of a parity seqnr (one with :data:`PARITY_BASE` set)."""
    return (seqnr >> TAG_SHIFT) & TAG_MASK, seqnr & (PARITY_MAX - 1)


def encode_parity(chunks: Sequence[bytes], fraction: float) -> list[bytes]:
    """Parity chunks 0, 1, 2, ... for the data ``chunks`` (all of one length)."""
    packets = len(chunks)
    per_group = parity_per_group(packets, fraction)
    if per_group == 0:
        return []
    g = groups(packets)
    data = np.frombuffer(b"".join(chunks), dtype=np.uint8).reshape(packets, -1)
    by_group = [erasure_code.encode(data[group::g], per_group) for group in range(g)]
    return [by_group[p % g][p // g].tobytes() for p in range(per_group * g)]


def recover_group(k: int, blocks: dict[int, bytes]) -> list[bytes]:
    """The ``k`` data blocks of a group from any ``k`` of its blocks, keyed by block number
    (data 0..k-1, parity block j = k + j); raises ValueError if fewer than ``k``."""
    arrays = {n: np.frombuffer(b, dtype=np.uint8) for n, b in blocks.items()}
    return [row.tobytes() for row in erasure_code.recover(k, arrays)]
