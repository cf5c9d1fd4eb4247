"""The ``table-pass`` scenario (thesis 5.3 and 6.3): forward flight at constant height over a
table, the 6-DOF SITL with per-rotor ground effect and the range jump over the table top.

The outer loop (every OUTER_DT_S, as the thesis's 20 Hz) sends the vertical velocity; the
forward speed is constant. Laws compared (height error = z_ref - true z over the table):

- ``uncorrected``: the PD on the autopilot's own altitude y_r (no vision): the 6.3 climb.
- ``pd``: the thesis's PD (eq. 5.22) on the vision altitude y_v (metric SLAM, stays metric
  over the table: true height + noise at the camera rate).
- ``ftc-residual`` / ``ftc-cnn`` / ``ftc-cnn+residual`` / ``ftc-foe``: the PD plus the jump
  compensation of
  :class:`JumpCompensation` (FTC 1's k_a r2 with k_a = 1, the estimated fault change spread
  under the velocity limit instead of clipped), active while the gate is on: the residual
  detector's J > J_th (eq. 5.20), the CNN's held flag, both, or the FoE gate
  (:class:`FoeGate`: the FoE well above the level-flight heading pixel while the outer loop
  commands level flight, i.e. an unplanned push upwards, thesis Fig. 5-23).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gcs.ge_vision.detector import FrameHold, VisionGeDetector
from gcs.ge_vision.flight import Table, flight_settings
from gcs.ge_vision.foe import FoeTracker
from gcs.sim.vision import VisionAltitude
from plugins.base import AltitudeMeasurements, Detection, Reference
from plugins.controllers import CONTROLLERS
from plugins.detectors import DETECTORS
from sitl.camera.model import CameraModel
from sitl.camera.renderer import Renderer
from sitl.vehicle import SimVehicle

OUTER_DT_S = 0.05
GATE_HOLD = (1, 3)
"""Frame hold (on, off) of the vision gates in the loop: on at the first positive frame. The
compensation only follows the change of r1 while gated, so a false gate costs little and a late
one lets the climb start (the 3 / 3 hold of the classifier scores is slower)."""
LAWS = ("uncorrected", "pd", "ftc-residual", "ftc-cnn", "ftc-cnn+residual", "ftc-foe")
NO_DETECTION = Detection(fault=False, j=0.0, residual=(0.0, 0.0), delta_m=0.0, delta_rate_m_s=0.0)


@dataclass(frozen=True, slots=True)
class TablePassCase:
    """Flight height above the floor, table top below the vehicle, forward speed, table
    length along x; ``range_weight`` of the altimeter's range sensor (1: the 6.3 statement)."""

    height_m: float = 0.7
    gap_m: float = 0.3
    speed_m_s: float = 0.15
    table_length_m: float = 1.5
    range_weight: float = 1.0
    vision_noise_m: float = 0.005

    def __post_init__(self) -> None:
        if not 0.05 <= self.gap_m < self.height_m:
            raise ValueError(f"need 0.05 <= gap_m < height_m, got {self.gap_m}, {self.height_m}")
        if not 0.0 < self.speed_m_s <= 1.0:
            raise ValueError(f"speed_m_s must be in (0, 1], got {self.speed_m_s}")

    @property
    def table(self) -> Table:
        return Table(0.4, 0.4 + self.table_length_m, -0.6, 0.6, self.height_m - self.gap_m)


CASE_5_3 = TablePassCase()
CASE_6_3 = TablePassCase(height_m=1.5, gap_m=0.5, speed_m_s=0.15)
"""Thesis 6.3: a 1 m table under a 1.5 m flight."""


class JumpCompensation:
    """Adds to the PD the change of the estimated fault r1 = y_r - y_v since the gate came on,
    at most ``max_rate_m_s``: the inner loop tracks y_r, so shifting the integrated velocity
    reference by the jump keeps the true height (FTC 1 with k_a = 1, eq. 5.28). While the gate
    is off the injected total is held and the baseline follows r1."""

    def __init__(self, max_rate_m_s: float = 0.8) -> None:
        self.max_rate_m_s = max_rate_m_s
        self.reset()

    def reset(self) -> None:
        self.injected_m = 0.0
        self._baseline: float | None = None

    def update(self, r1_m: float, gate: bool, dt_s: float) -> float:
        """Velocity to add [m/s] for this outer tick."""
        if self._baseline is None or not gate:
            self._baseline = r1_m - self.injected_m
            return 0.0
        want = (r1_m - self._baseline) - self.injected_m
        step = max(-self.max_rate_m_s * dt_s, min(self.max_rate_m_s * dt_s, want))
        self.injected_m += step
        return step / dt_s


class FoeGate:
    """On while the FoE's vertical pixel lies ``margin_px`` above (smaller v than) the image of
    the horizontal flight direction (world +x) under the vehicle's current attitude, held over
    frames (:class:`FrameHold`): the camera is pushed upwards while level flight is commanded."""

    def __init__(
        self, camera: CameraModel, rng: np.random.Generator, margin_px: float = 15.0
    ) -> None:
        self.camera = camera
        self.margin_px = margin_px
        self.tracker = FoeTracker(rng)
        self.hold = FrameHold(*GATE_HOLD)
        self.v_px = math.nan

    def heading_v_px(self, q_body_to_world: np.ndarray) -> float:
        """Image row of the world +x direction for this attitude [px]."""
        d = self.camera.world_to_camera(np.zeros(3), q_body_to_world).r_cw @ np.array([1.0, 0, 0])
        return float(self.camera.k[1, 2] + self.camera.focal_px * d[1] / d[2])

    def update(self, image: np.ndarray, q_body_to_world: np.ndarray, flying: bool) -> bool:
        foe = self.tracker.update(image)
        self.v_px = foe.v_px if foe is not None else math.nan
        v0 = self.heading_v_px(q_body_to_world)
        up = flying and foe is not None and foe.v_px < v0 - self.margin_px
        return self.hold.update(up)


