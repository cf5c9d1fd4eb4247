"""The reduced quadrotor model of thesis 4.1 (eq. 4.1, Table 4.2) under the PD law (4.15), with
the cost (4.16) carried as a ninth state (4.17), fixed-step RK4, and the adjoint gradient
(4.5)-(4.6).

State x = [z, w, phi, theta, psi, p, q, r, J] (m, m/s, rad, rad/s, cost); gains
k = [kp1, kp2, kp3, kp4, kd1, kd2, kd3, kd4]; references (z_ref, phi_ref, theta_ref, psi_ref).
Eq. (4.1) as printed, X configuration:

    z' = w,  w' = U1 cos(phi) cos(theta) / m - g
    phi' = (p cos(theta) + q sin(phi) sin(theta) + r cos(phi) sin(theta)) / cos(theta)
    theta' = q cos(phi) + r sin(phi)
    psi' = (q sin(phi) + r cos(phi)) / cos(theta)
    p' = (sqrt2 l U2 + q r (Iy - Iz)) / Ix,  q' = (sqrt2 l U3 + p r (Iz - Ix)) / Iy,
    r' = (sqrt2 U4 + q p (Ix - Iy)) / Iz

The usual Euler kinematics have theta' = q cos(phi) - r sin(phi); the printed "+" is kept
because it is what the thesis computed: the Table 4.3 gains give J = 0.84505 and 0.79049 with
it (the thesis: 0.8450 and 0.7904), 0.8380 and 0.8094 with "-".
PD (4.15): U1 = kp1 (z_ref - z) - kd1 z', U2 = kp2 (phi_ref - phi) - kd2 phi', ... (no gravity
feed-forward, hence the steady height z_ref - m g / kp1).

Optional test signals (thesis 4.3.1), one value per step held over the step: ``z_ref_signal``
[m] added to z_ref, ``rate_disturbance`` (n, 3) [rad/s^2] added to p', q', r',
``input_disturbance`` (n, 4) [N, N, N, N m] added to U1..U4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import simpson

SQRT2 = math.sqrt(2.0)
THESIS_TABLE_4_3: dict[str, dict[str, Any]] = {
    "approximated": {
        "gains": (50.0314, 16.4364, 14.9931, 6.4145, 14.6970, 1.9649, 5.3477, 4.7844),
        "J": 0.8450,
    },
    "analytic": {
        "gains": (37.6668, 12.9335, 9.4117, 4.7500, 3.8609, 1.2023, 1.2232, 0.2196),
        "J": 0.7904,
    },
}
"""Thesis Table 4.3: PD gains (kp1..kp4, kd1..kd4) and J(u*) by CG with the approximated
(first-order difference) and the analytic (adjoint) gradient."""
GAIN_NAMES = ("kp1", "kp2", "kp3", "kp4", "kd1", "kd2", "kd3", "kd4")
N_STATE = 9
N_GAIN = 8


@dataclass(frozen=True, slots=True)
class ReducedModel:
    """Table 4.2: g [m/s^2], m [kg], l motor-to-CM [m], Ix, Iy, Iz [kg m^2]."""

    g: float = 9.81
    m: float = 1.0
    l: float = 0.24  # noqa: E741
    ix: float = 0.08
    iy: float = 0.08
    iz: float = 0.08


@dataclass(frozen=True, eq=False)
class PDTuning:
    """The Table 4.3 set-up (4.1.6): x0 = (0, 0, pi/4, pi/4, pi/4, 0, 0, 0), references
    (1, 0, 0, pi/6), R = 1e-5, 0 to 5 s in steps of 0.01 s."""

    model: ReducedModel = field(default_factory=ReducedModel)
    x0: tuple[float, ...] = (0.0, 0.0, math.pi / 4, math.pi / 4, math.pi / 4, 0.0, 0.0, 0.0)
    refs: tuple[float, float, float, float] = (1.0, 0.0, 0.0, math.pi / 6)
    r_weight: float = 1e-5
    duration_s: float = 5.0
    dt_s: float = 0.01
    z_ref_signal: np.ndarray | None = None
    rate_disturbance: np.ndarray | None = None
    input_disturbance: np.ndarray | None = None

    def __post_init__(self) -> None:
        if len(self.x0) != 8:
            raise ValueError(f"x0 needs the 8 model states, got {len(self.x0)}")
        if not 0.0 < self.dt_s < self.duration_s:
            raise ValueError("need 0 < dt_s < duration_s")
        n = self.n_steps
        for name, width in (("z_ref_signal", None), ("rate_disturbance", 3),
                            ("input_disturbance", 4)):  # fmt: skip
            arr = getattr(self, name)
            if arr is None:
                continue
            shape = (n,) if width is None else (n, width)
            if np.shape(arr) != shape:
                raise ValueError(f"{name} must have shape {shape}, got {np.shape(arr)}")

    @property
    def n_steps(self) -> int:
        return round(self.duration_s / self.dt_s)

    def step_inputs(self, i: int) -> tuple[float, tuple[float, ...], tuple[float, ...]]:
        """(z_ref, rate disturbance, input disturbance) held over step ``i``."""
        zr = self.refs[0] + (0.0 if self.z_ref_signal is None else float(self.z_ref_signal[i]))
        dr = (0.0,) * 3 if self.rate_disturbance is None else tuple(self.rate_disturbance[i])
        du = (0.0,) * 4 if self.input_disturbance is None else tuple(self.input_disturbance[i])
        return zr, dr, du


def _euler_rates(ph: float, th: float, p: float, q: float, r: float) -> tuple[float, float, float]:
    sph, cph, cth = math.sin(ph), math.cos(ph), math.cos(th)
    a = q * sph + r * cph
    return p + a * math.tan(th), q * cph + r * sph, a / cth


def rhs(
    x: tuple[float, ...], k: tuple[float, ...], zr: float, refs: tuple[float, ...],
    dr: tuple[float, ...], du: tuple[float, ...], pen: float, mdl: ReducedModel,
) -> tuple[float, ...]:  # fmt: skip
    """x' of the closed loop (4.1) + (4.15) + (4.17); ``pen`` = R sum(k^2)."""
    z, w, ph, th, ps, p, q, r = x[:8]
    kp1, kp2, kp3, kp4, kd1, kd2, kd3, kd4 = k
    dph, dth, dps = _euler_rates(ph, th, p, q, r)
    ez, eph, eth, eps = zr - z, refs[1] - ph, refs[2] - th, refs[3] - ps
    u1 = kp1 * ez - kd1 * w + du[0]
    u2 = kp2 * eph - kd2 * dph + du[1]
    u3 = kp3 * eth - kd3 * dth + du[2]
    u4 = kp4 * eps - kd4 * dps + du[3]
    return (
        w,
        u1 * math.cos(ph) * math.cos(th) / mdl.m - mdl.g,
        dph,
        dth,
        dps,
        (SQRT2 * mdl.l * u2 + q * r * (mdl.iy - mdl.iz)) / mdl.ix + dr[0],
        (SQRT2 * mdl.l * u3 + p * r * (mdl.iz - mdl.ix)) / mdl.iy + dr[1],
        (SQRT2 * u4 + q * p * (mdl.ix - mdl.iy)) / mdl.iz + dr[2],
        ez * ez + eph * eph + eth * eth + eps * eps + pen,
    )


