"""Writes ArduPilot's DataFlash binary format (AP_Logger: FMT, UNIT, MULT, FMTU records and
messages, each ``0xA3 0x95 <type> <packed fields>``) so that CI tests can run pymavlink's real
DFReader on a small log; pymavlink has no writer. The firmware tests read real .bin files."""

from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path

from pymavlink.DFReader import FORMAT_TO_STRUCT

HEAD = b"\xa3\x95"


class DataFlashWriter:
    """Accumulates records; ``save`` writes the file."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._types: dict[str, tuple[int, str]] = {}
        self._next = 130
        self._define(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")
        self._unit = self._define(self._take(), "UNIT", "QbZ", "TimeUS,Id,Label")
        self._mult = self._define(self._take(), "MULT", "Qbd", "TimeUS,Id,Mult")
        self._fmtu = self._define(self._take(), "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds")
        for uid, label in (("s", "s"), ("m", "m"), ("n", "m/s"), ("o", "m/s/s"), ("d", "deg")):
            self.write("UNIT", [0, ord(uid), label.encode()])
        for mid, mult in (("F", 1e-6), ("0", 1.0), ("B", 1e-2), ("-", 0.0)):
            self.write("MULT", [0, ord(mid), mult])

    def _take(self) -> int:
        self._next += 1
        return self._next

    @staticmethod
    def _struct(fmt: str) -> str:
        return "<" + "".join(FORMAT_TO_STRUCT[c][0] for c in fmt)

    def _define(self, type_id: int, name: str, fmt: str, columns: str) -> int:
        length = 3 + struct.calcsize(self._struct(fmt))
        self._types[name] = (type_id, fmt)
        body = [type_id, length, name.encode(), fmt.encode(), columns.encode()]
        self._buf += HEAD + bytes([128]) + struct.pack(self._struct("BBnNZ"), *body)
        return type_id

    def define(self, name: str, fmt: str, columns: str, units: str, mults: str) -> None:
        """A message type with its FMTU unit and multiplier ids (``#`` marks the instance)."""
        type_id = self._define(self._take(), name, fmt, columns)
        self.write("FMTU", [0, type_id, units.encode(), mults.encode()])

    def write(self, name: str, values: Sequence[float | int | bytes]) -> None:
        type_id, fmt = self._types[name]
        packed = []
        for c, v in zip(fmt, values, strict=True):
            mul = FORMAT_TO_STRUCT[c][1]
            packed.append(round(float(v) / mul) if mul else v)  # type: ignore[arg-type]
        self._buf += HEAD + bytes([type_id]) + struct.pack(self._struct(fmt), *packed)

    def save(self, path: Path) -> Path:
        path.write_bytes(bytes(self._buf))
        return path