@dataclass
class TablePassResult:
    """Per-outer-tick series and the error figures over the table (true z_ref - z)."""

    law: str
    series: dict[str, np.ndarray] = field(default_factory=dict)

    def over_table(self) -> np.ndarray:
        return self.series["over"].astype(bool)

    @property
    def rmse_m(self) -> float:
        e = self.series["error"][self.over_table()]
        return float(np.sqrt(np.mean(e * e)))

    @property
    def peak_m(self) -> float:
        return float(np.max(np.abs(self.series["error"][self.over_table()])))

    @property
    def climb_m(self) -> float:
        """Largest true height above the start height while over the table [m]."""
        z = self.series["z"][self.over_table()]
        return float(np.max(z) - self.series["z"][0])


def run_table_pass(
    case: TablePassCase, law: str, seed: int, detector: VisionGeDetector | None = None
) -> TablePassResult:
    """Fly ``case`` with ``law`` (one of LAWS); ``detector`` (the shipped CNN with the
    GATE_HOLD hold by default) is used by the cnn laws. Same seed -> identical series."""
    if law not in LAWS:
        raise ValueError(f"law must be one of {LAWS}, got {law!r}")
    settings = flight_settings(case.table, range_weight=case.range_weight)
    root = np.random.SeedSequence(seed)
    veh_seed, cam_seed, vis_seed, foe_seed = root.spawn(4)
    vehicle = SimVehicle(settings, np.random.default_rng(veh_seed))
    vehicle.hover_at((0.0, 0.0, case.height_m))
    uses_cnn = "cnn" in law
    renderer = Renderer(settings.camera, settings.world, cam_seed) if law.startswith("ftc-") \
        and law != "ftc-residual" else None  # fmt: skip
    cnn = (detector or VisionGeDetector(hold=FrameHold(*GATE_HOLD))) if uses_cnn else None
    if cnn is not None:
        cnn.reset()
    foe = FoeGate(renderer.cam, np.random.default_rng(foe_seed)) if law == "ftc-foe" and \
        renderer is not None else None  # fmt: skip
    vision = VisionAltitude(OUTER_DT_S, OUTER_DT_S, case.vision_noise_m,
                            np.random.default_rng(vis_seed))  # fmt: skip
    pd = CONTROLLERS.create("pd", kp1=1.0, kd1=0.1)
    residual = DETECTORS.create("residual", w=(2.0, 0.5), j_th=0.2)
    comp = JumpCompensation()
    ref = Reference(z_m=case.height_m)
    steps = round(OUTER_DT_S / vehicle.dt_s)
    hover_s = 1.0
    duration = hover_s + (case.table.x1_m + 0.3) / case.speed_m_s
    cols: dict[str, list[float]] = {k: [] for k in (
        "t", "x", "z", "alt", "z_vision", "vz_cmd", "error", "over", "j", "gate", "cnn_p", "foe_v",
    )}  # fmt: skip
    for _ in range(math.ceil(duration / OUTER_DT_S)):
        t = vehicle.t_s
        s = vehicle.truth
        vision.observe(t, float(s.pos_m[2]))
        v_latest = vision.latest(t)
        pub = vehicle.altimeter.published
        y_v = v_latest[1] if v_latest else case.height_m
        y_r = pub[1] if pub else case.height_m
        meas = AltitudeMeasurements(
            t_s=t, y_r_m=y_r, y_i_m_s=float(vehicle.estimate.vel_m_s[2]), y_v_m=y_v,
            t_r_s=pub[0] if pub else None, t_v_s=v_latest[0] if v_latest else None,
        )  # fmt: skip
        det = residual.update(meas)
        p, flag, foe_flag = float("nan"), False, False
        forward = case.speed_m_s if t >= hover_s else 0.0
        if renderer is not None:
            img = renderer.render_state(s)
            if cnn is not None:
                vd = cnn.update(img)
                p, flag = vd.probability, vd.flag
            if foe is not None:
                foe_flag = foe.update(img, s.q_body_to_world, t >= hover_s + 0.5)
        gate = {"ftc-residual": det.fault, "ftc-cnn": flag, "ftc-cnn+residual": flag and det.fault,
                "ftc-foe": foe_flag}  # fmt: skip
        if law == "uncorrected":
            vz = pd.update(
                AltitudeMeasurements(t_s=t, y_r_m=y_r, y_i_m_s=meas.y_i_m_s, y_v_m=y_r,
                                     t_v_s=meas.t_r_s),
                ref, NO_DETECTION,
            )  # fmt: skip
        else:
            vz = pd.update(meas, ref, NO_DETECTION)
            if law in gate:
                vz += comp.update(det.delta_m, gate[law], OUTER_DT_S)
        vehicle.set_velocity_target((forward, 0.0, vz))
        vehicle.step(steps)
        row = (t, float(s.pos_m[0]), float(s.pos_m[2]), y_r, y_v, vz,
               case.height_m - float(s.pos_m[2]),
               float(case.table.x0_m <= s.pos_m[0] <= case.table.x1_m), det.j,
               float(gate.get(law, False)), p, foe.v_px if foe else math.nan)  # fmt: skip
        for key, value in zip(cols, row, strict=True):
            cols[key].append(value)
    return TablePassResult(law, {k: np.array(v) for k, v in cols.items()})
