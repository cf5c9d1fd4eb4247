"""The accelerometer feels the floor stopping the vehicle: an integrated IMU ends at rest."""

from __future__ import annotations

from core.settings import load_settings
from sitl.vehicle import SimVehicle


def test_integrated_accelerometer_ends_at_rest_after_a_drop_onto_the_floor() -> None:
    v = SimVehicle.from_settings(load_settings(overrides={"altimeter.fault.name": "none"}), 0)
    v.hover_at((0.0, 0.0, 0.3))
    v.disarm(forced=True)  # motors off: it falls ~0.25 m and hits the floor at ~2 m/s
    g, dt = v._g, v.dt_s
    vz_imu, fastest = 0.0, 0.0
    for _ in range(round(1.0 / dt)):
        v.step(1)
        v.measure_imu()
        vz_imu += (v.imu.accel_body_m_s2[2] - g) * dt  # level: body z (FLU) = world z
        fastest = min(fastest, vz_imu)
    assert v.on_ground and v.body.vz == 0.0
    assert fastest < -1.5  # it did fall
    assert abs(vz_imu) < 0.05  # and the impact was felt (without it: vz_imu ~ -2 m/s)
