"""Scenario specifications for the lock-step runner: the thesis's hover-near-the-ground set-ups.

Built in (``SCENARIOS``): ``hover-ge`` (5.2.3, Table 5.4, simulation), ``multi-controller``
(5.1.3, Table 5.3, MoCap feedback) and ``bebop-hover`` (5.2.3, Table 5.5, Bebop 2 with
vision feedback). ``from_settings`` builds the one ``config.yaml`` names, with its values.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal

from core.vehicle_settings import VehicleSettings
from plugins.base import Detector, OuterLoop
from plugins.controllers import CONTROLLERS
from plugins.detectors import DETECTORS

if TYPE_CHECKING:
    from core.settings import Settings

Improvement = Literal["ratio", "reduction"]
"""How the thesis states an improvement over the baseline: "ratio" = base / x - 1 (5.2.3:
0.0214 / 0.0172 - 1 = 24.41 %), "reduction" = 1 - x / base (5.1.3: 1 - 0.0659 / 0.1082 = 39 %)."""

EPISODE_THRESHOLD_M = 0.05
"""|delta| [m] from which a stochastic GE fault counts as present for detection scoring: its
episodes, not the few-millimetre turbulence that is always on near the ground (thesis 5.2.3:
small deviations "did not affect the vehicle significantly")."""

PRODUCT_DETECTOR = MappingProxyType(
    {
        "delta_on_m": EPISODE_THRESHOLD_M,
        "delta_off_m": 0.045,
        "alpha": None,
        "rate_time_constant_s": 0.1,
        "rate_from": "residual",
    }
)
"""The product's detector settings (``kalman`` plugin) for bebop-hover: flag when the filter's
time-aligned bias estimate exceeds the fault-truth size (0.05 m), release below 0.045 m; the
bias rate decays with 0.1 s between the 0.2 s altimeter samples; FTC 1 adds k_a r2 of eq.
(5.18). Chosen on the 6-DOF twin, seeds 100-119 (evaluation seeds 0-19 differ)."""

STATS = ("rmse", "max_abs_error", "mean_error", "std_error")
"""Height-error statistics a scenario table can show (see ``gcs.record.run_metrics.RunMetrics``)."""


@dataclass(frozen=True, slots=True)
class ControllerSpec:
    """One row of a scenario's table: the controller plugin ``plugin`` built with ``params``;
    ``label`` is the row title."""

    plugin: str
    params: Mapping[str, Any] = field(default_factory=dict)
    label: str = ""
    detector: str | None = None
    """The row's own detector plugin (with ``detector_params``); None: the scenario's."""
    detector_params: Mapping[str, Any] = field(default_factory=dict)


def _frozen(d: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType(dict(d))


THESIS_TABLE_5_4 = _frozen(
    {"pd": {"rmse": 0.0214}, "ftc1": {"rmse": 0.0172}, "ftc2": {"rmse": 0.0155}}
)
"""Thesis Table 5.4: RMSE [m] of the simulated strategies (one run)."""
THESIS_TABLE_5_3 = _frozen(
    {
        "classical": {
            "max_abs_error": 0.2979, "mean_error": -0.0619, "std_error": 0.0888, "rmse": 0.1082
        },
        "multi": {
            "max_abs_error": 0.2248, "mean_error": -0.0354, "std_error": 0.0555, "rmse": 0.0659
        },
    }
)  # fmt: skip
"""Thesis Table 5.3: height error statistics [m] of five real flights per controller."""
THESIS_TABLE_5_5 = _frozen(
    {"pd": {"rmse": 0.0514}, "ftc1": {"rmse": 0.0277}, "ftc2": {"rmse": 0.0474}}
)
"""Thesis Table 5.5: average RMSE [m] of five real Bebop 2 flights per strategy."""


PRODUCT_KA = 0.9
"""k_a+ = k_a- of the product FTC 1 row (thesis: 0 < k_a < 1; the SITL's inner loop acts
alike both ways, so no asymmetry)."""


def _fault_tolerant_rows(
    kp1: float, kd1: float, ka_pos: float, ka_neg: float, ke: float, ks: float, max_vz: float
) -> Mapping[str, ControllerSpec]:
    """PD / FTC 1 (both k_a keyings) / FTC 2 rows with the given gains (thesis 5.2.3)."""
    pd = {"kp1": kp1, "kd1": kd1, "max_vz_m_s": max_vz}
    ftc1 = {**pd, "ka_pos": ka_pos, "ka_neg": ka_neg}
    return _frozen(
        {
            "pd": ControllerSpec("pd", _frozen(pd), "pd"),
            "ftc1": ControllerSpec("ftc1", _frozen({**ftc1, "asymmetry": "fault"}), "ftc1"),
            "ftc1_rate": ControllerSpec(
                "ftc1", _frozen({**ftc1, "asymmetry": "rate"}), "ftc1 (rate-keyed)"
            ),
            "ftc2": ControllerSpec("ftc2", _frozen({**pd, "ke": ke, "ks": ks}), "ftc2"),
        }
    )


SMOOTH_S = 0.35
"""Injection lag [s] of the ``inner_model_smooth`` row (``plugins.controllers.inner_model``)."""
SMOOTH_BAND_M_S = 0.01
"""Play on the injection [m/s] of the ``inner_model_smooth`` row (reversals of c below twice
this are not sent; ``docs/control-smoothness.md``)."""
L1_SMOOTH_S = 0.15
"""Injection lag [s] of the ``inner_model_l1`` row (``plugins.controllers.inner_model_l1``)."""
L1_BAND_M_S = 0.07
"""L1 cost per m/s of command change of the ``inner_model_l1`` row: the play on its whole
command [m/s] (``docs/control-smoothness.md``)."""


def _product_rows(kp1: float, kd1: float, max_vz: float) -> dict[str, ControllerSpec]:
    """The product rows: ``pd_kf`` (PD, scored with the kalman detector), ``ftc1_kf`` (FTC 1
    with ``PRODUCT_KA``), ``inner_model`` (the inner-loop fault cancellation, beyond the
    thesis), ``inner_model_smooth`` (the same with its injection lagged by ``SMOOTH_S`` and
    a play of ``SMOOTH_BAND_M_S`` on it) and ``inner_model_l1`` (lag ``L1_SMOOTH_S``, an L1
    cost ``L1_BAND_M_S`` on every change of the whole command), all with ``PRODUCT_DETECTOR``."""
    pd = {"kp1": kp1, "kd1": kd1, "max_vz_m_s": max_vz}
    ftc1 = {**pd, "ka_pos": PRODUCT_KA, "ka_neg": PRODUCT_KA, "asymmetry": "fault"}
    return {
        "pd_kf": ControllerSpec(
            "pd", _frozen(pd), "pd (kalman detector)", "kalman", PRODUCT_DETECTOR
        ),
        "ftc1_kf": ControllerSpec(
            "ftc1", _frozen(ftc1), f"ftc1 (kalman, ka {PRODUCT_KA})", "kalman", PRODUCT_DETECTOR
        ),
        "inner_model": ControllerSpec(
            "inner_model",
            _frozen(pd),
            "inner-model cancellation (kalman)",
            "kalman",
            PRODUCT_DETECTOR,
        ),
        "inner_model_smooth": ControllerSpec(
            "inner_model",
            _frozen({**pd, "smooth_s": SMOOTH_S, "smooth_band_m_s": SMOOTH_BAND_M_S}),
            f"inner-model cancellation, smoothed {SMOOTH_S:g} s, play "
            f"{SMOOTH_BAND_M_S:g} m/s (kalman)",
            "kalman",
            PRODUCT_DETECTOR,
        ),
        "inner_model_l1": ControllerSpec(
            "inner_model_l1",
            _frozen({**pd, "smooth_s": L1_SMOOTH_S, "command_band_m_s": L1_BAND_M_S}),
            f"inner-model cancellation, lag {L1_SMOOTH_S:g} s, L1 command cost "
            f"{L1_BAND_M_S:g} m/s (kalman)",
            "kalman",
            PRODUCT_DETECTOR,
        ),
    }


THESIS_AIRFRAME = VehicleSettings(dynamics="reduced_z")
"""The scenarios' vehicle: the Bebop 2 airframe on the thesis's reduced z-axis model."""


@dataclass(frozen=True)
class Scenario:
    """A thesis experiment: everything a hover-near-the-ground run needs. SI units, z up,
    times in seconds. The vehicle is ``airframe`` (the one vehicle description of the project,
    :class:`core.vehicle_settings.VehicleSettings`): its mass, gravity, rotors, arm and
    thrust-to-weight ratio; ``airframe.dynamics`` picks the model (below).

    Sampling (thesis 5.2.3): physics ``physics_dt_s``, inner loop (altimeter sample +
    velocity PI) ``inner_period_s``; the outer loop runs at the first inner step at or after
    each multiple of ``outer_period_s`` (so 30 Hz on a 100 Hz inner loop gives 0.03 / 0.04 s
    steps), and with ``outer_on_new_vision`` only when a new vision sample has arrived (the
    author's ROS node), holding its command otherwise. The altimeter publishes to the outer
    loop every ``altimeter_period_s``; vision samples the true altitude every
    ``vision_period_s`` (+- ``vision_jitter_s``, uniform) with ``vision_noise_m`` noise and
    ``vision_delay_s`` latency; y_i is the true vertical speed plus ``inertial_noise_m_s``.

    Start: at rest at ``start_altitude_m``, or, when ``takeoff_vz_m_s`` > 0, on the floor,
    climbing on the autopilot's own altimeter at up to that speed towards
    ``start_altitude_m``. The outer loop takes over at ``outer_start_s``.

    ``thrust_limited``: False is the thesis's unbounded double integrator (eq. 5.8); True
    clips thrust to [0, airframe.max_thrust_n] in the inner PI (with anti-windup).

    Parts of the author's Simulink model (``sitl.reduced_z``; off by default, the Table 5.4
    readings of ``lab.sim.table_5_4`` switch them on): ``vref_filter_s``, ``actuator_lag_s``,
    ``drag_n_s_m``, ``trimmed_start`` (False: zero thrust and integral at t = 0), the inner
    PI's output limit ``inner_accel_limit_m_s2`` (+-, on top of ``thrust_limited``) and its
    ``inner_anti_windup``; ``inertial_period_s`` > 0 holds y_i like the altitude (a
    zero-order hold at that period; 0: the current vertical speed at each outer step).
    ``command_delay_s``: the vehicle obeys each velocity command this long after it was
    computed (the link and a loaded autopilot; 0 in the thesis's set-ups).

    ``airframe.dynamics``: "reduced_z" (thesis eq. 5.8 with GE thrust) or "rigid_body" (the
    6-DOF SITL vehicle, :mod:`lab.sim.rigid_twin`). The reference is ``start_altitude_m`` before
    ``step_at_s`` and ``reference_m`` from then on (0: the low reference from the start).

    Table: ``controllers`` are the rows (key -> plugin and parameters), ``baseline`` the row
    the others are compared with, ``stats`` the error statistics shown next to ``thesis``
    (row key -> statistic -> value, from ``thesis_source``). Metrics: ``rmse_from_s`` starts
    the statistics window (see ``gcs.record.run_metrics``); a fault counts as present when
    |delta| >= ``truth_threshold_m``.
    """

    name: str
    airframe: VehicleSettings = THESIS_AIRFRAME
    duration_s: float = 30.0
    start_altitude_m: float = 1.0
    reference_m: float = 0.5
    thrust_limited: bool = False
    ground_effect: str = "thesis"
    ground_effect_params: Mapping[str, Any] = field(default_factory=dict)
    fault: str = "scheduled"
    fault_params: Mapping[str, Any] = field(default_factory=dict)
    altimeter_period_s: float = 0.2
    altimeter_noise_m: float = 0.0
    physics_dt_s: float = 0.001
    inner_period_s: float = 0.01
    outer_period_s: float = 0.05
    outer_on_new_vision: bool = False
    outer_start_s: float = 0.0
    takeoff_vz_m_s: float = 0.0
    step_at_s: float = 0.0
    kp2: float = 10.0
    ki2: float = 10.0
    inner_max_vz_m_s: float = 1.0
    inner_accel_limit_m_s2: float = math.inf
    inner_anti_windup: bool = True
    vref_filter_s: float = 0.0
    actuator_lag_s: float = 0.0
    drag_n_s_m: float = 0.0
    trimmed_start: bool = True
    inertial_period_s: float = 0.0
    command_delay_s: float = 0.0
    vision_period_s: float = 0.05
    vision_jitter_s: float = 0.0
    vision_delay_s: float = 0.0
    vision_noise_m: float = 0.0
    inertial_noise_m_s: float = 0.0
    detector: str = "residual"
    detector_params: Mapping[str, Any] = field(
        default_factory=lambda: _frozen({"w": (2.0, 0.5), "j_th": 0.2})
    )
    controllers: Mapping[str, ControllerSpec] = field(
        default_factory=lambda: _fault_tolerant_rows(1.0, 0.1, 0.3, 0.1, 1.7, 0.01, 1.0)
    )
    baseline: str = "pd"
    improvement: Improvement = "ratio"
    stats: tuple[str, ...] = ("rmse",)
    thesis: Mapping[str, Mapping[str, float]] = field(default_factory=lambda: THESIS_TABLE_5_4)
    thesis_source: str = "Table 5.4"
    rmse_from_s: float = 5.0
    truth_threshold_m: float = 0.01

    def __post_init__(self) -> None:
        if not self.outer_period_s >= self.inner_period_s > 0.0:
            raise ValueError("need outer_period_s >= inner_period_s > 0")
        for name in ("rmse_from_s", "outer_start_s", "step_at_s"):
            t_s = getattr(self, name)
            if not 0.0 <= t_s < self.duration_s:
                raise ValueError(f"{name} = {t_s} s lies outside the {self.duration_s} s flight")
        if self.takeoff_vz_m_s < 0.0:
            raise ValueError("takeoff_vz_m_s must be >= 0 (0: start airborne)")
        if self.baseline not in self.controllers:
            raise ValueError(f"baseline {self.baseline!r} is not one of {list(self.controllers)}")
        unknown = sorted(set(self.stats) - set(STATS))
        if unknown:
            raise ValueError(f"unknown statistic(s) {unknown}; choose from {list(STATS)}")

    def row_label(self, key: str) -> str:
        return self.controllers[key].label or key

    def reference_at(self, t_s: float) -> float:
        """z_ref [m] at time ``t_s``: the start altitude until ``step_at_s``, then the low one."""
        return self.start_altitude_m if t_s < self.step_at_s - 1e-9 else self.reference_m


AUTHOR_LOOPS: Mapping[str, Any] = MappingProxyType(
    {
        "vref_filter_s": 0.05,
        "trimmed_start": False,
        "inner_accel_limit_m_s2": 9.81 / 2.0,
        "inner_anti_windup": False,
        "inertial_period_s": 0.2,
    }
)
"""Scenario fields of the loops and holds of the thesis author's Simulink model of Table
5.4 (``qr_vert_ctrl.slx`` and ``vars.mat`` in github.com/AMatusV/mrotor-sfaults-control; see
``lab.sim.table_5_4``): v_ref low-pass 0.05 s, zero initial thrust and integral, inner PI
output +-g/2 without anti-windup, y_i held every 0.2 s like y_r."""

AUTHOR_PLANT_EXTRAS: Mapping[str, Any] = MappingProxyType(
    {"actuator_lag_s": 0.1, "drag_n_s_m": 0.05}
)
"""What the author's file adds to the text's plant (double integrator 5.9 with 5.36): an
actuator lag 0.1 s and drag 0.05 N s/m. Not in the default (the text names its plant)."""

AUTHOR_FAULT_PERIOD_S = 0.2
"""The author's Uniform Random Number block sample time (``sam_tim.bebop``) [s]."""


def _hover_ge_rows() -> Mapping[str, ControllerSpec]:
    """Table 5.4's rows as the author's model has them: FTC 1 keyed on the rate (its
    "Proposal" block switches k_a on r2 > 0), plus FTC 1 keyed on the fault's sign."""
    rows = dict(_fault_tolerant_rows(1.0, 0.1, 0.3, 0.1, 1.7, 0.01, 1.0))
    fault_keyed, rate_keyed = rows.pop("ftc1"), rows.pop("ftc1_rate")
    return _frozen(
        {
            "pd": rows["pd"],
            "ftc1": dataclasses.replace(rate_keyed, label="ftc1"),
            "ftc1_sign": dataclasses.replace(fault_keyed, label="ftc1 (sign-keyed)"),
            "ftc2": rows["ftc2"],
        }
    )


def hover_ge(fault: str = "scheduled") -> Scenario:
    """Thesis 5.2.3 / Table 5.4: reference 0.5 m from 1 m at rest, 0.5 kg, kp1 = 1, kd1 = 0.1,
    kp2 = ki2 = 10, W = diag(2, 0.5), J_th = 0.2, ka+ = 0.3, ka- = 0.1, ke = 1.7, ks = 0.01,
    30 s, faults U[0.01, 0.2] m at 5-6, 15-17, 25-28 s, loops 0.01 / 0.05 s, altitude shared
    every 0.2 s; noise-free zero-order holds; the plant is the text's, (5.9) with (5.36).
    Where the text leaves a choice, the author's Simulink model decides (``AUTHOR_LOOPS``, a
    new fault value every 0.2 s, FTC 1 keyed on the rate); RMSE from 5 s (the readings and
    their numbers: ``lab.sim.table_5_4``).
    ``fault`` = "stochastic_ge" swaps in the stochastic GE fault model (default parameters,
    scored with ``EPISODE_THRESHOLD_M``).
    """
    base = Scenario(name="hover-ge", controllers=_hover_ge_rows(), **AUTHOR_LOOPS)
    if fault == "scheduled":
        return dataclasses.replace(
            base, fault_params=_frozen({"sample_period_s": AUTHOR_FAULT_PERIOD_S})
        )
    return dataclasses.replace(
        base, name=f"hover-ge/{fault}", fault=fault, truth_threshold_m=EPISODE_THRESHOLD_M
    )


def multi_controller() -> Scenario:
    """Thesis 5.1.3 / Table 5.3: a Bebop 2 (0.475 kg) takes off, then the outer loop (30 Hz)
    brings it from 1 m to 0.4 m on MoCap feedback (true altitude at 100 Hz + 1 mm noise;
    vertical speed from the state estimator, 1 cm/s noise). Classical PD_{0.5, 0.02} (eq.
    5.3) vs the multi-controller (Algorithm 1, Table 5.2, windup limit +-0.5). The vehicle
    has GE thrust (eq. 5.36) and the stochastic GE altimeter faults in its inner loop (found
    later, 5.2.1, to be present in these flights). Statistics from 10 s after the outer loop
    starts (the 0.6 m step of PD_{0.5} has then decayed to ~1 %) to the end.
    """
    gains = {"kp1": 0.5, "kd1": 0.02, "max_vz_m_s": 1.0}
    return Scenario(
        name="multi-controller",
        duration_s=45.0,
        start_altitude_m=1.0,
        reference_m=0.4,
        airframe=THESIS_AIRFRAME.model_copy(update={"mass_kg": 0.475}),
        thrust_limited=True,
        fault="stochastic_ge",
        altimeter_noise_m=0.002,
        outer_period_s=1.0 / 30.0,
        outer_start_s=5.0,
        takeoff_vz_m_s=0.5,
        vision_period_s=0.01,
        vision_noise_m=0.001,
        inertial_noise_m_s=0.01,
        controllers=_frozen(
            {
                "classical": ControllerSpec("pd", _frozen(gains), "classical PD"),
                "multi": ControllerSpec("multi", _frozen(gains), "multi-controller"),
            }
        ),
        baseline="classical",
        improvement="reduction",
        stats=("max_abs_error", "mean_error", "std_error", "rmse"),
        thesis=THESIS_TABLE_5_3,
        thesis_source="Table 5.3",
        rmse_from_s=15.0,
        truth_threshold_m=EPISODE_THRESHOLD_M,
    )


def bebop_hover() -> Scenario:
    """Thesis 5.2.3 / Table 5.5 settings on the simulated Bebop 2: reference 0.48 m from 1 m,
    kp1 = 0.6, kd1 = 0.2, W = diag(1, 0.5), J_th = 0.2, ka+ = 0.5, ka- = 0.2, ke = 1.25,
    ks = 0.01; stochastic GE faults; vision at a variable ~15 Hz (period 1/15 s +- 20 ms)
    with 50 ms latency and 3 mm noise; altitude published every 0.2 s with 2 mm noise; the
    outer loop runs on each new vision sample (checked at 20 Hz, the GCS setpoint rate) and
    its command is clipped to the GCS safety limit of 0.5 m/s; thrust limited (T/W 2.5).
    Rows pd / ftc1 / ftc1_rate / ftc2 are the thesis's (its detector), pd_kf / ftc1_kf the
    product's (``_product_rows``). ``lab.sim.rigid_twin.fly_twin`` flies it like ``gcs fly``
    (which flies the same over MAVLink) on the 6-DOF vehicle.
    """
    return Scenario(
        name="bebop-hover",
        reference_m=0.48,
        thrust_limited=True,
        fault="stochastic_ge",
        altimeter_noise_m=0.002,
        outer_on_new_vision=True,
        vision_period_s=1.0 / 15.0,
        vision_jitter_s=0.02,
        vision_delay_s=0.05,
        vision_noise_m=0.003,
        inertial_noise_m_s=0.01,
        detector_params=_frozen({"w": (1.0, 0.5), "j_th": 0.2}),
        controllers=_frozen(
            {
                **_fault_tolerant_rows(0.6, 0.2, 0.5, 0.2, 1.25, 0.01, 0.5),
                **_product_rows(0.6, 0.2, 0.5),
            }
        ),
        thesis=THESIS_TABLE_5_5,
        thesis_source="Table 5.5",
        truth_threshold_m=EPISODE_THRESHOLD_M,
    )


SCENARIOS: Mapping[str, Callable[[], Scenario]] = MappingProxyType(
    {"hover-ge": hover_ge, "multi-controller": multi_controller, "bebop-hover": bebop_hover}
)


def _merged(name: str, base_name: str, base: Mapping[str, Any], new: Mapping[str, Any]):
    """Plugin parameters: the config's on top of the scenario's when it names the same plugin."""
    return _frozen({**base, **new} if name == base_name else new)


def _with_plugin_params(base: Scenario, settings: Settings) -> Scenario:
    """``base`` with the ``controller`` and ``detector`` sections' params merged into the rows
    and detectors that use the same plugins (the scenario keeps everything else)."""
    ctrl, det = settings.controller, settings.detector

    def on_top(
        name: str | None, own: str, params: Mapping[str, Any], new: Mapping[str, Any]
    ) -> Mapping[str, Any]:
        return _frozen({**params, **new}) if name == own else params

    rows = {
        k: dataclasses.replace(
            row,
            params=on_top(row.plugin, ctrl.name, row.params, ctrl.params),
            detector_params=on_top(row.detector, det.name, row.detector_params, det.params),
        )
        for k, row in base.controllers.items()
    }
    return dataclasses.replace(
        base,
        detector_params=on_top(base.detector, det.name, base.detector_params, det.params),
        controllers=_frozen(rows),
    )


def from_settings(settings: Settings, name: str | None = None) -> Scenario:
    """The built-in scenario ``name`` (default: ``settings.scenario.name``) with the values of
    ``settings`` on top of its own defaults.

    Always: the rows whose plugin is ``settings.controller.name`` get its params on top of
    theirs, and the scenario's detector (and a row's own) gets ``settings.detector.params`` on
    top when it is the same plugin. When ``settings.scenario.name`` names this scenario, also:
    the ``scenario`` section (reference, start, duration, outer period, vision), vehicle,
    ground effect, altimeter and its fault, inner loop, physics step, the detector plugin
    itself, and every row's command limit ``safety.max_vz_m_s``. Plugin parameters are merged
    (the config's win) when the config names the scenario's plugin, replaced otherwise."""
    key = name or settings.scenario.name
    if key not in SCENARIOS:
        raise ValueError(
            f"scenario.name: unknown scenario {key!r}; allowed: {', '.join(SCENARIOS)}"
        )
    return with_settings(SCENARIOS[key](), settings)


def with_settings(base: Scenario, settings: Settings) -> Scenario:
    """``base`` (a built-in scenario or a variant, e.g. ``hover_ge("stochastic_ge")``, named
    ``<scenario>[/<variant>]``) with ``settings`` on top, as :func:`from_settings` says."""
    if settings.scenario.name != base.name.split("/")[0]:
        return _with_plugin_params(base, settings)
    sc, veh, alt = settings.scenario, settings.vehicle, settings.altimeter
    inner, max_vz = settings.inner_loop, settings.safety.max_vz_m_s
    rows = {
        k: dataclasses.replace(row, params=_frozen({**row.params, "max_vz_m_s": max_vz}))
        for k, row in _with_plugin_params(base, settings).controllers.items()
    }
    return dataclasses.replace(
        base,
        duration_s=sc.duration_s,
        start_altitude_m=sc.start_altitude_m,
        reference_m=sc.reference_m,
        outer_period_s=sc.outer_period_s,
        vision_period_s=sc.vision_period_s,
        vision_jitter_s=sc.vision_jitter_s,
        vision_delay_s=sc.vision_delay_s,
        vision_noise_m=sc.vision_noise_m,
        airframe=veh.model_copy(update={"dynamics": base.airframe.dynamics}),
        ground_effect=settings.ground_effect.name,
        ground_effect_params=_merged(
            settings.ground_effect.name, base.ground_effect, base.ground_effect_params,
            settings.ground_effect.params,
        ),
        fault=alt.fault.name,
        fault_params=_merged(alt.fault.name, base.fault, base.fault_params, alt.fault.params),
        altimeter_period_s=alt.period_s,
        altimeter_noise_m=alt.noise_m,
        physics_dt_s=settings.clock.physics_dt_s,
        inner_period_s=1.0 / inner.rate_hz,
        kp2=inner.kp_vz,
        ki2=inner.ki_vz,
        inner_max_vz_m_s=inner.max_vz_m_s,
        detector=settings.detector.name,
        detector_params=_merged(
            settings.detector.name, base.detector, base.detector_params, settings.detector.params
        ),
        controllers=_frozen(rows),
    )  # fmt: skip


def make_controller(spec: Scenario, key: str) -> OuterLoop:
    """The controller of row ``key`` of ``spec`` (a ValueError lists the rows)."""
    if key not in spec.controllers:
        raise ValueError(
            f"unknown controller {key!r}; choose one of: {', '.join(spec.controllers)}"
        )
    row = spec.controllers[key]
    return CONTROLLERS.create(row.plugin, **row.params)


def detector_choice(spec: Scenario, key: str | None = None) -> tuple[str, dict[str, Any]]:
    """(plugin, params) of the detector of row ``key`` (its own, else the scenario's)."""
    row = spec.controllers.get(key) if key is not None else None
    if row is not None and row.detector is not None:
        return row.detector, dict(row.detector_params)
    return spec.detector, dict(spec.detector_params)


def make_detector(spec: Scenario, key: str | None = None) -> Detector:
    """The detector of row ``key`` (see ``detector_choice``)."""
    name, params = detector_choice(spec, key)
    return DETECTORS.create(name, **params)
