"""Entity paths, signal plots split by unit, and the viewer layout (blueprint) of a flight.

Entities (timeline ``sim_time``, seconds of vehicle time; world z up, metres):
``world/floor`` (Mesh3D), ``world/boxes`` (Boxes3D), ``world/vehicle`` (Transform3D, SLAM pose),
``world/vehicle/camera`` (Transform3D, the mount), ``world/vehicle/camera/image`` (Pinhole +
EncodedImage: the received JPEG), ``.../image/tracked`` and ``.../image/untracked`` (Points2D),
``world/map`` (Points3D at keyframes), ``world/slam/path/<n>`` and ``world/truth/path/<n>``
(LineStrips3D), ``world/truth/position`` (Points3D), ``signals/<plot>/<name>`` (Scalars),
``events`` (TextLog).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rerun.blueprint as rrb

from gcs.viz.scene import Scene

TIMELINE = "sim_time"
VEHICLE = "world/vehicle"
CAMERA = f"{VEHICLE}/camera"
IMAGE = f"{CAMERA}/image"
EVENTS = "events"
EYE_TARGET_HEIGHT_M = 0.6
EYE_OFFSET = (-0.9, -1.3, 0.9)  # eye position from the target, in floor half-sides


@dataclass(frozen=True, slots=True)
class Series:
    """One plotted signal: its plot, entity leaf, legend name, RGB colour, steps or lines."""

    plot: str
    name: str
    label: str
    color: tuple[int, int, int]
    steps: bool = False

    @property
    def entity(self) -> str:
        return f"signals/{self.plot}/{self.name}"


PLOTS = {
    "height": "height [m]",
    "fault": "altimeter fault [m]",
    "detector": "detector: J and fault flag [-]",
    "command": "command [m/s]",
}
"""Plot name -> title with the unit: one time-series view each."""

SIGNALS = {
    "z_ref": Series("height", "z_ref", "z_ref (reference)", (160, 160, 160), steps=True),
    "y_r": Series("height", "y_r", "y_r (altimeter)", (230, 90, 40)),
    "y_v": Series("height", "z_vision", "z_vision (SLAM)", (40, 120, 255)),
    "truth_z": Series("height", "truth_z", "truth", (60, 200, 90)),
    "delta_hat": Series("fault", "delta_hat", "delta estimated", (230, 90, 40)),
    "delta_true": Series("fault", "delta_true", "delta true", (60, 200, 90)),
    "J": Series("detector", "J", "J (residual)", (200, 80, 220)),
    "fault": Series("detector", "fault_flag", "fault flag", (240, 200, 0), steps=True),
    "vz_cmd": Series("command", "vz_cmd", "vz command", (40, 120, 255)),
}
"""The signals the flight logs, by the key the mission passes."""


def blueprint(scene: Scene | None) -> rrb.Blueprint:
    """3-D world and camera on the left; one plot per unit and the events on the right. The
    3-D eye looks at the scene's floor from behind the take-off point, above it."""
    eye = None
    if scene is not None:
        target = np.append(scene.floor_centre_m[:2], EYE_TARGET_HEIGHT_M)
        eye = rrb.EyeControls3D(
            position=target + scene.floor_half_m * np.array(EYE_OFFSET),
            look_target=target,
            eye_up=(0.0, 0.0, 1.0),
        )
    left: list[rrb.View] = [
        rrb.Spatial3DView(origin="world", name="world (SLAM pose, map, truth)", eye_controls=eye)
    ]
    if scene is not None and scene.rig is not None:
        left.append(rrb.Spatial2DView(origin=IMAGE, name="camera (tracked features)"))
    plots: list[rrb.View] = [
        rrb.TimeSeriesView(
            origin=f"signals/{plot}", name=title, plot_legend=rrb.PlotLegend("LeftTop")
        )
        for plot, title in PLOTS.items()
    ]
    plots.append(rrb.TextLogView(origin=EVENTS, name="events"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*left, row_shares=[3, 2][: len(left)]),
            rrb.Vertical(*plots, row_shares=[3, 2, 2, 2, 3]),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE),
    )
