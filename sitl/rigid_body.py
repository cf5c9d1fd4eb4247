"""6-DOF rigid body integrated with classical RK4 in plain Python floats (the hot path).

Frames: world z up; body FLU; attitude quaternion ``[w, x, y, z]`` body -> world (Hamilton).
The body carries a thrust force along its own +z axis and a body torque, both of the form
``A + B * exp(-t / tau)`` over one step (rotor thrusts following a first-order lag towards held
commands, see :mod:`sitl.rotors`), plus an external world-frame force held over the step
(drag and other effects). Inertia is diagonal (principal axes = body axes).

numpy is avoided on purpose: for 3- and 4-vectors the per-call overhead of numpy dwarfs the
arithmetic, and the state is kept as attributes holding Python floats.
"""

from __future__ import annotations

import math


class RigidBody:
    """Position, velocity, attitude and body rates of a rigid body, advanced by :meth:`step`.

    State attributes (floats, SI): ``px, py, pz`` [m], ``vx, vy, vz`` [m/s] world frame;
    ``qw, qx, qy, qz`` attitude body -> world; ``wx, wy, wz`` body rates [rad/s].
    """

    __slots__ = (
        "_g",
        "_inv_m",
        "_ixx",
        "_iyy",
        "_izz",
        "px",
        "py",
        "pz",
        "qw",
        "qx",
        "qy",
        "qz",
        "vx",
        "vy",
        "vz",
        "wx",
        "wy",
        "wz",
    )

    def __init__(
        self, mass_kg: float, inertia_kg_m2: tuple[float, float, float], gravity_m_s2: float
    ) -> None:
        if mass_kg <= 0.0 or min(inertia_kg_m2) <= 0.0:
            raise ValueError("mass and principal inertias must be positive")
        self._inv_m = 1.0 / mass_kg
        self._ixx, self._iyy, self._izz = (float(i) for i in inertia_kg_m2)
        self._g = float(gravity_m_s2)
        self.px = self.py = self.pz = 0.0
        self.vx = self.vy = self.vz = 0.0
        self.qw, self.qx, self.qy, self.qz = 1.0, 0.0, 0.0, 0.0
        self.wx = self.wy = self.wz = 0.0

    def set_attitude(self, qw: float, qx: float, qy: float, qz: float) -> None:
        """Set the attitude from a (not necessarily unit) quaternion; it is normalised."""
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if not n > 0.0:
            raise ValueError("attitude quaternion must be non-zero and finite")
        self.qw, self.qx, self.qy, self.qz = qw / n, qx / n, qy / n, qz / n

    def _deriv(
        self,
        qw: float,
        qx: float,
        qy: float,
        qz: float,
        wx: float,
        wy: float,
        wz: float,
        f_n: float,
        tx: float,
        ty: float,
        tz: float,
    ) -> tuple[float, float, float, float, float, float, float, float, float, float]:
        """d/dt of (q, body rates) and the thrust acceleration (world) for body thrust f_n."""
        fm = f_n * self._inv_m
        ixx, iyy, izz = self._ixx, self._iyy, self._izz
        return (
            -0.5 * (qx * wx + qy * wy + qz * wz),
            0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy + qz * wx - qx * wz),
            0.5 * (qw * wz + qx * wy - qy * wx),
            (tx - (izz - iyy) * wy * wz) / ixx,
            (ty - (ixx - izz) * wz * wx) / iyy,
            (tz - (iyy - ixx) * wx * wy) / izz,
            2.0 * fm * (qx * qz + qw * qy),
            2.0 * fm * (qy * qz - qw * qx),
            fm * (1.0 - 2.0 * (qx * qx + qy * qy)),
        )

    def step(
        self,
        dt_s: float,
        wrench_a: tuple[float, float, float, float],
        wrench_b: tuple[float, float, float, float],
        decay_half: float,
        decay_full: float,
        ext_force_n: tuple[float, float, float],
    ) -> None:
        """Advance one RK4 step of ``dt_s``.

        The body wrench (thrust along body +z [N], torque x, y, z [N m]) is
        ``wrench_a + wrench_b * d(t)`` with d = 1, ``decay_half``, ``decay_full`` at the start,
        middle and end of the step. ``ext_force_n`` is a world-frame force held over the step.
        """
        fa, txa, tya, tza = wrench_a
        fb, txb, tyb, tzb = wrench_b
        im = self._inv_m
        ax = ext_force_n[0] * im
        ay = ext_force_n[1] * im
        az = ext_force_n[2] * im - self._g
        f0, fh, f1 = fa + fb, fa + fb * decay_half, fa + fb * decay_full
        tx0, txh, tx1 = txa + txb, txa + txb * decay_half, txa + txb * decay_full
        ty0, tyh, ty1 = tya + tyb, tya + tyb * decay_half, tya + tyb * decay_full
        tz0, tzh, tz1 = tza + tzb, tza + tzb * decay_half, tza + tzb * decay_full

        qw, qx, qy, qz = self.qw, self.qx, self.qy, self.qz
        wx, wy, wz = self.wx, self.wy, self.wz
        vx, vy, vz = self.vx, self.vy, self.vz
        h = 0.5 * dt_s
        d = self._deriv

        a1 = d(qw, qx, qy, qz, wx, wy, wz, f0, tx0, ty0, tz0)
        a2 = d(
            qw + h * a1[0], qx + h * a1[1], qy + h * a1[2], qz + h * a1[3],
            wx + h * a1[4], wy + h * a1[5], wz + h * a1[6], fh, txh, tyh, tzh,
        )  # fmt: skip
        a3 = d(
            qw + h * a2[0], qx + h * a2[1], qy + h * a2[2], qz + h * a2[3],
            wx + h * a2[4], wy + h * a2[5], wz + h * a2[6], fh, txh, tyh, tzh,
        )  # fmt: skip
        a4 = d(
            qw + dt_s * a3[0], qx + dt_s * a3[1], qy + dt_s * a3[2], qz + dt_s * a3[3],
            wx + dt_s * a3[4], wy + dt_s * a3[5], wz + dt_s * a3[6], f1, tx1, ty1, tz1,
        )  # fmt: skip
        s = dt_s / 6.0
        qw += s * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0])
        qx += s * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1])
        qy += s * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2])
        qz += s * (a1[3] + 2.0 * (a2[3] + a3[3]) + a4[3])
        n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        self.qw, self.qx, self.qy, self.qz = qw * n, qx * n, qy * n, qz * n
        self.wx = wx + s * (a1[4] + 2.0 * (a2[4] + a3[4]) + a4[4])
        self.wy = wy + s * (a1[5] + 2.0 * (a2[5] + a3[5]) + a4[5])
        self.wz = wz + s * (a1[6] + 2.0 * (a2[6] + a3[6]) + a4[6])
        # Translation: the acceleration depends only on time and attitude, so the RK4 stage
        # velocities are v + h * a1, v + h * a2, v + dt * a3 and position follows from them.
        dvx = a1[7] + 2.0 * (a2[7] + a3[7]) + a4[7]
        dvy = a1[8] + 2.0 * (a2[8] + a3[8]) + a4[8]
        dvz = a1[9] + 2.0 * (a2[9] + a3[9]) + a4[9]
        self.px += dt_s * vx + s * dt_s * (a1[7] + a2[7] + a3[7] + 3.0 * ax)
        self.py += dt_s * vy + s * dt_s * (a1[8] + a2[8] + a3[8] + 3.0 * ay)
        self.pz += dt_s * vz + s * dt_s * (a1[9] + a2[9] + a3[9] + 3.0 * az)
        self.vx = vx + s * dvx + dt_s * ax
        self.vy = vy + s * dvy + dt_s * ay
        self.vz = vz + s * dvz + dt_s * az

    def tilt_cos(self) -> float:
        """cos of the angle between body +z and world +z."""
        return 1.0 - 2.0 * (self.qx * self.qx + self.qy * self.qy)


def world_to_body(
    q: tuple[float, float, float, float], v: tuple[float, float, float]
) -> tuple[float, float, float]:
    """R^T v for the unit quaternion q = (w, x, y, z) body -> world."""
    qw, qx, qy, qz = q
    vx, vy, vz = v
    tx = 2.0 * (qy * vz - qz * vy)
    ty = 2.0 * (qz * vx - qx * vz)
    tz = 2.0 * (qx * vy - qy * vx)
    return (
        vx - qw * tx + (qy * tz - qz * ty),
        vy - qw * ty + (qz * tx - qx * tz),
        vz - qw * tz + (qx * ty - qy * tx),
    )
