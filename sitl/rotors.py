"""Four rotors in X configuration: geometry, motor lag, thrust limits and the mixer.

Body frame FLU. Rotor i sits at ``(x_i, y_i, 0)`` with ``x_i, y_i = +-l / sqrt(2)``, in the order
front-left, rear-left, rear-right, front-right. Rotor thrust acts along body +z; a rotor's
drag torque on the body is ``yaw_sign_i * k_q * T_i`` about body z (``k_q`` =
``torque_to_thrust_m``), with front-left/rear-right spinning clockwise seen from above
(yaw_sign +1) and the other two counter-clockwise (-1).

Motor dynamics: each rotor's thrust follows its command with a first-order lag of time constant
``tau``. Over one physics step with a held command ``c`` the exact solution is
``T(t) = c + (T0 - c) * exp(-t / tau)``, so the step needs no extra state integration.
"""

from __future__ import annotations

import math

from core.vehicle_settings import VehicleSettings

ROTOR_X_SIGNS = (1.0, -1.0, -1.0, 1.0)
ROTOR_Y_SIGNS = (1.0, 1.0, -1.0, -1.0)
YAW_SIGNS = (1.0, -1.0, 1.0, -1.0)


class RotorSet:
    """Four X-configuration rotors with first-order thrust lag and per-rotor thrust limits.

    ``thrust_n`` holds each rotor's current thrust out of ground effect [N];
    ``command_n`` the held thrust commands [N].
    """

    def __init__(self, vehicle: VehicleSettings) -> None:
        if vehicle.n_rotors != 4:
            raise ValueError(f"vehicle.n_rotors: the SITL flies an X quad, not {vehicle.n_rotors}")
        self.arm_offset_m = vehicle.arm_length_m / math.sqrt(2.0)
        self.k_q_m = vehicle.torque_to_thrust_m
        self.time_constant_s = vehicle.motor_time_constant_s
        self.max_thrust_n = vehicle.thrust_to_weight * vehicle.weight_n / 4.0
        self.hover_thrust_n = vehicle.weight_n / 4.0
        self.positions_body_m = tuple(
            (sx * self.arm_offset_m, sy * self.arm_offset_m)
            for sx, sy in zip(ROTOR_X_SIGNS, ROTOR_Y_SIGNS, strict=True)
        )
        self.thrust_n = [0.0, 0.0, 0.0, 0.0]
        self.command_n = [0.0, 0.0, 0.0, 0.0]

    def decays(self, dt_s: float) -> tuple[float, float]:
        """exp(-t/tau) at t = dt/2 and t = dt (0 when there is no lag)."""
        if self.time_constant_s <= 0.0:
            return 0.0, 0.0
        return math.exp(-0.5 * dt_s / self.time_constant_s), math.exp(-dt_s / self.time_constant_s)

    def wrench_profile(
        self, ratios: tuple[float, ...] | list[float]
    ) -> tuple[tuple[float, float, float, float], tuple[float, float, float, float]]:
        """Body wrench ``A + B exp(-t/tau)`` over the coming step, each rotor's thrust scaled by
        its ground-effect thrust ratio: (thrust [N], torque x, y, z [N m]) for A and B."""
        d = self.arm_offset_m
        kq = self.k_q_m
        c0, c1, c2, c3 = (self.command_n[i] * ratios[i] for i in range(4))
        b0, b1, b2, b3 = ((self.thrust_n[i] - self.command_n[i]) * ratios[i] for i in range(4))
        # Torque of a +z force at (x, y, 0) is (y T, -x T, 0); signs from ROTOR_*_SIGNS.
        return (
            (c0 + c1 + c2 + c3, d * (c0 + c1 - c2 - c3), d * (-c0 + c1 + c2 - c3),
             kq * (c0 - c1 + c2 - c3)),
            (b0 + b1 + b2 + b3, d * (b0 + b1 - b2 - b3), d * (-b0 + b1 + b2 - b3),
             kq * (b0 - b1 + b2 - b3)),
        )  # fmt: skip

    def advance_motors(self, decay_full: float) -> None:
        """Move each rotor's thrust along its exact first-order response over one step."""
        t, c = self.thrust_n, self.command_n
        for i in range(4):
            t[i] = c[i] + (t[i] - c[i]) * decay_full

    def stop(self) -> None:
        """Rotors off (disarmed): zero command and thrust."""
        for i in range(4):
            self.thrust_n[i] = 0.0
            self.command_n[i] = 0.0

    def mix(self, thrust_n: float, tx_nm: float, ty_nm: float, tz_nm: float) -> None:
        """Set the rotor commands for a collective thrust [N] and body torques [N m].

        Saturation priority: roll/pitch torque first (scaled down only if the thrust range
        cannot hold it), then collective thrust (shifted to fit), yaw torque last (clipped to
        the headroom that remains). Commands stay within [0, max_thrust_n].
        """
        t_max = self.max_thrust_n
        rx = tx_nm / (4.0 * self.arm_offset_m)
        ry = ty_nm / (4.0 * self.arm_offset_m)
        rp: tuple[float, ...] = (rx - ry, rx + ry, -rx + ry, -rx - ry)
        spread = max(rp) - min(rp)
        if spread > t_max:
            scale = t_max / spread
            rp = tuple(u * scale for u in rp)
        base = min(max(thrust_n, 0.0), 4.0 * t_max) / 4.0
        lo, hi = base + min(rp), base + max(rp)
        if lo < 0.0:
            base -= lo
        elif hi > t_max:
            base -= hi - t_max
        cmd = [base + u for u in rp]
        yaw = tz_nm / (4.0 * self.k_q_m) if self.k_q_m > 0.0 else 0.0
        limit = abs(yaw)
        for i in range(4):
            up = YAW_SIGNS[i] * (1.0 if yaw >= 0.0 else -1.0) > 0.0
            room = t_max - cmd[i] if up else cmd[i]
            limit = min(limit, max(room, 0.0))
        yaw = math.copysign(limit, yaw)
        for i in range(4):
            self.command_n[i] = min(max(cmd[i] + YAW_SIGNS[i] * yaw, 0.0), t_max)
