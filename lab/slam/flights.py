"""Reference flights with ground truth for evaluating the SLAM on rendered images.

Each flight is a smooth, seeded trajectory of the body origin (world z up, metres) sampled at
the camera rate, with attitudes that a quadrotor would need for its accelerations (tilt =
horizontal acceleration / g) and the windows in which a ground-effect altimeter fault would be
active (the SLAM never sees the altimeter, so these only select where its z error is scored).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from core.vehicle_settings import BoxSettings, CameraSettings, WorldSettings
from plugins.base import FloatArray
from sitl.camera.renderer import Renderer
from sitl.state import euler_to_quat

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True, slots=True)
class Flight:
    """Sampled ground truth: t_s (N,), pos_m (N, 3), vel_m_s (N, 3), q_body_to_world (N, 4),
    fault (N,) altimeter-fault windows; world: the room it was flown in."""

    name: str
    t_s: FloatArray
    pos_m: FloatArray
    vel_m_s: FloatArray
    q_body_to_world: FloatArray
    fault: np.ndarray
    world: WorldSettings

    @property
    def path_length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.pos_m, axis=0), axis=1).sum())


def _smooth_step(t: FloatArray, t0: float, t1: float) -> FloatArray:
    """0 before t0, 1 after t1, raised cosine in between."""
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(math.pi * s)


def _wander(t: FloatArray, amplitude_m: float, rng: np.random.Generator) -> FloatArray:
    """A smooth random drift: three sinusoids (periods 4-15 s) with random phases."""
    periods = rng.uniform(4.0, 15.0, 3)
    phases = rng.uniform(0.0, 2 * math.pi, 3)
    weights = rng.uniform(0.5, 1.0, 3)
    out = sum(
        w * np.sin(2 * math.pi * t / p + ph)
        for w, p, ph in zip(weights, periods, phases, strict=True)
    )
    return amplitude_m * out / weights.sum()


def _finish(
    name: str,
    t: FloatArray,
    pos: FloatArray,
    yaw: FloatArray,
    fault: np.ndarray,
    world: WorldSettings,
) -> Flight:
    dt = t[1] - t[0]
    vel = np.gradient(pos, dt, axis=0)
    acc = np.gradient(vel, dt, axis=0)
    # Tilt for the horizontal acceleration, expressed in the heading frame.
    ax = np.cos(yaw) * acc[:, 0] + np.sin(yaw) * acc[:, 1]
    ay = -np.sin(yaw) * acc[:, 0] + np.cos(yaw) * acc[:, 1]
    g = GRAVITY_M_S2 + acc[:, 2]
    q = euler_to_quat(np.arctan2(-ay, g), np.arctan2(ax, g), yaw)
    return Flight(name, t, pos, vel, q, fault, world)


def hover_descent_hold(
    rng: np.random.Generator,
    duration_s: float = 30.0,
    rate_hz: float = 15.0,
    start_m: float = 1.0,
    hold_m: float = 0.48,
) -> Flight:
    """Hover at ``start_m``, descend to ``hold_m``, hold with x-y drift and +-0.1 m vertical
    excursions (the vehicle's response to GE altimeter faults, 2-5 s each)."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    descent = (2.0, 9.0)
    z = start_m + (hold_m - start_m) * _smooth_step(t, *descent)
    fault = np.zeros(len(t), dtype=bool)
    t_next = descent[1] + rng.uniform(0.5, 1.5)
    while t_next < duration_s - 2.0:
        length = rng.uniform(2.0, 5.0)
        sign = rng.choice([-1.0, 1.0])
        bump = np.sin(math.pi * np.clip((t - t_next) / length, 0.0, 1.0)) ** 2
        z += sign * rng.uniform(0.05, 0.1) * bump
        fault |= (t >= t_next) & (t <= t_next + length)
        t_next += length + rng.uniform(1.0, 3.0)
    x = _wander(t, 0.04, rng)
    y = _wander(t, 0.04, rng)
    pos = np.column_stack([x - x[0], y - y[0], z])
    yaw = np.radians(3.0) * np.sin(2 * math.pi * t / rng.uniform(10.0, 20.0))
    return _finish("hover-descent-hold", t, pos, yaw, fault, WorldSettings())


def table_pass(
    rng: np.random.Generator,
    duration_s: float = 30.0,
    rate_hz: float = 15.0,
    altitude_m: float = 1.0,
    table_height_m: float = 0.4,
) -> Flight:
    """At ``altitude_m`` fly 2 m forward over a table (out of view at the start), hover over it,
    and come back. ``fault`` marks the frames above the table (where a range sensor would jump)."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    x = 2.0 * (_smooth_step(t, 3.0, 11.0) - _smooth_step(t, 18.0, 26.0))
    y = _wander(t, 0.03, rng)
    z = altitude_m + _wander(t, 0.03, rng)
    pos = np.column_stack([x, y - y[0], z - z[0] + altitude_m])
    table = BoxSettings(
        x_min_m=1.1, x_max_m=2.6, y_min_m=-0.6, y_max_m=0.6, height_m=table_height_m
    )
    fault = (pos[:, 0] >= table.x_min_m) & (pos[:, 0] <= table.x_max_m)
    yaw = np.radians(2.0) * np.sin(2 * math.pi * t / rng.uniform(10.0, 20.0))
    return _finish("table-pass", t, pos, yaw, fault, WorldSettings(boxes=[table]))


def render_flight(
    flight: Flight, camera: CameraSettings, seed: int, jpeg_quality: int | None = None
) -> Iterator[np.ndarray]:
    """The camera frames of ``flight`` (grey uint8), optionally through a JPEG round trip."""
    renderer = Renderer(camera, flight.world, seed)
    for pos, q, vel in zip(flight.pos_m, flight.q_body_to_world, flight.vel_m_s, strict=True):
        img = renderer.render(pos, q, vel)
        if jpeg_quality is not None:
            _, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality])
            img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
        yield img


def _quat_multiply(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product of (N, 4) quaternion arrays."""
    w1, x1, y1, z1 = a.T
    w2, x2, y2, z2 = b.T
    return np.column_stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def imu_attitude(
    flight: Flight,
    rng: np.random.Generator,
    bias_deg: float = 0.3,
    noise_deg: float = 0.1,
    yaw_drift_deg_s: float = 0.02,
) -> FloatArray:
    """What an autopilot's attitude estimate would report (N, 4): the truth with a constant
    roll/pitch bias (1-sigma ``bias_deg``), white noise and a yaw drift (world-frame errors)."""
    n = len(flight.t_s)
    bias = rng.normal(0.0, bias_deg, 2)
    roll = np.radians(bias[0] + rng.normal(0.0, noise_deg, n))
    pitch = np.radians(bias[1] + rng.normal(0.0, noise_deg, n))
    yaw = np.radians(yaw_drift_deg_s * (flight.t_s - flight.t_s[0]) + rng.normal(0.0, noise_deg, n))
    return _quat_multiply(euler_to_quat(roll, pitch, yaw), flight.q_body_to_world)