def simulate(prob: PDTuning, gains: tuple[float, ...] | np.ndarray) -> np.ndarray:
    """RK4 trajectory, shape (n_steps + 1, 9); the last column is the running cost."""
    k = tuple(float(v) for v in gains)
    if len(k) != N_GAIN:
        raise ValueError(f"need {N_GAIN} gains (kp1..kp4, kd1..kd4), got {len(k)}")
    pen = prob.r_weight * sum(v * v for v in k)
    h, mdl, refs = prob.dt_s, prob.model, prob.refs
    x = (*(float(v) for v in prob.x0), 0.0)
    out = np.empty((prob.n_steps + 1, N_STATE))
    out[0] = x
    for i in range(prob.n_steps):
        zr, dr, du = prob.step_inputs(i)
        args = (k, zr, refs, dr, du, pen, mdl)
        k1 = rhs(x, *args)
        k2 = rhs(tuple(a + 0.5 * h * b for a, b in zip(x, k1, strict=True)), *args)
        k3 = rhs(tuple(a + 0.5 * h * b for a, b in zip(x, k2, strict=True)), *args)
        k4 = rhs(tuple(a + h * b for a, b in zip(x, k3, strict=True)), *args)
        x = tuple(
            a + h / 6.0 * (b + 2.0 * c + 2.0 * d + e)
            for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True)
        )
        if not math.isfinite(x[8]) or abs(x[8]) > 1e12:
            out[i + 1 :] = math.inf
            return out
        out[i + 1] = x
    return out


def cost(prob: PDTuning, gains: tuple[float, ...] | np.ndarray) -> float:
    """J(u) of (4.16) = x9(t_f); inf when the closed loop diverges."""
    return float(simulate(prob, gains)[-1, 8])


