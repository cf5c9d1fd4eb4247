"""The closed-loop residual channel: logged setpoints replayed through the simulator's inner loop.

Every ``HORIZON_S`` the replay is reset from the log (height and vertical speed from truth or
vision, the PI integral trimmed to the logged thrust command, or to hover when there is none)
and then runs on its own for one horizon: the inner velocity PI of thesis eq. (5.23)
(``core.vertical_pi``) on a fault-free altimeter (the replayed height), the nominal motor
lag and ground effect, and the logged ``vz_cmd``. The residual is the logged height minus the
k-step prediction. It shows what an effect does to the controlled flight (an altimeter fault
moves the vehicle against it); the effects themselves are judged on the dynamics and sensor
channels, so a cause is not counted twice. Known limit: on clean simulated flights the
1 s replay still drifts from the 6-DOF vehicle by a few cm (RMS ~5 cm on the test flights of
tests/simgap/test_diagnose_pipeline.py), so its significance is a consequence indicator, not a gap.
"""

from __future__ import annotations

import math

import numpy as np

from core.vertical_pi import VerticalVelocityPI
from simgap.channels import Channel, FlightSignals, nominal_ground_ratio
from simgap.vehicle import VehicleDescription

HORIZON_S = 1.0
INNER_PERIOD_S = 0.01
KP_VZ = 10.0
KI_VZ = 10.0
"""The thesis's inner-loop gains k_p2 = k_i2 = 10 (config.yaml inner_loop defaults)."""


def closed_loop_channel(
    sig: FlightSignals, vehicle: VehicleDescription, max_thrust_n: float | None
) -> Channel | None:
    """The closed-loop channel of one log, or None without vz_cmd or a height reference."""
    log = sig.log
    if not log.has("vz_cmd") or sig.height_source == "alt":
        return None
    g, m = vehicle.airframe.gravity_m_s2, vehicle.airframe.mass_kg
    t = sig.t
    vz_cmd = np.interp(t, log["t"], log["vz_cmd"])
    cmd = sig.cmd
    pred = np.empty(len(t))
    steps_per_sample = max(1, round(float(np.median(np.diff(t))) / INNER_PERIOD_S))
    dt = float(np.median(np.diff(t))) / steps_per_sample
    horizon = max(1, round(HORIZON_S / float(np.median(np.diff(t)))))
    pi = VerticalVelocityPI(kp=KP_VZ, ki=KI_VZ)
    ge = nominal_ground_ratio(vehicle, np.linspace(0.0, 4.0, 4001))
    tau = vehicle.airframe.motor_time_constant_s
    alpha = 1.0 if tau <= 0.0 else -math.expm1(-dt / tau)
    z = vz = f = 0.0
    for i in range(len(t)):
        if i % horizon == 0:
            z, vz = float(sig.height_m[i]), float(sig.vz_m_s[i])
            trim = -g + g / _ratio(ge, z)
            if cmd is not None and max_thrust_n is not None:
                trim = max_thrust_n * float(cmd[i]) / m - g
            pi.reset(trim_accel_m_s2=trim)
            pi.vz_m_s = vz  # the PI's rate estimate before its first new reading
            f = trim + g
        pred[i] = z
        for _ in range(steps_per_sample):
            u = pi.update(float(vz_cmd[i]), z, dt)
            f += (u + g - f) * alpha  # motor lag on the specific thrust
            a = f * _ratio(ge, z) - g
            vz += a * dt
            z = max(z + vz * dt, 0.0)
    return Channel(
        name="closed_loop",
        log=log.name,
        t=t,
        measured=sig.height_m,
        nominal=pred,
        height_m=sig.height_m,
        vz_m_s=sig.vz_m_s,
        source=f"{sig.height_source} - inner-loop replay reset every {HORIZON_S:g} s",
    )


def _ratio(table: np.ndarray, z_m: float) -> float:
    """Nominal GE ratio from a 1 mm table over 0..4 m (1 beyond)."""
    if not math.isfinite(z_m) or z_m >= 4.0:
        return 1.0
    return float(table[int(max(z_m, 0.0) * 1000.0)])
