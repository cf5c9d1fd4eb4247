"""The table-pass laws (thesis 5.3 / 6.3) as a controller plugin plus the gate that says when
the altimeter jump is compensated; the same objects fly in-process and over MAVLink.

Laws: ``uncorrected`` (PD on the autopilot's y_r), ``pd`` (PD on the vision altitude y_v),
``ftc-residual`` / ``ftc-cnn`` / ``ftc-cnn+residual`` / ``ftc-foe`` (the PD plus the jump
compensation of ``jump_comp``, gated by the residual detector's J > J_th (eq. 5.20), the CNN's
held flag on the forward frames, both, or the focus-of-expansion gate).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from core.camera.model import CameraModel
from core.vehicle_settings import InnerLoopSettings
from gcs.ge_vision.detector import FrameHold, VisionGeDetector
from gcs.ge_vision.foe import FoeTracker
from plugins.base import AltitudeMeasurements, Detection, Detector, OuterLoop
from plugins.controllers import CONTROLLERS
from plugins.detectors import DETECTORS

GateKind = Literal["none", "residual", "cnn", "cnn+residual", "foe"]
GATE_HOLD = (1, 3)
"""Frame hold (on, off) of the vision gates in the loop: on at the first positive frame. The
compensation only follows the change of r1 while gated, so a false gate costs little and a late
one lets the climb start (the 3 / 3 hold of the classifier scores is slower)."""
RESIDUAL_DETECTOR = {"w": (2.0, 0.5), "j_th": 0.2}
"""The thesis's residual detector (eqs. 5.19-5.20) as the table pass uses it."""
PD_GAINS = {"kp1": 1.0, "kd1": 0.1}


@dataclass(frozen=True, slots=True)
class TablePassLaw:
    """A controller plugin and the gate of its compensation."""

    controller: str
    gate: GateKind

    @property
    def needs_front_camera(self) -> bool:
        return self.gate in ("cnn", "cnn+residual", "foe")


LAWS: dict[str, TablePassLaw] = {
    "uncorrected": TablePassLaw("altimeter_pd", "none"),
    "pd": TablePassLaw("pd", "none"),
    "ftc-residual": TablePassLaw("jump_comp", "residual"),
    "ftc-cnn": TablePassLaw("jump_comp", "cnn"),
    "ftc-cnn+residual": TablePassLaw("jump_comp", "cnn+residual"),
    "ftc-foe": TablePassLaw("jump_comp", "foe"),
}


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


class VisionGate:
    """A :class:`~plugins.base.Detector`: the residual detector's estimate (r1 in ``delta_m``)
    with its fault flag replaced by the law's gate. Forward frames go to :meth:`on_frame`."""

    def __init__(
        self,
        kind: GateKind,
        residual: Detector,
        cnn: VisionGeDetector | None = None,
        foe: FoeGate | None = None,
    ) -> None:
        if kind in ("cnn", "cnn+residual") and cnn is None:
            raise ValueError(f"gate {kind!r} needs the CNN detector")
        if kind == "foe" and foe is None:
            raise ValueError("gate 'foe' needs the FoE gate")
        self.kind = kind
        self.residual = residual
        self.cnn = cnn
        self.foe = foe
        self.cnn_probability = math.nan
        self.cnn_flag = False
        self.foe_flag = False

    def reset(self) -> None:
        self.residual.reset()
        if self.cnn is not None:
            self.cnn.reset()
        self.cnn_probability, self.cnn_flag, self.foe_flag = math.nan, False, False

    def on_frame(self, image: np.ndarray, q_body_to_world: np.ndarray, flying: bool) -> None:
        """One forward-camera frame (any size, gray or BGR); ``flying``: level flight is
        being commanded (the FoE gate's condition)."""
        if self.cnn is not None:
            vd = self.cnn.update(image)
            self.cnn_probability, self.cnn_flag = vd.probability, vd.flag
        if self.foe is not None:
            self.foe_flag = self.foe.update(image, q_body_to_world, flying)

    def update(self, meas: AltitudeMeasurements) -> Detection:
        det = self.residual.update(meas)
        gate = {
            "none": False,
            "residual": det.fault,
            "cnn": self.cnn_flag,
            "cnn+residual": self.cnn_flag and det.fault,
            "foe": self.foe_flag,
        }[self.kind]
        return dataclasses.replace(det, fault=gate)


def inner_loop_params(inner: InnerLoopSettings) -> dict[str, float]:
    """The vehicle's inner vertical PI (kp2, ki2 and its period [s]) as ``jump_comp`` takes
    them: the compensation is shaped by that loop's response."""
    return {"kp2": inner.kp_vz, "ki2": inner.ki_vz, "inner_period_s": 1.0 / inner.rate_hz}


def make_law(
    name: str,
    front_camera: CameraModel | None = None,
    rng: np.random.Generator | None = None,
    cnn: VisionGeDetector | None = None,
    controller_params: Mapping[str, Any] | None = None,
    residual_params: Mapping[str, Any] | None = None,
    inner_loop: InnerLoopSettings | None = None,
) -> tuple[OuterLoop, VisionGate]:
    """The controller and gate of law ``name``; ``front_camera`` (and ``rng`` for the FoE
    tracker) are needed by the FoE gate, ``cnn`` defaults to the shipped network with the
    GATE_HOLD hold. ``controller_params`` / ``residual_params`` go on top of ``PD_GAINS`` /
    ``RESIDUAL_DETECTOR``; ``inner_loop`` (the vehicle's) gives ``jump_comp`` its inner PI."""
    if name not in LAWS:
        raise ValueError(f"unknown table-pass law {name!r}; choose one of: {', '.join(LAWS)}")
    law = LAWS[name]
    inner = inner_loop_params(inner_loop) if inner_loop and law.controller == "jump_comp" else {}
    params = {**PD_GAINS, **inner, **(controller_params or {})}
    controller = CONTROLLERS.create(law.controller, **params)
    residual = DETECTORS.create("residual", **{**RESIDUAL_DETECTOR, **(residual_params or {})})
    if law.gate in ("cnn", "cnn+residual") and cnn is None:
        cnn = VisionGeDetector(hold=FrameHold(*GATE_HOLD))
    foe = None
    if law.gate == "foe":
        if front_camera is None or rng is None:
            raise ValueError("the FoE gate needs the forward camera model and a generator")
        foe = FoeGate(front_camera, rng)
    gate = VisionGate(law.gate, residual, cnn if "cnn" in law.gate else None, foe)
    gate.reset()
    return controller, gate
