"""A seeded UDP chaos proxy on loopback between a vehicle (the SITL) and a ground station.

The vehicle sends to ``listen``; the proxy forwards to the GCS at ``forward`` from its own
ephemeral port and sends the GCS's replies back to the vehicle's latest address. Each
direction has its own :class:`Impairment` (and random stream); ``to_gcs_filters`` rewrite the
vehicle's datagrams before the impairments (e.g. camera faults), ``observers`` see every
datagram when it is delivered. Bounded: at most ``spec.max_in_flight`` datagrams wait for
their delivery time per direction, the rest are dropped and counted. The proxy's clock (and
so the blackout windows) starts at the vehicle's first datagram.
"""

from __future__ import annotations

import asyncio
import heapq
import itertools
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from lab.chaos.impair import DirectionStats, Impairment
from lab.chaos.spec import ChaosSpec, Window

DUE_SLACK_S = 1e-6
"""A timer may fire this much (simulation s) early by float rounding; it still delivers."""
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
        self._pending: dict[str, list[tuple[float, int, bytes]]] = {d: [] for d in DIRECTIONS}
        self._timers: dict[str, asyncio.TimerHandle] = {}
        self._arrivals = itertools.count()
        self._vehicle_side = _Side(self._from_vehicle)
        self._gcs_side = _Side(self._from_gcs)
        self._t0_wall_s: float | None = None
        self.t0_unix_s: float | None = None
        """Unix time of the vehicle's first datagram: the origin of :meth:`now_s`."""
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
        return proxy

    @property
    def stats(self) -> dict[str, DirectionStats]:
        return {d: imp.stats for d, imp in self.impairments.items()}

    @property
    def listen_address(self) -> tuple[str, int]:
        assert self._vehicle_side.transport is not None, "proxy not started"
        return self._vehicle_side.transport.get_extra_info("sockname")[:2]

    def now_s(self) -> float:
        """Simulation seconds since the vehicle's first datagram (wall seconds x
        ``time_scale``; 0 before it): about the vehicle's own time since boot."""
        if self._t0_wall_s is None or self._loop is None:
            return 0.0
        return (self._loop.time() - self._t0_wall_s) * self.spec.time_scale

    def black_out(self, duration_s: float) -> Window:
        """A link loss starting now for ``duration_s`` [simulation s], both directions (for a
        loss timed on a flight event rather than on the proxy's start); returns its window."""
        window = Window(self.now_s(), duration_s)
        self.spec = replace(self.spec, blackouts=(*self.spec.blackouts, window))
        for imp in self.impairments.values():
            imp.spec = replace(imp.spec, blackouts=(*imp.spec.blackouts, window))
        return window

    def in_flight(self) -> dict[str, int]:
        """Datagrams waiting for their delivery time, per direction."""
        return {d: len(p) for d, p in self._pending.items()}

    # ---- forwarding ---------------------------------------------------------------------------
    def _from_vehicle(self, data: bytes, addr: tuple[str, int]) -> None:
        self.vehicle_peer = addr
        if self._t0_wall_s is None and self._loop is not None:
            self._t0_wall_s, self.t0_unix_s = self._loop.time(), time.time()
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
        pending = self._pending[direction]
        for copy in imp.decide(data, t_s):
            if copy.due_s <= t_s:
                self._deliver(direction, copy.data)
            elif len(pending) >= self.spec.max_in_flight:
                imp.stats.overflow += 1
            else:
                heapq.heappush(pending, (copy.due_s, next(self._arrivals), copy.data))
                self._arm(direction)

    def _arm(self, direction: str) -> None:
        """One timer per direction, for the earliest waiting datagram (equal delivery times
        keep their arrival order, which one timer per datagram would not guarantee)."""
        assert self._loop is not None and self._t0_wall_s is not None
        head = self._t0_wall_s + self._pending[direction][0][0] / self.spec.time_scale
        timer = self._timers.get(direction)
        if timer is not None:
            if timer.when() <= head:
                return
            timer.cancel()
        self._timers[direction] = self._loop.call_at(head, self._drain, direction)

    def _drain(self, direction: str) -> None:
        del self._timers[direction]
        pending, now = self._pending[direction], self.now_s() + DUE_SLACK_S
        while pending and pending[0][0] <= now:
            self._deliver(direction, heapq.heappop(pending)[2])
        if pending:
            self._arm(direction)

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
        for pending in self._pending.values():
            pending.clear()
        for side in (self._vehicle_side, self._gcs_side):
            if side.transport is not None:
                side.transport.close()
        await asyncio.sleep(0)


class ProxyThread:
    """A :class:`ChaosProxy` on an event loop of its own thread: a caller that keeps its loop
    busy (a GCS in the same process, running SLAM) must not delay the traffic itself, or the
    proxy would impose stalls that no network has. ``proxy`` is the running proxy."""

    def __init__(self, proxy_args: tuple[Any, ...]) -> None:
        self._args = proxy_args
        self._ready = threading.Event()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._error: BaseException | None = None
        self.proxy: ChaosProxy | None = None
        self._thread = threading.Thread(target=self._run, name="chaos-proxy", daemon=True)

    @classmethod
    async def start(
        cls,
        spec: ChaosSpec,
        seed: int,
        listen: tuple[str, int],
        forward: tuple[str, int],
        to_gcs_filters: Sequence[DatagramFilter] = (),
        observers: Sequence[Observer] = (),
    ) -> ProxyThread:
        runner = cls((spec, seed, listen, forward, to_gcs_filters, observers))
        runner._thread.start()
        await asyncio.to_thread(runner._ready.wait, 10.0)
        if runner._error is not None:
            raise runner._error
        assert runner.proxy is not None, "the proxy thread did not start"
        return runner

    def _run(self) -> None:
        asyncio.run(self._main())

    async def _main(self) -> None:
        self._loop, self._stop = asyncio.get_running_loop(), asyncio.Event()
        try:
            self.proxy = await ChaosProxy.start(*self._args)
        except BaseException as err:  # handed to start() in the caller's thread
            self._error = err
            self._ready.set()
            return
        self._ready.set()
        await self._stop.wait()
        await self.proxy.close()

    async def close(self) -> None:
        """Stop the proxy and join its thread."""
        if self._loop is not None and self._stop is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._stop.set)
        await asyncio.to_thread(self._thread.join, 10.0)
