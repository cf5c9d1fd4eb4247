"""A seeded UDP chaos proxy on loopback between a vehicle (the SITL) and a ground station.

The vehicle sends to ``listen``; the proxy forwards to the GCS at ``forward`` from its own
ephemeral port and sends the GCS's replies back to the vehicle's latest address. Each
direction has its own :class:`Impairment` (and random stream); ``to_gcs_filters`` rewrite the
vehicle's datagrams before the impairments (e.g. camera faults), ``observers`` see every
datagram when it is delivered. Bounded: at most ``spec.max_in_flight`` datagrams wait for
their delivery time per direction, the rest are dropped and counted.
"""

from __future__ import annotations

import asyncio
import itertools
import time
from collections.abc import Callable, Sequence

import numpy as np

from gcs.chaos.impair import DirectionStats, Impairment
from gcs.chaos.spec import ChaosSpec

TO_GCS = "to_gcs"
TO_VEHICLE = "to_vehicle"
DIRECTIONS = (TO_GCS, TO_VEHICLE)

DatagramFilter = Callable[[bytes, float], list[bytes]]
"""(datagram, proxy time [simulation s]) -> the datagrams to pass on instead."""
Observer = Callable[[str, bytes, float], None]
"""(direction, datagram, proxy time [simulation s]) when a datagram is delivered."""


class _Side(asyncio.DatagramProtocol):
    """One socket of the proxy; hands every datagram to ``on_datagram(data, addr)``."""

    def __init__(self, on_datagram: Callable[[bytes, tuple[str, int]], None]) -> None:
        self.on_datagram = on_datagram
        self.transport: asyncio.DatagramTransport | None = None
        self.send_errors = 0

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.on_datagram(data, addr[:2])

    def error_received(self, exc: Exception) -> None:
        self.send_errors += 1  # e.g. the GCS port is not open yet (ICMP port unreachable)


class ChaosProxy:
    """Create with :meth:`start`, stop with :meth:`close`. ``stats[direction]`` counts."""

    def __init__(
        self,
        spec: ChaosSpec,
        seed: int,
        forward: tuple[str, int],
        to_gcs_filters: Sequence[DatagramFilter] = (),
        observers: Sequence[Observer] = (),
    ) -> None:
        self.spec = spec
        self.seed = seed
        self.forward = forward
        rng_gcs, rng_vehicle = np.random.default_rng(seed).spawn(2)
        self.impairments = {
            TO_GCS: Impairment(spec, rng_gcs),
            TO_VEHICLE: Impairment(spec, rng_vehicle),
        }
        self.filters = list(to_gcs_filters)
        self.observers = list(observers)
        self.vehicle_peer: tuple[str, int] | None = None
        self._in_flight = dict.fromkeys(DIRECTIONS, 0)
        self._timers: dict[int, asyncio.TimerHandle] = {}
        self._timer_ids = itertools.count()
        self._vehicle_side = _Side(self._from_vehicle)
        self._gcs_side = _Side(self._from_gcs)
        self._t0_wall_s = time.monotonic()
        self._loop: asyncio.AbstractEventLoop | None = None

    @classmethod
    async def start(
        cls,
        spec: ChaosSpec,
        seed: int,
        listen: tuple[str, int],
        forward: tuple[str, int],
        to_gcs_filters: Sequence[DatagramFilter] = (),
        observers: Sequence[Observer] = (),
    ) -> ChaosProxy:
        """Bind ``listen`` (raises OSError naming it if taken) and start forwarding."""
        proxy = cls(spec, seed, forward, to_gcs_filters, observers)
        loop = proxy._loop = asyncio.get_running_loop()
        try:
            await loop.create_datagram_endpoint(lambda: proxy._vehicle_side, local_addr=listen)
        except OSError as err:
            msg = f"cannot listen on {listen[0]}:{listen[1]}: {err.strerror}"
            raise OSError(err.errno, msg) from None
        await loop.create_datagram_endpoint(lambda: proxy._gcs_side, remote_addr=forward)
        proxy._t0_wall_s = time.monotonic()
        return proxy

    @property
    def stats(self) -> dict[str, DirectionStats]:
        return {d: imp.stats for d, imp in self.impairments.items()}

    @property
    def listen_address(self) -> tuple[str, int]:
        assert self._vehicle_side.transport is not None, "proxy not started"
        return self._vehicle_side.transport.get_extra_info("sockname")[:2]

    def now_s(self) -> float:
        """Simulation seconds since the proxy started (wall seconds x ``time_scale``)."""
        return (time.monotonic() - self._t0_wall_s) * self.spec.time_scale

    def in_flight(self) -> dict[str, int]:
        """Datagrams waiting for their delivery time, per direction."""
        return dict(self._in_flight)

    # ---- forwarding ---------------------------------------------------------------------------
    def _from_vehicle(self, data: bytes, addr: tuple[str, int]) -> None:
        self.vehicle_peer = addr
        t_s = self.now_s()
        datagrams = [data]
        for f in self.filters:
            datagrams = [out for d in datagrams for out in f(d, t_s)]
        for d in datagrams:
            self._impair(TO_GCS, d, t_s)

    def _from_gcs(self, data: bytes, addr: tuple[str, int]) -> None:
        self._impair(TO_VEHICLE, data, self.now_s())

    def _impair(self, direction: str, data: bytes, t_s: float) -> None:
        imp = self.impairments[direction]
        for copy in imp.decide(data, t_s):
            if copy.delay_s <= 0.0:
                self._deliver(direction, copy.data)
            elif self._in_flight[direction] >= self.spec.max_in_flight:
                imp.stats.overflow += 1
            else:
                assert self._loop is not None
                self._in_flight[direction] += 1
                key = next(self._timer_ids)
                self._timers[key] = self._loop.call_later(
                    copy.delay_s / self.spec.time_scale, self._due, key, direction, copy.data
                )

    def _due(self, key: int, direction: str, data: bytes) -> None:
        del self._timers[key]
        self._in_flight[direction] -= 1
        self._deliver(direction, data)

    def _deliver(self, direction: str, data: bytes) -> None:
        stats = self.impairments[direction].stats
        if direction == TO_GCS:
            side, addr = self._gcs_side, None
        else:
            side, addr = self._vehicle_side, self.vehicle_peer
            if addr is None:
                stats.no_peer += 1
                return
        if side.transport is None or side.transport.is_closing():
            return
        side.transport.sendto(data, addr)
        stats.delivered += 1
        t_s = self.now_s()
        for observe in self.observers:
            observe(direction, data, t_s)

    async def close(self) -> None:
        """Stop forwarding; datagrams still waiting are discarded."""
        for handle in self._timers.values():
            handle.cancel()
        self._timers.clear()
        self._in_flight = dict.fromkeys(DIRECTIONS, 0)
        for side in (self._vehicle_side, self._gcs_side):
            if side.transport is not None:
                side.transport.close()
        await asyncio.sleep(0)
