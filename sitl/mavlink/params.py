"""The MAVLink parameter protocol over a table of named, typed, bounded parameters.

Every parameter reads and writes a live value of the simulator (a settings field, a limit of
the flight director), so PARAM_SET changes the behaviour at once. Integers travel either
byte-wise in the float field (PX4, MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE) or
C-cast to float (ArduPilot, ..._PARAM_ENCODE_C_CAST).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from pymavlink.dialects.v20 import common as mav

Encoding = Literal["bytewise", "c_cast"]
MAX_NAME_LEN = 16


@dataclass(frozen=True, slots=True)
class Param:
    """One parameter. ``set`` returns None on success or the reason it refused the value
    (e.g. "only while disarmed"); bounds are checked before ``set`` is called."""

    name: str
    get: Callable[[], float]
    set: Callable[[float], str | None]
    lower: float
    upper: float
    integer: bool = False
    description: str = ""

    def __post_init__(self) -> None:
        if not 0 < len(self.name) <= MAX_NAME_LEN or not self.name.isascii():
            raise ValueError(f"parameter name {self.name!r}: 1..16 ASCII characters")

    @property
    def mav_type(self) -> int:
        return mav.MAV_PARAM_TYPE_INT32 if self.integer else mav.MAV_PARAM_TYPE_REAL32


def encode_value(value: float, integer: bool, encoding: Encoding) -> float:
    """The float that carries ``value`` in PARAM_VALUE / PARAM_SET."""
    if not integer:
        return float(value)
    if encoding == "bytewise":
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(int(value))


def decode_value(raw: float, integer: bool, encoding: Encoding) -> float:
    """Inverse of :func:`encode_value` (a received PARAM_SET's ``param_value``)."""
    if not integer:
        return float(raw)
    if encoding == "bytewise":
        return float(struct.unpack("<i", struct.pack("<f", raw))[0])
    return float(round(raw))


class ParamTable:
    """Ordered parameters; answers PARAM_REQUEST_LIST / _READ / PARAM_SET with PARAM_VALUEs."""

    def __init__(self, params: list[Param], encoding: Encoding) -> None:
        names = [p.name for p in params]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"parameters defined twice: {', '.join(dupes)}")
        self._params = params
        self._index = {p.name: i for i, p in enumerate(params)}
        self.encoding: Encoding = encoding

    def __len__(self) -> int:
        return len(self._params)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def names(self) -> list[str]:
        return [p.name for p in self._params]

    def value(self, name: str) -> float:
        return self._params[self._index[name]].get()

    def param_value(self, index: int) -> mav.MAVLink_param_value_message:
        p = self._params[index]
        return mav.MAVLink_param_value_message(
            p.name.encode("ascii"),
            encode_value(p.get(), p.integer, self.encoding),
            p.mav_type,
            len(self._params),
            index,
        )

    def all_values(self) -> list[mav.MAVLink_param_value_message]:
        """PARAM_REQUEST_LIST: every parameter, in index order."""
        return [self.param_value(i) for i in range(len(self._params))]

    def read(self, name: str, index: int) -> mav.MAVLink_param_value_message | None:
        """PARAM_REQUEST_READ: by index when ``index`` >= 0, else by name; None if unknown."""
        if index >= 0:
            return self.param_value(index) if index < len(self._params) else None
        i = self._index.get(name)
        return None if i is None else self.param_value(i)

    def set(
        self, name: str, raw_value: float
    ) -> tuple[mav.MAVLink_param_value_message | None, str | None]:
        """PARAM_SET: (the PARAM_VALUE to send back, refusal reason or None).

        Unknown names get no PARAM_VALUE (the protocol's "no response"); a refused value is
        answered with the unchanged current value, as the protocol requires."""
        i = self._index.get(name)
        if i is None:
            return None, f"unknown parameter {name}"
        p = self._params[i]
        value = decode_value(raw_value, p.integer, self.encoding)
        reason: str | None
        if not math.isfinite(value):
            reason = f"{name}: not a finite number"
        elif not p.lower <= value <= p.upper:
            reason = f"{name}: {value:g} outside {p.lower:g}..{p.upper:g}"
        else:
            reason = p.set(value)
        return self.param_value(i), reason


def decode_name(raw: bytes | str) -> str:
    """A PARAM_* ``param_id`` (NUL-padded, up to 16 chars) as a str."""
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0]