def jacobians(
    x: np.ndarray, k: tuple[float, ...], zr: float, refs: tuple[float, ...], r_weight: float,
    mdl: ReducedModel, du: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0),
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(f_x (9 x 9), f_k (9 x 8)) of ``rhs`` at ``x`` (analytic partial derivatives)."""
    z, w, ph, th, ps, p, q, r = (float(v) for v in x[:8])
    kp1, kp2, kp3, kp4, kd1, kd2, kd3, kd4 = k
    sph, cph, sth, cth = math.sin(ph), math.cos(ph), math.sin(th), math.cos(th)
    tth = sth / cth
    a, a_ph = q * sph + r * cph, q * cph - r * sph
    dph, dth, dps = p + a * tth, q * cph + r * sph, a / cth
    # partials of the Euler rates: index 2 phi, 3 theta, 5 p, 6 q, 7 r
    g_dph = {2: a_ph * tth, 3: a / cth**2, 5: 1.0, 6: sph * tth, 7: cph * tth}
    g_dth = {2: -q * sph + r * cph, 6: cph, 7: sph}
    g_dps = {2: a_ph / cth, 3: a * sth / cth**2, 6: sph / cth, 7: cph / cth}
    ez, eph, eth, eps = zr - z, refs[1] - ph, refs[2] - th, refs[3] - ps
    u1 = kp1 * ez - kd1 * w + du[0]
    fx = np.zeros((N_STATE, N_STATE))
    fx[0, 1] = 1.0
    cc = cph * cth / mdl.m
    fx[1, 0], fx[1, 1] = -kp1 * cc, -kd1 * cc
    fx[1, 2], fx[1, 3] = -u1 * sph * cth / mdl.m, -u1 * cph * sth / mdl.m
    for j, v in g_dph.items():
        fx[2, j] = v
    for j, v in g_dth.items():
        fx[3, j] = v
    for j, v in g_dps.items():
        fx[4, j] = v
    for row, (kp, kd, g, col, scale) in enumerate(
        (
            (kp2, kd2, g_dph, 2, SQRT2 * mdl.l / mdl.ix),
            (kp3, kd3, g_dth, 3, SQRT2 * mdl.l / mdl.iy),
            (kp4, kd4, g_dps, 4, SQRT2 / mdl.iz),
        ),
        start=5,
    ):
        fx[row, col] -= scale * kp
        for j, v in g.items():
            fx[row, j] -= scale * kd * v
    fx[5, 6] += r * (mdl.iy - mdl.iz) / mdl.ix
    fx[5, 7] += q * (mdl.iy - mdl.iz) / mdl.ix
    fx[6, 5] += r * (mdl.iz - mdl.ix) / mdl.iy
    fx[6, 7] += p * (mdl.iz - mdl.ix) / mdl.iy
    fx[7, 5] += q * (mdl.ix - mdl.iy) / mdl.iz
    fx[7, 6] += p * (mdl.ix - mdl.iy) / mdl.iz
    fx[8, 0], fx[8, 2], fx[8, 3], fx[8, 4] = -2 * ez, -2 * eph, -2 * eth, -2 * eps
    fk = np.zeros((N_STATE, N_GAIN))
    fk[1, 0], fk[1, 4] = cc * ez, -cc * w
    fk[5, 1], fk[5, 5] = SQRT2 * mdl.l / mdl.ix * eph, -SQRT2 * mdl.l / mdl.ix * dph
    fk[6, 2], fk[6, 6] = SQRT2 * mdl.l / mdl.iy * eth, -SQRT2 * mdl.l / mdl.iy * dth
    fk[7, 3], fk[7, 7] = SQRT2 / mdl.iz * eps, -SQRT2 / mdl.iz * dps
    fk[8, :] = 2.0 * r_weight * np.asarray(k)
    return fx, fk


def adjoint_gradient(
    prob: PDTuning, gains: tuple[float, ...] | np.ndarray
) -> tuple[float, np.ndarray]:
    """(J, dJ/dk) by the co-state method (4.5)-(4.6): lambda' = -f_x^T lambda backwards from
    lambda(t_f) = [0, ..., 0, 1] with RK4 (the state at half steps from the cubic Hermite
    interpolant of the stored trajectory), then dJ/dk = int f_k^T lambda dt by Simpson's rule."""
    k = tuple(float(v) for v in gains)
    traj = simulate(prob, k)
    if not np.all(np.isfinite(traj)):
        return math.inf, np.full(N_GAIN, math.nan)
    h, mdl, refs, rw = prob.dt_s, prob.model, prob.refs, prob.r_weight
    pen = rw * sum(v * v for v in k)
    n = prob.n_steps
    lam = np.zeros(N_STATE)
    lam[8] = 1.0
    integrand = np.empty((n + 1, N_GAIN))

    def f_at(x: np.ndarray, i: int) -> np.ndarray:
        zr, dr, du = prob.step_inputs(i)
        return np.asarray(rhs(tuple(x), k, zr, refs, dr, du, pen, mdl))

    def jac(x: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray]:
        zr, _, du = prob.step_inputs(i)
        return jacobians(x, k, zr, refs, rw, mdl, du)

    integrand[n] = jac(traj[n], n - 1)[1].T @ lam
    for i in range(n - 1, -1, -1):
        x_lo, x_hi = traj[i], traj[i + 1]
        x_mid = 0.5 * (x_lo + x_hi) + h / 8.0 * (f_at(x_lo, i) - f_at(x_hi, i))
        fx_hi, _ = jac(x_hi, i)
        fx_mid, _ = jac(x_mid, i)
        fx_lo, fk_lo = jac(x_lo, i)
        k1 = fx_hi.T @ lam
        k2 = fx_mid.T @ (lam + 0.5 * h * k1)
        k3 = fx_mid.T @ (lam + 0.5 * h * k2)
        k4 = fx_lo.T @ (lam + h * k3)
        lam = lam + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        integrand[i] = fk_lo.T @ lam
    return float(traj[-1, 8]), simpson(integrand, dx=h, axis=0)
