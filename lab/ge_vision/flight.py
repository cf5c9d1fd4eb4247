"""Seeded SITL flights past a table seen by a forward camera (thesis 5.3): the 6-DOF vehicle,
its ground-effect truth per rotor and the rendered frames at the camera rate.

World frame z up, metres, seconds. The table is a box of :mod:`sitl.world`; the altimeter
carries the range jump over it (``range_surface_jump``, thesis 6.3). During data-set flights
the vehicle holds its height on its own altimeter as the autopilot does (so over the table it
is pushed up), with the plan's velocities added.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from core.camera.model import quat_to_rotation
from core.settings import Settings, load_settings
from gcs.ge_vision.flow_input import to_frame
from gcs.ge_vision.table_cases import Table
from sitl.camera.renderer import Renderer
from sitl.vehicle import SimVehicle

CAMERA_PITCH_DEG = -15.0
"""Forward camera for 5.3 (the Bebop 2 front camera; the thesis gives no tilt): 15 deg down
so that the table top and the floor ahead fill most of the image, the horizon near its top."""
GE_RATIO_THRESHOLD = 1.02
"""A rotor counts as in ground effect over the table when its thrust ratio exceeds this (the
floor alone gives 1.012 at 0.7 m with the thesis model, 1.07 at 0.3 m over a table top)."""
PUSH_VZ_M_S = 0.05
"""A GE frame is one in which the vehicle climbs faster than this [m/s] in an episode that
began with a rotor over the table in ground effect: the thesis labelled the interval in which
the vehicle is pushed upwards (5.3.1); frames with a rotor over the table before the push shows
(about 9 mm of climb from the thrust alone) carry no visual cue and stay normal."""
HOLD_GAIN_1_S = 1.0
"""Gain [1/s] of the autopilot-style height hold on the altimeter during data-set flights."""


@dataclass(frozen=True, slots=True)
class Segment:
    """Hold a world velocity [m/s] and yaw rate [rad/s] for duration_s [s]."""

    duration_s: float
    vel_m_s: tuple[float, float, float]
    yaw_rate_rad_s: float = 0.0


@dataclass(frozen=True, slots=True)
class Frame:
    """One camera frame and the truth at its time.

    image: (FRAME_PX, FRAME_PX) uint8 gray; camera_image: the full-size rendered frame (for
    sparse flow / FoE); ge: label (climbing faster than PUSH_VZ_M_S in an episode that began
    with a rotor over the table above GE_RATIO_THRESHOLD); max_ratio: largest rotor thrust
    ratio; z_m / vz_m_s: true height / vertical speed; vz_cmd_m_s: the plan's commanded
    vertical speed; alt_m: the autopilot's (faulty) altitude; x_m: true forward position.
    """

    t_s: float
    image: np.ndarray
    camera_image: np.ndarray
    ge: bool
    max_ratio: float
    z_m: float
    vz_m_s: float
    vz_cmd_m_s: float
    alt_m: float
    x_m: float


def flight_settings(
    table: Table | None, camera_rate_hz: float = 20.0, range_weight: float = 0.9
) -> Settings:
    """Default configuration with ``table`` (or no box), the range-jump altimeter fault with
    ``range_weight``, a forward 160x120 camera at ``camera_rate_hz`` and no other effects."""
    return load_settings(
        overrides={
            "vehicle.dynamics": "rigid_body",
            "world.boxes": [] if table is None else [table.as_box()],
            "altimeter.fault": {
                "name": "range_surface_jump",
                "params": {"range_weight": range_weight},
            },
            "effects": [],
            "camera.pitch_deg": CAMERA_PITCH_DEG,
            "camera.width_px": 160,
            "camera.height_px": 120,
            "camera.rate_hz": camera_rate_hz,
            "camera.motion_blur": False,
        }
    )


def rotor_ge(vehicle: SimVehicle) -> tuple[bool, float]:
    """(over, max ratio): over is true while any rotor hub above a raised surface has a
    thrust ratio above GE_RATIO_THRESHOLD."""
    ratios = vehicle.ground_effect_ratios
    s = vehicle.truth
    r = quat_to_rotation(s.q_body_to_world)
    label = False
    for (bx, by), ratio in zip(vehicle.rotors.positions_body_m, ratios, strict=True):
        hub = s.pos_m + r @ np.array([bx, by, 0.0])
        if vehicle.world.surface_m(hub[0], hub[1]) > 0.0 and ratio > GE_RATIO_THRESHOLD:
            label = True
    return label, float(max(ratios))


def fly(
    settings: Settings,
    start_m: Sequence[float],
    plan: Sequence[Segment],
    seed: int,
    hold_height: bool = True,
) -> Iterator[Frame]:
    """Fly ``plan`` from a hover at ``start_m``; yield a frame every camera period.

    With ``hold_height`` the vertical command adds HOLD_GAIN_1_S (z_hold - altimeter), z_hold
    following the plan's vz (the autopilot's altitude hold on its faulty altimeter)."""
    root = np.random.SeedSequence(seed)
    veh_seed, cam_seed = root.spawn(2)
    vehicle = SimVehicle(settings, np.random.default_rng(veh_seed))
    renderer = Renderer(settings.camera, settings.world, cam_seed)
    vehicle.hover_at(start_m)
    steps_per_frame = round(1.0 / (settings.camera.rate_hz * vehicle.dt_s))
    inner_steps = round(1.0 / (settings.inner_loop.rate_hz * vehicle.dt_s))
    if steps_per_frame % inner_steps:
        raise ValueError("camera period must be a whole multiple of the inner-loop period")
    z_hold = float(start_m[2])
    episode = False
    dt_cmd = inner_steps * vehicle.dt_s
    for seg in plan:
        n_frames = round(seg.duration_s * settings.camera.rate_hz)
        for _ in range(n_frames):
            for _ in range(steps_per_frame // inner_steps):
                vx, vy, vz = seg.vel_m_s
                if hold_height:
                    z_hold += vz * dt_cmd
                    vz = vz + HOLD_GAIN_1_S * (z_hold - float(vehicle.estimate.pos_m[2]))
                vehicle.set_velocity_target((vx, vy, vz), seg.yaw_rate_rad_s)
                vehicle.step(inner_steps)
            s = vehicle.truth
            img = renderer.render_state(s)
            over, ratio = rotor_ge(vehicle)
            climbing = float(s.vel_m_s[2]) > PUSH_VZ_M_S
            episode = (over or episode) and climbing
            yield Frame(
                t_s=s.t_s,
                image=to_frame(img),
                camera_image=img,
                ge=episode,
                max_ratio=ratio,
                z_m=float(s.pos_m[2]),
                vz_m_s=float(s.vel_m_s[2]),
                vz_cmd_m_s=seg.vel_m_s[2],
                alt_m=float(vehicle.estimate.pos_m[2]),
                x_m=float(s.pos_m[0]),
            )
