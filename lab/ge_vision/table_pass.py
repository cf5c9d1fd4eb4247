"""The ``table-pass`` scenario (thesis 5.3 and 6.3): forward flight at constant height over a
table, the 6-DOF SITL with per-rotor ground effect and the range jump over the table top.

The outer loop (every OUTER_DT_S, as the thesis's 20 Hz) sends the vertical velocity; the
forward speed is constant. The laws and their gates are :mod:`gcs.control.table_pass_laws` (the same
objects ``gcs fly --scenario table-pass`` flies over MAVLink); the height error is
z_ref - true z over the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gcs.control.table_pass_laws import LAWS, make_law
from gcs.ge_vision.detector import VisionGeDetector
from gcs.ge_vision.table_cases import TablePassCase
from lab.ge_vision.flight import flight_settings
from lab.sim.vision import VisionAltitude
from plugins.base import AltitudeMeasurements, Reference
from sitl.camera.renderer import Renderer
from sitl.vehicle import SimVehicle

OUTER_DT_S = 0.05
BEYOND_M = 0.3
"""The forward flight stops this far past the table [m] (as ``gcs fly``'s plan)..."""
TAIL_S = 3.0
"""...and the vehicle hovers this long there [s], so the exit dip is seen in full."""


@dataclass
class TablePassResult:
    """Per-outer-tick series and the error figures over the table (true z_ref - z)."""

    law: str
    table_x1_m: float = math.inf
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

    @property
    def exit_dip_m(self) -> float:
        """Start height minus the lowest true height after the table [m] (the range sensor
        jumps back when the surface below drops; nan if the flight never left the table)."""
        after = self.series["x"] > self.table_x1_m
        if not after.any():
            return math.nan
        return float(self.series["z"][0] - np.min(self.series["z"][after]))


def run_table_pass(
    case: TablePassCase, law: str, seed: int, detector: VisionGeDetector | None = None
) -> TablePassResult:
    """Fly ``case`` with ``law`` (a key of :data:`LAWS`); ``detector`` (the shipped CNN with
    the GATE_HOLD hold by default) is used by the cnn laws. Same seed -> identical series."""
    if law not in LAWS:
        raise ValueError(f"law must be one of {tuple(LAWS)}, got {law!r}")
    settings = flight_settings(case.table, range_weight=case.range_weight)
    root = np.random.SeedSequence(seed)
    veh_seed, cam_seed, vis_seed, foe_seed = root.spawn(4)
    vehicle = SimVehicle(settings, np.random.default_rng(veh_seed))
    vehicle.hover_at((0.0, 0.0, case.height_m))
    renderer = (
        Renderer(settings.camera, settings.world, cam_seed)
        if LAWS[law].needs_front_camera
        else None
    )
    controller, gate = make_law(
        law,
        renderer.cam if renderer is not None else None,
        np.random.default_rng(foe_seed),
        detector,
        inner_loop=settings.inner_loop,
    )
    vision = VisionAltitude(
        OUTER_DT_S, OUTER_DT_S, case.vision_noise_m, np.random.default_rng(vis_seed)
    )
    ref = Reference(z_m=case.height_m)
    steps = round(OUTER_DT_S / vehicle.dt_s)
    hover_s = 1.0
    travel_s = (case.table.x1_m + BEYOND_M) / case.speed_m_s
    duration = hover_s + travel_s + TAIL_S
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
        if renderer is not None:
            gate.on_frame(renderer.render_state(s), s.q_body_to_world, t >= hover_s + 0.5)
        det = gate.update(meas)
        vz = controller.update(meas, ref, det)
        forward = case.speed_m_s if hover_s <= t < hover_s + travel_s else 0.0
        vehicle.set_velocity_target((forward, 0.0, vz))
        vehicle.step(steps)
        foe_v = gate.foe.v_px if gate.foe is not None else math.nan
        row = (t, float(s.pos_m[0]), float(s.pos_m[2]), y_r, y_v, vz,
               case.height_m - float(s.pos_m[2]),
               float(case.table.x0_m <= s.pos_m[0] <= case.table.x1_m), det.j,
               float(det.fault), gate.cnn_probability, foe_v)  # fmt: skip
        for key, value in zip(cols, row, strict=True):
            cols[key].append(value)
    return TablePassResult(law, case.table.x1_m, {k: np.array(v) for k, v in cols.items()})
