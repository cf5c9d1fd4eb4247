"""How long a datagram waited in the kernel before the ground station read it.

The kernel stamps every packet when it arrives (Linux ``SIOCGSTAMP``: the arrival time, on the
Unix wall clock, of the last datagram read from the socket). A loaded ground station reads its
socket late; without the stamp, everything read after a stall looks fresh, and a clock that
extrapolates the newest vehicle timestamp from its *read* time lags the vehicle by the backlog
(``gcs.app.vehicle_clock``). Where stamps are not available (another OS, a stream socket),
the wait is taken as 0: the read time, as before.
"""

from __future__ import annotations

import fcntl
import struct
import time

SIOCGSTAMP = 0x8906
"""linux/sockios.h: struct timeval of the last packet read (SIOCGSTAMP_OLD on 64-bit)."""
_TIMEVAL = struct.Struct("@qq")
MAX_PLAUSIBLE_WAIT_S = 10.0
"""A wait outside [0, this] is a wall clock step (NTP), not a backlog: taken as 0."""


def enable(fd: int) -> bool:
    """Start stamping the packets of the socket ``fd`` (the first query switches the kernel's
    stamping on and finds no packet yet); False where the query is not supported."""
    try:
        fcntl.ioctl(fd, SIOCGSTAMP, bytes(_TIMEVAL.size))
    except FileNotFoundError:
        return True  # ENOENT: no packet stamped yet, stamping is now on
    except OSError:
        return False
    return True


def waited_s(fd: int) -> float:
    """Seconds between the arrival of the datagram just read from the socket ``fd`` and now (0 when
    unknown)."""
    try:
        sec, usec = _TIMEVAL.unpack(fcntl.ioctl(fd, SIOCGSTAMP, bytes(_TIMEVAL.size)))
    except OSError:
        return 0.0
    wait = time.time() - (sec + usec * 1e-6)
    return wait if 0.0 <= wait <= MAX_PLAUSIBLE_WAIT_S else 0.0
