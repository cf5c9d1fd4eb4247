"""Outer-loop laws: PD (5.22), FTC 1 (5.27-5.28), FTC 2 (5.29-5.31), multi-controller (Alg. 1)."""

from __future__ import annotations

import pytest

from plugins.base import NO_DETECTION, AltitudeMeasurements, Detection, OuterLoop, Reference
from plugins.controllers import CONTROLLERS
from plugins.controllers.ftc1 import FTC1
from plugins.controllers.ftc2 import FTC2
from plugins.controllers.multi import MultiController
from plugins.controllers.pd import PD
from plugins.detectors.residual import ResidualDetector


def meas(t: float, y_v: float, y_i: float = 0.0, t_v: float | None = None) -> AltitudeMeasurements:
    return AltitudeMeasurements(t_s=t, y_r_m=y_v, y_i_m_s=y_i, y_v_m=y_v, t_v_s=t_v)


def fault(r2: float, delta: float = 0.0) -> Detection:
    return Detection(fault=True, j=1.0, residual=(delta, r2), delta_m=delta, delta_rate_m_s=r2)


def test_registry_has_every_law_with_the_outer_loop_interface():
    assert {"pd", "ftc1", "ftc2", "multi"} <= set(CONTROLLERS.names())
    for name in ("pd", "ftc1", "ftc2", "multi"):
        assert isinstance(CONTROLLERS.create(name), OuterLoop)


def test_pd_law_uses_real_vision_interval_and_feed_forward():
    pd = PD(kp1=1.0, kd1=0.1)
    ref = Reference(z_m=0.5, vz_m_s=0.1)
    pd.update(meas(0.0, 1.0), ref, NO_DETECTION)
    u = pd.update(meas(0.08, 0.984), ref, NO_DETECTION)  # y_v rate -0.2 m/s over 0.08 s
    assert u == pytest.approx(1.0 * (0.5 - 0.984) + 0.1 * (0.1 + 0.2) + 0.1)


def test_pd_holds_the_rate_of_a_held_vision_sample():
    pd = PD(kp1=0.0 + 1e-9, kd1=1.0)
    ref = Reference(z_m=0.0)
    pd.update(meas(0.0, 1.0, t_v=0.0), ref, NO_DETECTION)
    u1 = pd.update(meas(0.1, 0.9, t_v=0.1), ref, NO_DETECTION)
    u2 = pd.update(meas(0.15, 0.9, t_v=0.1), ref, NO_DETECTION)  # no new sample
    assert u1 == pytest.approx(1.0, abs=1e-6) and u2 == pytest.approx(u1)


def test_pd_saturates_and_rejects_bad_gains():
    assert PD(max_vz_m_s=0.3).update(meas(0.0, 5.0), Reference(0.5), NO_DETECTION) == -0.3
    with pytest.raises(ValueError, match="kp1"):
        PD(kp1=-1.0)


@pytest.mark.parametrize(
    ("asymmetry", "delta", "r2", "gain"),
    [
        ("fault", 0.1, 0.4, 0.3),  # upward fault growing
        ("fault", 0.1, -0.4, 0.3),  # upward fault shrinking: still ka+
        ("fault", -0.1, -0.4, 0.1),  # downward fault growing
        ("fault", -0.1, 0.4, 0.1),  # downward fault shrinking: still ka-
        ("rate", -0.1, 0.4, 0.3),  # rate keying ignores the fault's sign
        ("rate", 0.1, -0.4, 0.1),
    ],
)
def test_ftc1_adds_asymmetric_residual_term_only_during_faults(
    asymmetry: str, delta: float, r2: float, gain: float
):
    ref = Reference(z_m=0.5)
    pd, ftc1 = PD(), FTC1(ka_pos=0.3, ka_neg=0.1, asymmetry=asymmetry)
    base = pd.update(meas(0.0, 0.45), ref, NO_DETECTION)
    assert ftc1.update(meas(0.0, 0.45), ref, NO_DETECTION) == pytest.approx(base)
    ftc1.reset()
    assert ftc1.update(meas(0.0, 0.45), ref, fault(r2, delta)) == pytest.approx(base + gain * r2)


def test_ftc1_default_keys_on_the_fault_and_registry_builds_both_keyings():
    assert FTC1().asymmetry == "fault"
    rate = CONTROLLERS.create("ftc1", asymmetry="rate")
    assert rate.gain(fault(0.4, -0.1)) == rate.ka_pos
    with pytest.raises(ValueError, match="asymmetry"):
        FTC1(asymmetry="delta")


def test_residual_detector_reports_r1_as_the_fault_estimate():
    det = ResidualDetector()
    det.update(AltitudeMeasurements(t_s=0.0, y_r_m=0.5, y_i_m_s=0.0, y_v_m=0.5))
    d = det.update(AltitudeMeasurements(t_s=0.2, y_r_m=0.62, y_i_m_s=0.1, y_v_m=0.48))
    assert d.delta_m == pytest.approx(0.62 - 0.48) == pytest.approx(d.residual[0])
    assert d.delta_rate_m_s == pytest.approx(0.12 / 0.2 - 0.1) == pytest.approx(d.residual[1])


def test_ftc1_saturates_and_checks_gain_range():
    assert FTC1(max_vz_m_s=0.5).update(meas(0.0, 0.5), Reference(0.5), fault(10.0)) == 0.5
    with pytest.raises(ValueError, match="ka_pos"):
        FTC1(ka_pos=1.5)


