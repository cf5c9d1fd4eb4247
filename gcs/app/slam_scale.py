"""The height the SLAM takes its metric scale from at initialisation (~1 m), and the datum
offset of the autopilot's altitude y_r against it.

A real autopilot's altitude can be off by a constant before the flight's faults: ArduCopter's
EKF3, with the rangefinder as its height source, takes the rangefinder's full-strength
ground-effect fault into its height datum on the ground (0.06-0.085 m low at 1 m on the
firmware flights), and the SLAM scaled from it inherits the ratio. So the scale comes from the
downward range sensor's reading (DISTANCE_SENSOR, orientation 25 = PITCH_270) times the
attitude's tilt cosine, as ArduPilot's ``AP_SurfaceDistance::update`` does, when there is one
and it is usable; otherwise from y_r as before. ``y_r - height`` at that moment is the
altitude's datum offset: a constant the detectors must not read as a fault, taken out of y_r
by :class:`gcs.control.outer_loop.OuterLoopStep` from then on (0 when the altitude is used).
Heights [m] above the floor, times [s] on the autopilot's clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gcs.control.outer_loop import AltimeterSample
from gcs.link.api import Attitude, DistanceSensor

RANGE_SOURCE = "distance_sensor"

RANGE_LSB_M = 0.01
"""DISTANCE_SENSOR.current_distance is whole cm, truncated by the sender (ArduPilot's
``GCS_MAVLINK::send_distance_sensor`` and PX4's ``MavlinkStreamDistanceSensor`` convert a float
to uint16): a reading of n cm means [n, n + 1) cm, so its centre n + 0.5 cm is taken."""

MIN_TILT_COS = 0.707
"""Below this tilt cosine (45 deg) the range is not used (``AP_SurfaceDistance`` clamps its
tilt correction there)."""

MAX_RANGE_SKEW_S = 0.3
"""The range sample may be at most this far from the altitude sample it is compared with
(DISTANCE_SENSOR streams at 10 Hz)."""

SIGNAL_INVALID = 1
"""MAVLink DISTANCE_SENSOR.signal_quality: 0 unknown, 1 invalid, 100 perfect."""


@dataclass(frozen=True, slots=True)
class ScaleHeight:
    """The SLAM's initialisation height ``height_m`` and where it came from: ``source`` (the
    range sensor or the altitude's source), ``range_t_s`` (the DISTANCE_SENSOR sample used,
    None: the altitude) and ``datum_offset_m`` = y_r - height_m [m]."""

    height_m: float
    source: str
    datum_offset_m: float
    range_t_s: float | None
    why_not_range: str = ""  # why the range was not used (empty when it was)

    def describe(self) -> str:
        """One line for the flight's events."""
        if self.range_t_s is None:
            reason = f" ({self.why_not_range})" if self.why_not_range else ""
            return f"SLAM scale from the altitude y_r = {self.height_m:.3f} m{reason}"
        return (
            f"SLAM scale from the downward range sensor: {self.height_m:.3f} m (tilt-corrected); "
            f"y_r = {self.height_m + self.datum_offset_m:.3f} m, datum offset "
            f"{self.datum_offset_m:+.3f} m taken out of y_r"
        )

    def as_dict(self) -> dict[str, float | str | None]:
        return {
            "source": self.source,
            "height_m": self.height_m,
            "datum_offset_m": self.datum_offset_m,
        }


def _range_time_s(rng: DistanceSensor) -> float:
    return rng.vehicle_time_s if rng.vehicle_time_s is not None else rng.t_s


def range_height(
    rng: DistanceSensor, att: Attitude, altitude_t_s: float
) -> tuple[float | None, str]:
    """Height above the floor [m] of a downward range reading, or None and why it is not
    usable: invalid signal, outside the sensor's (min, max), tilted beyond 45 deg, or more
    than :data:`MAX_RANGE_SKEW_S` from the altitude sample at ``altitude_t_s`` [s]."""
    if rng.signal_quality == SIGNAL_INVALID:
        return None, "range signal invalid"
    if not rng.min_distance_m < rng.distance_m < rng.max_distance_m:
        return None, (
            f"range {rng.distance_m:.2f} m outside ({rng.min_distance_m:g}, "
            f"{rng.max_distance_m:g}) m"
        )
    skew_s = abs(_range_time_s(rng) - altitude_t_s)
    if not skew_s <= MAX_RANGE_SKEW_S:
        return None, f"range sample {skew_s:.2f} s from the altitude's"
    tilt_cos = math.cos(att.roll_rad) * math.cos(att.pitch_rad)  # body z . world z
    if tilt_cos < MIN_TILT_COS:
        return None, f"tilted {math.degrees(math.acos(min(tilt_cos, 1.0))):.0f} deg"
    return (rng.distance_m + 0.5 * RANGE_LSB_M) * tilt_cos, ""


def scale_height(
    y_r: AltimeterSample, altitude_source: str, rng: DistanceSensor | None, att: Attitude
) -> ScaleHeight:
    """The SLAM's initialisation height: the tilt-corrected range when ``rng`` is usable
    (:func:`range_height`), else the altitude ``y_r`` (from ``altitude_source``)."""
    if rng is not None:
        height, why = range_height(rng, att, y_r.t_s)
        if height is not None:
            return ScaleHeight(height, RANGE_SOURCE, y_r.y_r_m - height, _range_time_s(rng))
    else:
        why = "no downward range sensor"
    return ScaleHeight(y_r.y_r_m, altitude_source, 0.0, None, why)
