"""The library of candidate effects, drawn by walking the plugin registries.

Every ground-effect thrust model (``GROUND_EFFECTS``), every effect plugin whose ``family``
has a forward model here (``EFFECTS``: ceiling, drag, actuator lag, latency, thrust drift,
altimeter GE bias) and the deterministic altimeter faults (``ALTIMETER_FAULTS``:
range_surface_jump) become candidates, plus the vehicle's own non-linear thrust map
(``thrust_curve``) and "none". The random ``stochastic_ge`` fault is identified by its
statistics instead (:mod:`simgap.stochastic`). A candidate predicts
the ``measured`` series of one channel from the channel's inputs and its parameters; the plugin
computes the effect, the adapter here only says where the effect enters the nominal model.

Dynamics candidates also fit ``thrust_scale`` (the thrust map, a nuisance parameter common to
all of them, "none" included) so that they are compared on equal terms.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from plugins.base import FloatArray, ParamSpec
from plugins.effects import EFFECTS
from plugins.faults import ALTIMETER_FAULTS
from plugins.ground_effect import GROUND_EFFECTS
from plugins.registry import takes_keyword
from simgap.channels import ALIASED_BAND_RATIO, FAR_Z_OVER_R, Channel, nominal_ground_ratio
from simgap.signals import lag_filter
from simgap.vehicle import VehicleDescription
from simgap.where import WINDOW_S

FAMILIES: tuple[str, ...] = (
    "ground_effect_thrust",
    "altimeter_ground_effect",
    "range_surface_jump",
    "actuator_lag",
    "latency",
    "drag",
    "ceiling_effect",
    "thrust_scale_drift",
    "thrust_curve",
    "none",
)
THRUST_SCALE = ParamSpec(default=1.0, lower=0.7, upper=1.4, unit="-")
DYNAMICS_GAP_WINDOW_S = 0.25
"""Slow effects on the dynamics channel are judged on its residual averaged over 0.25 s (the
time scale of a step between holds); the fast ones (lag, latency) on the residual as it is."""
SENSOR_CHANNELS = ("altimeter", "vision")

Predict = Callable[[Channel, Mapping[str, float]], FloatArray]


@dataclass(frozen=True)
class Candidate:
    """One effect on one channel. ``specs`` are the fitted parameters with their bounds.

    predict(channel, params) -> model of ``channel.measured``; kind: "ground_effect",
    "effect", "fault" or "none" (the registry the plugin came from), or "thrust_map" (the
    vehicle's own thrust curve, no plugin).
    """

    effect: str
    family: str
    channel: str
    specs: Mapping[str, ParamSpec]
    predict: Predict
    kind: str = "effect"
    notes: str = ""
    gap_window_s: float = WINDOW_S
    """Averaging window of the residual the effect is judged on: 1 s for slow effects (noise
    averages out), 0 for fast ones on the dynamics channel (lag, latency live above 1 Hz)."""

    @property
    def key(self) -> str:
        return f"{self.effect}@{self.channel}"


@dataclass(frozen=True)
class Library:
    """The candidates per channel and the plugins that could not be used (with why)."""

    candidates: tuple[Candidate, ...]
    skipped: Mapping[str, str] = field(default_factory=dict)

    def for_channel(self, channel: str) -> list[Candidate]:
        return [c for c in self.candidates if c.channel == channel]


def _accepts(cls: type[Any], name: str) -> bool:
    params = inspect.signature(cls.__init__).parameters
    return name in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def plugin_kwargs(
    cls: type[Any], vehicle: VehicleDescription, params: Mapping[str, float]
) -> dict:
    """Constructor arguments: the fitted ones, geometry, and the vehicle's hover thrust."""
    kwargs: dict[str, Any] = {k: float(v) for k, v in params.items() if k in cls.parameters}
    if _accepts(cls, "geometry"):
        kwargs["geometry"] = vehicle.airframe.geometry
    if takes_keyword(cls, "hover_thrust_n"):
        kwargs["hover_thrust_n"] = vehicle.airframe.weight_n / vehicle.airframe.n_rotors
    return kwargs


def _thrust(ch: Channel, p: Mapping[str, float], cmd: FloatArray | None = None) -> FloatArray:
    """Specific thrust T_max * s * cmd / m [m/s^2] out of ground effect."""
    c = ch.constants
    u = ch.inputs["cmd"] if cmd is None else cmd
    return p["thrust_scale"] * c["max_thrust_n"] * u / c["mass_kg"]


# -- dynamics adapters ------------------------------------------------------------------------


def _ground_effect_candidate(name: str, vehicle: VehicleDescription) -> Candidate:
    cls = GROUND_EFFECTS[name]

    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        model = cls(**plugin_kwargs(cls, vehicle, p))
        return _thrust(ch, p) * model.thrust_ratio(np.maximum(ch.height_m, 0.0))

    specs = {"thrust_scale": THRUST_SCALE, **cls.parameters}
    kind = "none" if name == "none" else "ground_effect"
    family = "none" if name == "none" else "ground_effect_thrust"
    return Candidate(
        name, family, "dynamics", specs, predict, kind, gap_window_s=DYNAMICS_GAP_WINDOW_S
    )


def _nominal_dynamics(vehicle: VehicleDescription) -> Candidate:
    """The simulator's own model (its nominal GE, if any) with only the thrust map refitted."""

    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        return _thrust(ch, p) * nominal_ground_ratio(vehicle, ch.height_m)

    specs = {"thrust_scale": THRUST_SCALE}
    return Candidate(
        "none", "none", "dynamics", specs, predict, "none", gap_window_s=DYNAMICS_GAP_WINDOW_S
    )


def _ceiling_candidate(
    name: str, cls: type[Any], vehicle: VehicleDescription, top_m: float
) -> Candidate:
    ceiling = ParamSpec(default=top_m + 0.3, lower=top_m + 0.02, upper=top_m + 3.0, unit="m")

    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        model = cls(**plugin_kwargs(cls, vehicle, p))
        clearance = np.maximum(p["ceiling_m"] - ch.height_m, 1e-3)
        ratio = nominal_ground_ratio(vehicle, ch.height_m) * model.thrust_ratio(clearance)
        return _thrust(ch, p) * ratio

    specs = {"thrust_scale": THRUST_SCALE, **cls.parameters, "ceiling_m": ceiling}
    return Candidate(
        name, cls.family, "dynamics", specs, predict, gap_window_s=DYNAMICS_GAP_WINDOW_S
    )


def _drag_candidate(name: str, cls: type[Any], vehicle: VehicleDescription) -> Candidate:
    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        model = cls(**plugin_kwargs(cls, vehicle, p))
        vel = np.zeros((len(ch.vz_m_s), 3))
        vel[:, 2] = ch.vz_m_s
        drag = model.force_n(vel)[:, 2] / vehicle.airframe.mass_kg
        return _thrust(ch, p) * nominal_ground_ratio(vehicle, ch.height_m) + drag

    specs = {"thrust_scale": THRUST_SCALE, **cls.parameters}
    return Candidate(
        name, cls.family, "dynamics", specs, predict, gap_window_s=DYNAMICS_GAP_WINDOW_S
    )


def lag_coefficient(
    cls: type[Any], vehicle: VehicleDescription, params: Mapping[str, float], dt_s: float
) -> float:
    """The one-step gain a of the plugin's lag at step dt (y += a (u - y)), probed on a step.

    The probe also checks the plugin is a first-order linear lag (the second step must give
    1 - (1 - a)^2), so that it can be applied to whole series at once
    (:func:`simgap.signals.lag_filter`, the same lag on a sampled input).
    """
    model = cls(**plugin_kwargs(cls, vehicle, params))
    model.reset(np.zeros(1))
    a = float(model.step(np.ones(1), dt_s)[0])
    b = float(model.step(np.ones(1), dt_s)[0])
    if not math.isclose(b, 1.0 - (1.0 - a) ** 2, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"{cls.__name__} is not a first-order lag; the diagnoser cannot use it")
    return a


def _on_channel(ch: Channel, series_full: FloatArray) -> FloatArray:
    """A series on the unbroken analysis grid (``t_full``) at the channel's samples."""
    return np.interp(ch.t, ch.inputs["t_full"], series_full)


def _lag_candidate(name: str, cls: type[Any], vehicle: VehicleDescription) -> Candidate:
    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        t_full = ch.inputs["t_full"]
        a = lag_coefficient(cls, vehicle, p, float(t_full[1] - t_full[0]))
        lagged = _on_channel(ch, lag_filter(ch.inputs["cmd_full"], a))
        return _thrust(ch, p, lagged) * nominal_ground_ratio(vehicle, ch.height_m)

    specs = {"thrust_scale": THRUST_SCALE, **cls.parameters}
    return Candidate(name, cls.family, "dynamics", specs, predict, gap_window_s=0.0)


def _slew_candidate(name: str, cls: type[Any], vehicle: VehicleDescription) -> Candidate:
    """A rate limit of the rotor thrusts (a plugin with ``limit``): the command as per-rotor
    thrust [N] (T_max s cmd / n), limited on the unbroken series, taken at the samples."""
    n = vehicle.airframe.n_rotors

    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        t_full = ch.inputs["t_full"]
        per_rotor = ch.constants["max_thrust_n"] * p.get("thrust_scale", 1.0) / n
        model = cls(**plugin_kwargs(cls, vehicle, p))
        limited = model.limit(ch.inputs["cmd_full"] * per_rotor, float(t_full[1] - t_full[0]))
        cmd = _on_channel(ch, limited / per_rotor)
        return _thrust(ch, p, cmd) * nominal_ground_ratio(vehicle, ch.height_m)

    specs = {"thrust_scale": THRUST_SCALE, **cls.parameters}
    return Candidate(name, cls.family, "dynamics", specs, predict, gap_window_s=0.0)


def _actuator_candidate(name: str, cls: type[Any], vehicle: VehicleDescription) -> Candidate:
    """A rate limit (:func:`_slew_candidate`) or a first-order lag (:func:`_lag_candidate`)."""
    builder = _slew_candidate if hasattr(cls, "limit") else _lag_candidate
    return builder(name, cls, vehicle)


def _delay_of(cls: type[Any], vehicle: VehicleDescription, params: Mapping[str, float]) -> float:
    """The plugin's delay [s] (its ``delay_s`` after construction with ``params``)."""
    return float(cls(**plugin_kwargs(cls, vehicle, params)).delay_s)


def _latency_dynamics(name: str, cls: type[Any], vehicle: VehicleDescription) -> Candidate:
    """Command latency: the thrust acts delay_s after it was commanded.

    The plugin's delay line holds the newest old-enough sample; here the delayed series is
    linearly interpolated instead, which keeps the fit continuous in delay_s.
    """

    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        delay = _delay_of(cls, vehicle, p)
        cmd = np.interp(ch.t - delay, ch.inputs["t_full"], ch.inputs["cmd_full"])
        return _thrust(ch, p, cmd) * nominal_ground_ratio(vehicle, ch.height_m)

    specs = {"thrust_scale": THRUST_SCALE, **cls.parameters}
    return Candidate(name, cls.family, "dynamics", specs, predict, gap_window_s=0.0)


def _drift_candidate(name: str, cls: type[Any], vehicle: VehicleDescription) -> Candidate:
    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        model = cls(**plugin_kwargs(cls, vehicle, p))
        t0 = ch.constants.get("t0_s", float(ch.t[0]))
        # relative to the thrust when the flight's map was measured (its level)
        at_map = model.scale(np.array([ch.constants.get("map_t_s", t0) - t0]))[0]
        scale = model.scale(ch.t - t0) / at_map
        return _thrust(ch, p) * nominal_ground_ratio(vehicle, ch.height_m) * scale

    specs = {"thrust_scale": THRUST_SCALE, **cls.parameters}
    return Candidate(
        name, cls.family, "dynamics", specs, predict, gap_window_s=DYNAMICS_GAP_WINDOW_S
    )


THRUST_CURVE = ParamSpec(default=0.5, lower=0.0, upper=1.0, unit="-")
"""Share of the square law in the thrust map: 0 linear in the command, 1 thrust ~ command^2."""


def _thrust_curve_candidate(vehicle: VehicleDescription) -> Candidate:
    """The vehicle's thrust map is not linear in the command (ESCs that command voltage or
    duty: thrust ~ rpm^2 ~ command^2). Not an unmodelled effect but the map itself, a
    candidate so that a foreign vehicle's thrust curve is not taken for one:

        T = s T_max u (1 + f (u / u_h - 1)),  u_h = m g / T_max (the hover command),

    equal to the linear map at hover (where the map is calibrated), f in [0, 1]."""

    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        c = ch.constants
        u = ch.inputs["cmd"]
        u_h = c["mass_kg"] * vehicle.airframe.gravity_m_s2 / c["max_thrust_n"]
        curve = 1.0 + p["curvature"] * (u / u_h - 1.0)
        return _thrust(ch, p) * curve * nominal_ground_ratio(vehicle, ch.height_m)

    specs = {"thrust_scale": THRUST_SCALE, "curvature": THRUST_CURVE}
    return Candidate(
        "thrust_curve",
        "thrust_curve",
        "dynamics",
        specs,
        predict,
        "thrust_map",
        "thrust ~ (1 - f) u + f u^2 / u_h",
        gap_window_s=DYNAMICS_GAP_WINDOW_S,
    )


# -- sensor adapters ----------------------------------------------------------------------------


def _latency_sensor(
    name: str, cls: type[Any], vehicle: VehicleDescription, channel: str
) -> Candidate:
    """The sensor reports the reference height delay_s late (interpolated, see above)."""

    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        delay = _delay_of(cls, vehicle, p)
        return np.interp(ch.t - delay, ch.inputs["t_full"], ch.inputs["ref_full"])

    return Candidate(name, cls.family, channel, dict(cls.parameters), predict)


def _sensor_none(channel: str) -> Candidate:
    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        return ch.nominal

    return Candidate("none", "none", channel, {}, predict, "none")


ESTIMATOR_TAU = ParamSpec(default=0.0, lower=0.0, upper=10.0, unit="s")
"""Time constant of the estimator a logged altitude comes out of (EKF3's XKF1, EKF2's
vehicle_local_position): a height-dependent sensor bias reaches the log through its filter,
as a first-order lag of seconds (the baro is fused with the IMU and GPS vertical velocity);
0 for an altimeter logged as it reads."""


def _altimeter_bias(name: str, cls: type[Any], vehicle: VehicleDescription) -> Candidate:
    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        model = cls(**plugin_kwargs(cls, vehicle, p))
        tau = p.get("estimator_tau_s", 0.0)
        t_full = ch.inputs["t_full"]
        if tau <= 0.0 or len(t_full) < 2:
            return ch.nominal + model.bias_m(ch.height_m, ch.inputs.get("thrust_over_weight", 1.0))
        # through the estimator: lagged on the log's whole time base, taken at the samples
        bias = model.bias_m(ch.inputs["ref_full"], ch.inputs.get("wash_full", 1.0))
        a = -math.expm1(-float(np.median(np.diff(t_full))) / tau)
        return ch.nominal + np.interp(ch.t, t_full, lag_filter(bias, a))

    specs = {**cls.parameters, "estimator_tau_s": ESTIMATOR_TAU}
    return Candidate(name, cls.family, "altimeter", specs, predict)


def surface_extent(x_m: FloatArray, residual: FloatArray) -> tuple[float, float]:
    """[x0, x1] of the surface under the vehicle: the x interval where the altimeter residual
    is most negative (maximum-sum interval of -residual over samples sorted by x)."""
    order = np.argsort(x_m)
    gain = -(residual[order] - float(np.median(residual)))
    best, best_lo, best_hi, run, lo = -math.inf, 0, 0, 0.0, 0
    for i, g in enumerate(gain):
        if run <= 0.0:
            run, lo = float(g), i
        else:
            run += float(g)
        if run > best:
            best, best_lo, best_hi = run, lo, i
    xs = x_m[order]
    return float(xs[best_lo]), float(xs[best_hi])


def _surface_jump(
    name: str, cls: type[Any], vehicle: VehicleDescription, extent: tuple[float, float]
) -> Candidate:
    """Range jump over a surface of fitted height in x in [x0, x1] (found from the data)."""
    x0, x1 = extent
    specs: dict[str, ParamSpec] = {
        "surface_m": ParamSpec(default=0.3, lower=0.0, upper=3.0, unit="m"),
        **{k: s for k, s in cls.parameters.items() if k != "range_weight"},
    }

    def predict(ch: Channel, p: Mapping[str, float]) -> FloatArray:
        model = cls(**{k: v for k, v in p.items() if k in cls.parameters})
        model.reset(np.random.default_rng(0))
        x = ch.inputs["x"]
        surface = np.where((x >= x0) & (x <= x1), p["surface_m"], 0.0)
        return ch.nominal + model.delta_series(ch.t, surface)

    notes = f"surface under x in [{x0:.2f}, {x1:.2f}] m (range_weight at its default)"
    return Candidate(name, "range_surface_jump", "altimeter", specs, predict, "fault", notes)


# -- the library ----------------------------------------------------------------------------


FAST_DYNAMICS = frozenset({"actuator_lag", "latency"})
"""Families that live above a few Hz on the dynamics channel (need a resolved command)."""
EFFECT_ADAPTERS = {
    "drag": _drag_candidate,
    "actuator_lag": _actuator_candidate,
    "thrust_scale_drift": _drift_candidate,
}


def build_library(
    vehicle: VehicleDescription, channels: Mapping[str, Sequence[Channel]]
) -> Library:
    """Walk the registries and build the candidates for the channels that exist."""
    cands: list[Candidate] = []
    skipped: dict[str, str] = {}
    if "dynamics" in channels:
        cands.append(_nominal_dynamics(vehicle))
        cands.append(_thrust_curve_candidate(vehicle))
        low_m = min(float(np.min(ch.height_m)) for ch in channels["dynamics"])
        radius_m = vehicle.airframe.rotor_radius_m
        for name in GROUND_EFFECTS.names():
            if name == "none":
                continue
            if low_m >= FAR_Z_OVER_R * radius_m:
                skipped[f"ground_effect:{name}"] = (
                    f"no train flight comes below z/r {FAR_Z_OVER_R:g} (lowest "
                    f"{low_m / radius_m:.1f}): ground effect is negligible there"
                )
            else:
                cands.append(_ground_effect_candidate(name, vehicle))
    top_m = max((float(np.max(ch.height_m)) for ch in channels.get("dynamics", ())), default=0.0)
    # a channel that does not say (built by hand) is taken as resolved
    dyn = channels.get("dynamics", ())
    # how the command is logged is a property of the logging setup, shared by the flights:
    # the median flight decides (one flight's noisy hover does not, nor hides an aliased log)
    ratios = [ch.constants.get("cmd_band_ratio", 0.0) for ch in dyn]
    band = float(np.median(ratios)) if ratios else 0.0
    fast_ok = band < ALIASED_BAND_RATIO
    for ch_name in SENSOR_CHANNELS:
        if ch_name in channels:
            cands.append(_sensor_none(ch_name))
    for name in EFFECTS.names():
        cls = EFFECTS[name]
        family = getattr(cls, "family", None)
        fast = family in FAST_DYNAMICS
        if fast and "dynamics" in channels and not fast_ok:
            skipped[f"effect:{name}@dynamics"] = (
                f"thrust_cmd is not band-limited at the log rate (power near Nyquist {band:.2g} x "
                "that at 1/8-1/4 of it, median flight: it changes as fast as it is logged, so its "
                "faster content is folded in); a lag or a delay of the command cannot be told "
                "from that"
            )
        if family in EFFECT_ADAPTERS:
            if "dynamics" in channels and (fast_ok or not fast):
                cands.append(EFFECT_ADAPTERS[family](name, cls, vehicle))
        elif family == "ceiling_effect":
            if "dynamics" in channels:
                cands.append(_ceiling_candidate(name, cls, vehicle, top_m))
        elif family == "latency":
            if "dynamics" in channels and fast_ok:
                cands.append(_latency_dynamics(name, cls, vehicle))
            for ch_name in SENSOR_CHANNELS:
                if ch_name in channels:
                    cands.append(_latency_sensor(name, cls, vehicle, ch_name))
        elif family == "altimeter_ground_effect":
            if "altimeter" in channels:
                cands.append(_altimeter_bias(name, cls, vehicle))
        else:
            skipped[f"effect:{name}"] = f"family {family!r} has no forward model in the diagnoser"
    for name in ALTIMETER_FAULTS.names():
        if name == "range_surface_jump":
            alt = channels.get("altimeter", ())
            if alt and all("x" in ch.inputs for ch in alt):
                x = np.concatenate([ch.inputs["x"] for ch in alt])
                r = np.concatenate([ch.residual for ch in alt])
                cls = ALTIMETER_FAULTS[name]
                cands.append(_surface_jump(name, cls, vehicle, surface_extent(x, r)))
            else:
                skipped[f"fault:{name}"] = "needs the altimeter channel and column x"
        elif name == "ge_bias":
            skipped[f"fault:{name}"] = "the same bias as effect altimeter_ge_bias (used there)"
        elif name == "stochastic_ge":
            skipped[f"fault:{name}"] = (
                "random: identified by its episode statistics (simgap.stochastic)"
            )
        elif name != "none":
            skipped[f"fault:{name}"] = (
                "random or time-scheduled fault: not a function of the logged state"
            )
    return Library(tuple(cands), skipped)