def test_ftc2_switches_to_sliding_mode_during_faults():
    ref = Reference(z_m=0.5, az_m_s2=0.05)
    ftc2, pd = FTC2(ke=1.7, ks=0.01), PD()
    seq = [meas(0.0, 0.60), meas(0.05, 0.58)]  # e = -0.08, e_dot = +0.4
    for m in seq:
        u_pd = pd.update(m, ref, NO_DETECTION)
    ftc2.update(seq[0], ref, NO_DETECTION)
    e, e_dot = 0.5 - 0.58, 0.4
    s = e_dot + 1.7 * e
    assert s > 0.0
    assert ftc2.update(seq[1], ref, fault(0.0)) == pytest.approx(0.05 + 1.7 * e_dot + 0.01)
    ftc2.reset()
    ftc2.update(seq[0], ref, NO_DETECTION)
    assert ftc2.update(seq[1], ref, NO_DETECTION) == pytest.approx(u_pd)


def test_ftc2_sign_term_vanishes_on_the_surface_and_output_saturates():
    ftc2 = FTC2(ke=2.0, ks=0.01)
    assert ftc2.update(meas(0.0, 0.5), Reference(0.5), fault(0.0)) == 0.0  # s = 0
    ftc2 = FTC2(max_vz_m_s=0.2)
    ftc2.update(meas(0.0, 1.0), Reference(0.5), NO_DETECTION)
    assert ftc2.update(meas(0.05, 0.9), Reference(0.5), fault(0.0)) == 0.2


def multi_step(mc: MultiController, t: float, z: float, v: float) -> float:
    return mc.update(meas(t, z, y_i=v, t_v=t), Reference(z_m=0.5), NO_DETECTION)


def test_multi_defaults_are_eq_5_3_and_table_5_2():
    mc = MultiController()
    assert (mc.pd.kp1, mc.pd.kd1) == (0.5, 0.02)
    assert (mc.ul1, mc.ul2, mc.vl, mc.dvl, mc.k1, mc.k2, mc.k3) == (
        0.1, 0.0, 0.0, 0.06, 0.5, 0.12, -0.12
    )  # fmt: skip
    assert mc.u2_limit == 0.5


def test_multi_uses_pd_far_from_the_reference():
    mc = MultiController(kp1=1.0, kd1=0.1)
    assert multi_step(mc, 0.0, 0.8, -0.3) == pytest.approx(-0.3) and not mc.u2_active


def test_multi_switches_integrates_with_k1_k2_k3_and_releases():
    mc = MultiController(kp1=1.0, kd1=0.0)  # u1 = z_ref - y_v exactly
    # 5 cm below the reference, commanded up (u1 = 0.05 < ul1), moving down: u2 = e_dot
    assert multi_step(mc, 0.00, 0.45, -0.10) == pytest.approx(0.10) and mc.u2_active
    assert multi_step(mc, 0.05, 0.45, -0.12) == pytest.approx(0.10 + 0.5 * 0.12)  # dv < 0: k1
    u = mc.u2
    assert multi_step(mc, 0.10, 0.45, -0.02) == pytest.approx(u + 0.12 * 0.02)  # dv > dvl: k2
    u = mc.u2
    assert multi_step(mc, 0.15, 0.45, -0.01) == pytest.approx(u - 0.12 * 0.01)  # else: k3
    held = mc.u2
    assert multi_step(mc, 0.20, 0.46, 0.05) == pytest.approx(held)  # moving up: hold
    assert multi_step(mc, 0.25, 0.52, -0.01) == pytest.approx(-0.02)  # u1 <= ul2: back to u1
    assert not mc.u2_active and not mc.flag_pos


def test_multi_holds_the_last_output_not_u2_after_an_early_return():
    """Algorithm 1 leaves u(k) unassigned while a flag is set and the vehicle moves the
    commanded way: the output u(k-1) is held, which after an early return (|u1| >= ul1,
    flags kept) is that step's u1, not u2."""
    mc = MultiController(kp1=1.0, kd1=0.0)
    assert multi_step(mc, 0.00, 0.45, -0.10) == pytest.approx(0.10)  # enter: u2 = e_dot
    assert multi_step(mc, 0.05, 0.30, -0.10) == pytest.approx(0.20)  # |u1| >= ul1: u1
    assert mc.flag_pos and mc.u2 == pytest.approx(0.10)
    assert multi_step(mc, 0.10, 0.45, 0.05) == pytest.approx(0.20)  # hold u(k-1)
    assert mc.u2_active
    assert multi_step(mc, 0.15, 0.50, 0.05) == pytest.approx(0.0)  # u1 = 0 <= ul2: release
    assert not mc.flag_pos


def test_multi_mirror_branch_and_windup_limit():
    mc = MultiController(kp1=1.0, kd1=0.0, u2_limit=0.5)
    assert multi_step(mc, 0.0, 0.55, 2.0) == pytest.approx(-0.5)  # u2 = e_dot = -2 -> -0.5
    assert mc.flag_neg and mc.u2 == -0.5
    assert multi_step(mc, 0.05, 0.55, -0.1) == pytest.approx(-0.5)  # moving down: hold
    assert multi_step(mc, 0.10, 0.49, 0.0) == pytest.approx(0.01)  # u1 >= -ul2: u1
    assert not mc.flag_neg


def test_multi_rejects_gains_that_break_the_switching_logic():
    with pytest.raises(ValueError, match="k1 > k2"):
        MultiController(k3=0.1)
