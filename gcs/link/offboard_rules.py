"""What both backends' offboard services do alike, written once: the setpoint rate they accept,
being active only while their background task (the pymavlink stream, the mavsdk mode watch)
runs, the "not active" error, the link's own stale-setpoint watchdog and :meth:`halt`.

PX4 only enters and keeps OFFBOARD while setpoints are more recent than ``COM_OF_LOSS_T``
(PX4 ``src/modules/commander/HealthAndArmingChecks/checks/offboardCheck.cpp``) and asks for a
stream of more than 2 Hz before the switch (PX4 user guide, Offboard mode); ArduPilot's
GUIDED holds a velocity setpoint for ``GUID_TIMEOUT`` s.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable

from gcs.link.api import OffboardError

MIN_SETPOINT_RATE_HZ = 2.0
"""The slowest setpoint stream either backend accepts [Hz]: PX4's offboard minimum."""


def check_setpoint_rate(rate_hz: float) -> None:
    """Raise ValueError for a setpoint rate [Hz] below :data:`MIN_SETPOINT_RATE_HZ`."""
    if rate_hz < MIN_SETPOINT_RATE_HZ:
        raise ValueError(
            f"offboard setpoint rate must be >= {MIN_SETPOINT_RATE_HZ:g} Hz, got {rate_hz}"
        )


class OffboardService:
    """The part of :class:`gcs.link.api.Offboard` both backends share.

    ``clock`` [s] dates the newest setpoint (:meth:`_renew`); it is stale (:meth:`_stale`)
    ``stale_after_s`` later, when the backend sends zero velocity instead. ``left_mode`` is
    the mode the vehicle switched to when the background task ended by itself.
    """

    def __init__(self, clock: Callable[[], float], stale_after_s: float) -> None:
        self._clock = clock
        self._stale_after_s = stale_after_s
        self._set_s = 0.0
        self._task: asyncio.Task[None] | None = None
        self.left_mode: str | None = None

    @property
    def is_active(self) -> bool:
        return self._task is not None and not self._task.done()

    def _require_active(self) -> None:
        """Raise :class:`OffboardError` unless offboard is active (saying which mode the
        vehicle switched to, when it left offboard by itself)."""
        if not self.is_active:
            why = f" (the vehicle switched to {self.left_mode!r})" if self.left_mode else ""
            raise OffboardError(f"offboard is not active{why}; call offboard.start() first")

    def _renew(self, at_s: float | None = None) -> None:
        """Date the newest setpoint ``at_s`` [s] (default: now)."""
        self._set_s = self._clock() if at_s is None else at_s

    def _stale(self, now_s: float) -> bool:
        """The newest setpoint is older than ``stale_after_s`` at ``now_s`` [s]."""
        return now_s - self._set_s > self._stale_after_s

    async def halt(self) -> None:
        """Stop the background task without asking the vehicle for a mode change."""
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
