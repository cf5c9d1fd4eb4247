"""The flight-log contract (design.md): one row per sample, SI units, z up.

Only ``t`` is mandatory; every other column is optional and each analysis says which it needs.
``delta_true``, ``fault_flag`` and ``j`` are extras written by the simulator and the GCS.
"""

from __future__ import annotations

from typing import Final

#: column -> (unit, meaning), in the order files are written.
FLIGHT_LOG_COLUMNS: Final[dict[str, tuple[str, str]]] = {
    "t": ("s", "time since the start of the flight"),
    "z_ref": ("m", "altitude reference of the outer loop"),
    "vz_cmd": ("m/s", "vertical velocity setpoint sent by the outer loop"),
    "thrust_cmd": ("1", "normalised collective thrust command, 0-1"),
    "alt": (
        "m",
        "the autopilot's altitude y_r (faulty near the ground); from gcs fly less its datum "
        "offset against the SLAM's scale height (gcs.app.slam_scale)",
    ),
    "vz": ("m/s", "the autopilot's vertical speed y_i"),
    "z_vision": ("m", "SLAM altitude y_v"),
    "az": ("m/s^2", "IMU vertical specific force"),
    "roll": ("rad", "roll angle"),
    "pitch": ("rad", "pitch angle"),
    "x": ("m", "position x (world)"),
    "y": ("m", "position y (world)"),
    "truth_z": ("m", "true altitude (motion capture or simulator)"),
    "truth_vz": ("m/s", "true vertical speed"),
    "delta_true": ("m", "true altimeter fault delta (simulator only)"),
    "fault_flag": ("1", "detector output, 1 = fault"),
    "j": ("1", "detector residual evaluation J = sqrt(r' W r), eq. (5.19)"),
}

MANDATORY_COLUMNS: Final[tuple[str, ...]] = ("t",)


class LogFormatError(ValueError):
    """A file that cannot be read as a flight log; the message names the file and the problem."""
