"""Coverage-guided fuzzing (atheris / libFuzzer) of the bridge's input paths.

    python fuzz/fuzz_bridge.py TARGET [libFuzzer options, e.g. -runs=20000 -max_len=2048]

TARGET is one of sitl, gcs, frames, config, csv, tlog, ulog (the targets of
``lab.reliability.fuzz_targets``). The input bytes are cut into datagrams (or taken as a
file); for the MAVLink targets a leading mode byte also lets the fuzzer build valid-CRC
messages whose field values it chooses (NaN, infinities and extremes included). A crash is
any exception other than the target's documented clear error; libFuzzer then writes the input
to ``crash-*`` for reproduction (run the script with that file as argument).
"""

from __future__ import annotations

import contextlib
import sys

try:
    import atheris
except ImportError:  # core.optional_extras is not imported here: it must be instrumented
    print("fuzz_bridge.py needs the optional extra 'fuzz' (atheris), not installed: "
          "pip install -e '.[fuzz]'", file=sys.stderr)  # fmt: skip
    sys.exit(2)
import cv2  # noqa: F401 - third-party packages first, so that only the bridge is instrumented
import numpy  # noqa: F401
import pandas  # noqa: F401
import pydantic  # noqa: F401
import pymavlink.dialects.v20.ardupilotmega
import pymavlink.mavutil  # noqa: F401
import pyulog  # noqa: F401
import scipy.spatial.transform  # noqa: F401
import yaml  # noqa: F401

with atheris.instrument_imports():
    import core.settings  # noqa: F401 - lazily imported by the targets
    import sitl.app  # noqa: F401 - lazily imported by the targets
    from lab.reliability import fuzz_targets as ft

CLEAR = ft.clear_errors()


def _value(fdp: atheris.FuzzedDataProvider, spec: ft.FieldSpec) -> object:
    def one() -> object:
        if spec.kind in ft.FLOAT_TYPES:
            return fdp.ConsumeFloat() if spec.kind == "double" else fdp.ConsumeRegularFloat()
        lo, hi = ft.INT_RANGES[spec.kind]
        return fdp.ConsumeIntInRange(lo, hi)

    if spec.kind == "char":
        return fdp.ConsumeBytes(fdp.ConsumeIntInRange(0, spec.length))
    if spec.length > 1:
        return [one() for _ in range(spec.length)]
    return one()


def _float32(fdp: atheris.FuzzedDataProvider) -> float:
    """Mostly the absurd values, else any float."""
    if fdp.ConsumeBool():
        return ft.ABSURD_FLOATS[fdp.ConsumeIntInRange(0, len(ft.ABSURD_FLOATS) - 1)]
    return fdp.ConsumeRegularFloat()


def datagrams(data: bytes, classes: tuple[type, ...], sysid: int, compid: int) -> list[bytes]:
    fdp = atheris.FuzzedDataProvider(data)
    out = []
    while fdp.remaining_bytes() and len(out) < 16:
        if fdp.ConsumeIntInRange(0, 3) == 0:  # raw bytes
            out.append(fdp.ConsumeBytes(fdp.ConsumeIntInRange(0, 280)))
            continue
        cls = classes[fdp.ConsumeIntInRange(0, len(classes) - 1)]
        values = []
        for spec in ft.field_specs(cls):
            if spec.kind == "float" and spec.length <= 1:
                values.append(_float32(fdp))
            elif spec.name == "target_system":
                values.append(fdp.PickValueInList([0, 1, 1, 2]))
            else:
                values.append(_value(fdp, spec))
        try:
            frame = ft.pack(cls, values, sysid, compid)
        except (OverflowError, ValueError, TypeError):  # not encodable: not a wire input
            continue
        cut = fdp.ConsumeIntInRange(0, 2)  # 0: whole, 1: truncated, 2: with a flipped byte
        if cut == 1 and frame:
            frame = frame[: fdp.ConsumeIntInRange(0, len(frame))]
        elif cut == 2 and frame:
            b = bytearray(frame)
            b[fdp.ConsumeIntInRange(0, len(b) - 1)] ^= fdp.ConsumeIntInRange(1, 255)
            frame = bytes(b)
        out.append(frame)
    return out


def frames_input(data: bytes) -> list[object]:
    fdp = atheris.FuzzedDataProvider(data)
    kinds = ("CAMERA_TRIGGER", "DATA_TRANSMISSION_HANDSHAKE", "ENCAPSULATED_DATA")
    names = ("time_usec", "seq", "type", "size", "width", "height", "packets", "payload")
    out: list[object] = []
    while fdp.remaining_bytes() and len(out) < 64:
        fields: dict[str, object] = {n: fdp.ConsumeIntInRange(-(2**33), 2**33) for n in names}
        fields["seqnr"] = fdp.ConsumeIntInRange(-2, 70000)
        fields["data"] = fdp.ConsumeBytes(fdp.ConsumeIntInRange(0, 300))
        fields["jpg_quality"] = fdp.ConsumeIntInRange(0, 255)
        out.append(ft.FakeImageMessage(kinds[fdp.ConsumeIntInRange(0, 2)], fields))
    return out


TARGETS = {
    "sitl": lambda d: ft.sitl_receive(datagrams(d, ft.VEHICLE_INPUT, 255, 190)),
    "gcs": lambda d: ft.gcs_receive(datagrams(d, ft.GCS_INPUT, 1, 1)),
    "frames": lambda d: ft.reassemble(frames_input(d)),
    "config": ft.config_file,
    "csv": lambda d: ft.log_file(d, ".csv"),
    "tlog": lambda d: ft.log_file(d, ".tlog"),
    "ulog": lambda d: ft.log_file(d, ".ulg"),
}


def main() -> None:
    if len(sys.argv) < 2 or sys.argv[1] not in TARGETS:
        sys.exit(f"usage: fuzz_bridge.py {{{','.join(TARGETS)}}} [libFuzzer options]")
    target = TARGETS[sys.argv.pop(1)]

    def one_input(data: bytes) -> None:
        with contextlib.suppress(*CLEAR):
            target(data)

    atheris.Setup(sys.argv, one_input)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
