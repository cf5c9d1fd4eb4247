"""The fate of each datagram of one direction: lost, delayed, duplicated, reordered, corrupted.

Pure (no I/O, no clock): :meth:`Impairment.decide` takes the datagram and its arrival time and
returns the copies to deliver with their delays. Every datagram consumes the same number of
random draws from the direction's own generator, whatever happens to it, so the n-th datagram
of a direction meets the same fate for the same seed; blackouts and loss bursts are fixed in
time (bursts from a stream of their own).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from core.mavlink.encodings import packet_message_id as message_id
from lab.chaos.spec import ChaosSpec, in_any

DRAWS_PER_DATAGRAM = 8


@dataclass(slots=True)
class DirectionStats:
    """Datagram counts of one direction."""

    received: int = 0
    delivered: int = 0
    dropped: int = 0
    burst_dropped: int = 0
    blackout_dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    corrupted: int = 0
    exempt: int = 0
    """passed unimpaired (``exempt_ids``)"""
    overflow: int = 0
    """dropped because ``max_in_flight`` datagrams were already waiting"""
    no_peer: int = 0
    """towards the vehicle before the vehicle had sent anything"""

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True, slots=True)
class Delivery:
    """One copy to send at ``due_s`` (simulation seconds, the clock of ``decide``'s ``t_s``);
    in-order copies have non-decreasing ``due_s`` exactly (no clock conversion in between)."""

    due_s: float
    data: bytes


class Impairment:
    """Decides the fates of one direction's datagrams with ``rng`` (its own stream)."""

    def __init__(self, spec: ChaosSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng
        self.stats = DirectionStats()
        self._last_due_s = -math.inf
        self._burst_rng = rng.spawn(1)[0]  # the burst schedule does not use the per-datagram draws
        self._burst = (0.0, 0.0)  # (start, end) [s] of the current or next burst

    def _in_burst(self, t_s: float) -> bool:
        rate = self.spec.burst_rate_hz
        if not rate:
            return False
        while t_s >= self._burst[1]:
            start = self._burst[1] + self._burst_rng.exponential(1.0 / rate)
            self._burst = (start, start + self._burst_rng.exponential(self.spec.burst_s))
        return t_s >= self._burst[0]

    def decide(self, data: bytes, t_s: float) -> list[Delivery]:
        """Copies of ``data`` (arrived at ``t_s`` [simulation s]) to deliver; [] if lost."""
        s, st = self.spec, self.stats
        u = self.rng.random(DRAWS_PER_DATAGRAM)
        st.received += 1
        if in_any(s.blackouts, t_s):
            st.blackout_dropped += 1
            return []
        if s.exempt_ids and message_id(data) in s.exempt_ids:
            st.exempt += 1
            return [Delivery(t_s, data)]
        if self._in_burst(t_s):
            st.burst_dropped += 1
            return []
        if u[1] < s.drop:
            st.dropped += 1
            return []
        if u[2] < s.corrupt and data:
            corrupted = bytearray(data)
            corrupted[int(u[3] * len(data))] ^= 1 + int(u[4] * 255)
            data = bytes(corrupted)
            st.corrupted += 1
        due_s = t_s + max(0.0, s.delay_s + s.jitter_s * (2.0 * u[5] - 1.0))
        if u[6] < s.reorder:
            due_s += s.reorder_s  # later datagrams overtake this one
            st.reordered += 1
        else:
            due_s = max(due_s, self._last_due_s)  # jitter does not reorder a FIFO link
            self._last_due_s = due_s
        copies = [Delivery(due_s, data)]
        if u[7] < s.dup:
            copies.append(Delivery(due_s, data))
            st.duplicated += 1
        return copies
