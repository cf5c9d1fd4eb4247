"""The full quadrotor model (4.20)-(4.22) under the backstepping position (4.23)-(4.24) and
attitude (4.25)-(4.29) laws, with the cost (4.30) carried as a state; fixed-step RK4 (thesis
4.2, Table 4.5 parameters).

State: p (3, world, z up) [m], p' [m/s], eta = (phi, theta, psi) [rad], omega (body) [rad/s],
the disturbance estimates k_u (3) [N] and k_tau (3) [N m], and the running cost.
Tuned gains x = (Kp, Kv, K_eta, K_omega) diagonals (12, as Table 4.6); gamma_u, gamma_tau fixed.

Position law (4.24): u_d = -k_u + m [p''_ref - (Kp + Kv) e_p' - (1 + Kv Kp) e_p], k_u' = gamma_u
e_v / m, e_v = e_p' + Kp e_p; its attitude and thrust references from (4.25)-(4.27) (the
collective u_z + m g is kept >= 1e-3 m g). Attitude law (4.29) as printed: tau = -k_tau +
omega x I omega + I [B^-1 eta''_d - B^-1 B' omega - (B^-1 K_eta + K_omega B^-1) e_eta' -
(B^-1 + K_omega B^-1 K_eta) e_eta], k_tau' = gamma_tau I^-1 e_omega, e_omega = B^-1 (e_eta' +
K_eta e_eta). The reference derivatives p'_ref, p''_ref, eta'_ref, eta''_ref are not fed
forward (zero): the thesis does not say how it formed them. The thrust and torques act at once
(no actuator dynamics, as in the thesis).

Test signals (4.2.6): ``reference_signal`` (n, 3) [m] added to p_ref and ``torque_disturbance``
(n, 3) [N m] added to tau, one value per step, held over the step (Fig. 4-4).
Cost (4.30): int |p - p_ref|^2 + |eta - eta_ref|^2 + r tr(K'K over all six gain matrices) dt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

N_GAIN = 12


@dataclass(frozen=True, slots=True)
class FullModel:
    """Table 4.5: m [kg], Ix, Iy, Iz [kg m^2], g [m/s^2]."""

    m: float = 0.9
    ix: float = 0.1167
    iy: float = 0.1105
    iz: float = 0.2218
    g: float = 9.81


@dataclass(frozen=True, eq=False)
class BacksteppingTuning:
    """A run of (4.20) from rest at the origin to ``p_ref`` / ``psi_ref`` over ``duration_s``
    with RK4 steps of ``dt_s`` (the thesis: h = 0.02 s, 10 s); cost weight ``r_weight``."""

    model: FullModel = field(default_factory=FullModel)
    p_ref: tuple[float, float, float] = (1.0, 1.0, 1.0)
    psi_ref: float = 0.0
    gamma_u: tuple[float, float, float] = (1.0, 1.0, 1.0)
    gamma_tau: tuple[float, float, float] = (1.0, 1.0, 1.0)
    r_weight: float = 1e-5
    duration_s: float = 10.0
    dt_s: float = 0.02
    reference_signal: np.ndarray | None = None
    torque_disturbance: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not 0.0 < self.dt_s < self.duration_s:
            raise ValueError("need 0 < dt_s < duration_s")
        for name in ("reference_signal", "torque_disturbance"):
            arr = getattr(self, name)
            if arr is not None and np.shape(arr) != (self.n_steps, 3):
                raise ValueError(f"{name} must have shape {(self.n_steps, 3)}")

    @property
    def n_steps(self) -> int:
        return round(self.duration_s / self.dt_s)


def _rot(ph: float, th: float, ps: float) -> np.ndarray:
    """R(phi, theta, psi) of (4.22), body to world, yaw-pitch-roll."""
    cf, sf, ct, st, cp, sp = (math.cos(ph), math.sin(ph), math.cos(th), math.sin(th),
                              math.cos(ps), math.sin(ps))  # fmt: skip
    return np.array([
        [cp * ct, cp * st * sf - sp * cf, sp * sf + cp * st * cf],
        [sp * ct, cp * cf + sp * st * sf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ])  # fmt: skip


def _b_and_inverse(ph: float, th: float) -> tuple[np.ndarray, np.ndarray]:
    cf, sf, ct, st = math.cos(ph), math.sin(ph), math.cos(th), math.sin(th)
    b = np.array([[1.0, sf * st / ct, cf * st / ct], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])
    b_inv = np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])
    return b, b_inv


def _b_dot(ph: float, th: float, dph: float, dth: float) -> np.ndarray:
    cf, sf, ct, st = math.cos(ph), math.sin(ph), math.cos(th), math.sin(th)
    t, sec2 = st / ct, 1.0 / ct**2
    d_ph = np.array([[0.0, cf * t, -sf * t], [0.0, -sf, -cf], [0.0, cf / ct, -sf / ct]])
    d_th = np.array([[0.0, sf * sec2, cf * sec2], [0.0, 0.0, 0.0],
                     [0.0, sf * st * sec2, cf * st * sec2]])  # fmt: skip
    return d_ph * dph + d_th * dth


def rhs(
    x: np.ndarray, gains: np.ndarray, prob: BacksteppingTuning, p_ref: np.ndarray,
    d_tau: np.ndarray, penalty: float,
) -> np.ndarray:  # fmt: skip
    mdl = prob.model
    kp, kv, keta, kom = gains[0:3], gains[3:6], gains[6:9], gains[9:12]
    p, v, eta, om, ku, ktau = x[0:3], x[3:6], x[6:9], x[9:12], x[12:15], x[15:18]
    inertia = np.array([mdl.ix, mdl.iy, mdl.iz])
    e_p, e_dp = p - p_ref, v
    u = -ku + mdl.m * (-(kp + kv) * e_dp - (1.0 + kv * kp) * e_p)
    psi = eta[2]
    cz = max(u[2] + mdl.m * mdl.g, 1e-3 * mdl.m * mdl.g)
    th_ref = math.atan((u[1] * math.sin(psi) + u[0] * math.cos(psi)) / cz)
    ph_ref = math.atan(math.cos(th_ref) * (u[0] * math.sin(psi) - u[1] * math.cos(psi)) / cz)
    thrust = cz / (math.cos(th_ref) * math.cos(ph_ref))
    eta_ref = np.array([ph_ref, th_ref, prob.psi_ref])
    b, b_inv = _b_and_inverse(eta[0], eta[1])
    deta = b @ om
    e_eta, e_deta = eta - eta_ref, deta
    iom = inertia * om
    tau = (
        -ktau + np.cross(om, iom)
        + inertia * (-(b_inv @ (_b_dot(eta[0], eta[1], deta[0], deta[1]) @ om))
                     - (b_inv @ (keta * e_deta) + kom * (b_inv @ e_deta))
                     - (b_inv @ e_eta + kom * (b_inv @ (keta * e_eta))))
    )  # fmt: skip
    e_v = e_dp + kp * e_p
    e_om = b_inv @ (e_deta + keta * e_eta)
    acc = (_rot(*eta) @ np.array([0.0, 0.0, thrust]) - np.array([0.0, 0.0, mdl.m * mdl.g])) / mdl.m
    dom = (tau + d_tau - np.cross(om, iom)) / inertia
    out = np.empty(19)
    out[0:3], out[3:6], out[6:9], out[9:12] = v, acc, deta, dom
    out[12:15] = np.asarray(prob.gamma_u) * e_v / mdl.m
    out[15:18] = np.asarray(prob.gamma_tau) * e_om / inertia
    out[18] = float(e_p @ e_p + e_eta @ e_eta) + penalty
    return out


def simulate(prob: BacksteppingTuning, gains: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """RK4 trajectory (n_steps + 1, 19); rows after a divergence are inf."""
    k = np.asarray(gains, dtype=np.float64)
    if k.shape != (N_GAIN,):
        raise ValueError(f"need {N_GAIN} gains (Kp, Kv, K_eta, K_omega diagonals), got {k.shape}")
    penalty = prob.r_weight * float(
        k @ k + np.sum(np.square(prob.gamma_u)) + np.sum(np.square(prob.gamma_tau))
    )
    h = prob.dt_s
    x = np.zeros(19)
    out = np.empty((prob.n_steps + 1, 19))
    out[0] = x
    base_ref = np.asarray(prob.p_ref, dtype=np.float64)
    zero3 = np.zeros(3)
    for i in range(prob.n_steps):
        ref = base_ref if prob.reference_signal is None else base_ref + prob.reference_signal[i]
        dt = zero3 if prob.torque_disturbance is None else prob.torque_disturbance[i]
        k1 = rhs(x, k, prob, ref, dt, penalty)
        k2 = rhs(x + 0.5 * h * k1, k, prob, ref, dt, penalty)
        k3 = rhs(x + 0.5 * h * k2, k, prob, ref, dt, penalty)
        k4 = rhs(x + h * k3, k, prob, ref, dt, penalty)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if not np.all(np.isfinite(x)) or abs(x[18]) > 1e12 or np.any(np.abs(x[6:8]) > 1.5):
            out[i + 1 :] = math.inf
            return out
        out[i + 1] = x
    return out


def cost(prob: BacksteppingTuning, gains: np.ndarray | tuple[float, ...]) -> float:
    """J of (4.30); inf when the closed loop diverges or tilts past 1.5 rad."""
    return float(simulate(prob, gains)[-1, 18])
