"""Residual channels, kept apart so that a sensor problem is never blamed on the dynamics.

- ``dynamics`` [m/s^2]: vertical specific force measured from the true (or best) altitude
  (second difference, then the same Savitzky-Golay low-pass the command gets), minus the
  nominal model's T_max * thrust_cmd * cos(tilt) * ratio_GE0(z) / m at the logged state and
  command. T_max is estimated far from the ground; each flight's own when the flights' maps
  differ (:func:`per_flight_thrust`: a battery discharging run by run).
- ``altimeter`` [m]: the autopilot altitude (at its own update instants) minus truth (or
  vision when there is no truth).
- ``vision`` [m]: the vision altitude (at its update instants) minus truth.
- ``closed_loop`` [m]: see :mod:`simgap.closed_loop`.

Every channel lives on its own time grid (at most ``ANALYSIS_RATE_HZ``) and carries the
inputs the candidate effects need to predict it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from plugins.base import FloatArray
from plugins.ground_effect import GROUND_EFFECTS
from simgap.logs import FlightLog, MissingColumnsError, uniform_time
from simgap.signals import (
    first_order_lag,
    is_held,
    moving_average,
    savgol_derivative,
    update_mask,
)
from simgap.vehicle import ThrustMapEstimate, VehicleDescription, estimate_thrust_map

ANALYSIS_RATE_HZ = 50.0
SMOOTHING_WINDOW_S = {"truth_z": 0.1, "az": 0.25, "z_vision": 1.0, "alt": 1.0}
"""Savitzky-Golay window per acceleration source (noisier sources need longer windows)."""
MIN_SMOOTHING_STEPS = 20
"""...and at least this many log steps, so the filter smooths at any log rate (its cut-off
below about 1/8 of the log's Nyquist frequency, as a 0.1 s window has at 200 Hz; at 50 Hz a
0.1 s window is 5 samples, which an order-3 fit passes almost unchanged)."""
FAR_Z_OVER_R = 8.0
"""Data at or above this z/r (r rotor radius) is "far from the ground" for the thrust map."""
HOLD_VZ_M_S = 0.1
"""|vz| below this is holding height [m/s]."""
LANDED_MARGIN_M = 0.01
CONTACT_MARGIN_S = 1.0
"""Samples this close to ground contact are left out of the dynamics channel."""
SATURATION_LOW_FRACTION = 0.25
SATURATION_HIGH = 0.98
"""A thrust command below this fraction of the flight's median (hover) command, or above this
fraction of full thrust, is taken as saturated (the mixer or the motors clip there)."""
RESTING_CMD_FRACTION = 0.7
"""Resting: thrust_cmd below this fraction of the flight's median (hover) command; strong
ground effect (ratio <= 4/3) lowers the hover command to 0.75 of it at most."""
CHANNEL_UNITS = {"dynamics": "m/s^2", "altimeter": "m", "vision": "m", "closed_loop": "m"}
ALIASED_BAND_RATIO = 0.5
"""A thrust command whose power density in the top quarter of the log's band is at least this
fraction of that at 1/8-1/4 of the Nyquist frequency is not band-limited at the log's rate (a
command sampled slower than it changes: its fast content is folded in). A band-limited one
falls off toward Nyquist by orders of magnitude."""
PRACTICAL_GAP = {"dynamics": 0.05, "altimeter": 0.005, "vision": 0.005, "closed_loop": 0.005}
"""Smallest mean residual worth reporting per channel: 0.5 % of g, 5 mm."""


@dataclass(frozen=True, slots=True)
class Channel:
    """One residual channel of one flight.

    measured / nominal: the logged quantity and what the nominal simulator predicts for it
    (residual = measured - nominal); height_m: best height above the floor for binning;
    vz_m_s: best vertical speed; inputs: named series the candidate effects need;
    constants: scalars of the nominal model (e.g. max_thrust_n); source: how measured was got.
    """

    name: str
    log: str
    t: FloatArray
    measured: FloatArray
    nominal: FloatArray
    height_m: FloatArray
    vz_m_s: FloatArray
    inputs: Mapping[str, FloatArray] = field(default_factory=dict)
    constants: Mapping[str, float] = field(default_factory=dict)
    source: str = ""

    @property
    def residual(self) -> FloatArray:
        return self.measured - self.nominal

    @property
    def unit(self) -> str:
        return CHANNEL_UNITS[self.name]

    @property
    def dt_s(self) -> float:
        return float(np.median(np.diff(self.t))) if len(self.t) > 1 else 0.0


SAMPLE_ALIGNED_INPUTS = frozenset({"cmd", "x", "y", "thrust_over_weight"})
"""Channel inputs with one value per channel sample (the others, e.g. the sensor channels'
full-rate reference ``t_full`` / ``ref_full``, are looked up by time)."""


def subset(ch: Channel, keep: np.ndarray) -> Channel:
    """The channel restricted to the samples where ``keep`` is True (same inputs otherwise)."""
    inputs = {k: (v[keep] if k in SAMPLE_ALIGNED_INPUTS else v) for k, v in ch.inputs.items()}
    return replace(
        ch,
        t=ch.t[keep],
        measured=ch.measured[keep],
        nominal=ch.nominal[keep],
        height_m=ch.height_m[keep],
        vz_m_s=ch.vz_m_s[keep],
        inputs=inputs,
    )


@dataclass(frozen=True, slots=True)
class FlightSignals:
    """A log on the analysis grid, with the best height, speed and acceleration sources.

    t: analysis grid [s]; height_m / vz_m_s: truth, else vision, else altimeter; az_m_s2:
    vertical specific force a + g measured (None without an altitude source); cmd: thrust_cmd
    (anti-aliased) or None; cos_tilt: cos(roll) cos(pitch) or ones; landed: samples left out
    of the dynamics channel: resting on or touching the ground (below the resting height + 1
    cm), a saturated thrust command, and anything within a smoothing window (at least 1 s) of
    those or of either end of the log (where the smoothed derivative is not to be trusted).
    """

    log: FlightLog
    t: FloatArray
    height_m: FloatArray
    vz_m_s: FloatArray
    height_source: str
    specific_force_m_s2: FloatArray | None
    accel_source: str
    cmd: FloatArray | None
    cos_tilt: FloatArray
    landed: np.ndarray
    cmd_band_ratio: float = 0.0
    """See :func:`command_band_ratio` (0 without a command)."""
    rest_height_m: float | None = None
    """Height when sitting on the floor: the vehicle's, else this log's resting samples, else
    None (a log that never rests; see :func:`pooled_rest_height`)."""


def command_band_ratio(cmd: FloatArray, dt_s: float) -> float:
    """Power density of the raw thrust command in the top quarter of the band (0.75-1 of the
    Nyquist frequency) over that in 1/8-1/4 of it (Welch). Small for a command the log
    resolves; about 1 or more when it changes as fast as the log samples it (aliased)."""
    from scipy.signal import welch

    if len(cmd) < 64:
        return 0.0
    f, p = welch(cmd - float(np.mean(cmd)), fs=1.0 / dt_s, nperseg=min(256, len(cmd)))
    nyquist = 0.5 / dt_s
    mid = float(np.mean(p[(f >= nyquist / 8) & (f < nyquist / 4)]))
    top = float(np.mean(p[f >= 0.75 * nyquist]))
    return top / mid if mid > 0.0 else 0.0


def smooth(x: FloatArray, dt_s: float, window_s: float) -> FloatArray:
    """The one low-pass both sides of the dynamics residual get (Savitzky-Golay, order 3):
    the measured side is differentiated first and then smoothed, so both see the same filter
    and a fast command is not read as lag."""
    return savgol_derivative(x, dt_s, 0, window_s)


def _unhold(t: FloatArray, x: FloatArray) -> FloatArray:
    """A sample-and-hold series linearly interpolated through its update instants."""
    if not is_held(x):
        return x
    m = update_mask(x)
    return np.interp(t, t[m], x[m])


def flight_signals(log: FlightLog, vehicle: VehicleDescription) -> FlightSignals:
    """Best height/speed/acceleration of one log, decimated to the analysis grid."""
    log = uniform_time(log)
    t_full = log["t"]
    dt = float(np.median(np.diff(t_full)))
    step = max(1, round(1.0 / (ANALYSIS_RATE_HZ * dt)))
    for source in ("truth_z", "z_vision", "alt"):
        if log.has(source):
            height_full = _unhold(t_full, log[source])
            break
    else:
        raise MissingColumnsError(
            f"{log.name}: every analysis needs a height column (truth_z, z_vision or alt)"
        )
    window = max(SMOOTHING_WINDOW_S[source], MIN_SMOOTHING_STEPS * dt)
    vz_full = (
        log["truth_vz"]
        if source == "truth_z" and log.has("truth_vz")
        else savgol_derivative(height_full, dt, 1, window)
    )
    if source == "truth_z" or not log.has("az"):
        accel_source = f"{source} (2nd difference, Savitzky-Golay smoothed)"
        f_full = smooth(np.gradient(np.gradient(height_full, dt), dt), dt, window)
        f_full = f_full + vehicle.airframe.gravity_m_s2
    else:
        accel_source = "az (IMU specific force, smoothed)"
        window = max(SMOOTHING_WINDOW_S["az"], MIN_SMOOTHING_STEPS * dt)
        f_full = smooth(log["az"], dt, window)
    cos_full = np.ones_like(t_full)
    if log.has("roll"):
        cos_full = cos_full * np.cos(log["roll"])
    if log.has("pitch"):
        cos_full = cos_full * np.cos(log["pitch"])
    cmd = None
    if log.has("thrust_cmd"):
        delayed = np.interp(t_full - vehicle.command_delay_s, t_full, log["thrust_cmd"])
        lagged = first_order_lag(delayed, dt, vehicle.airframe.motor_time_constant_s)
        # the same smoothing as the measured side, so a fast command is not read as lag
        cmd = smooth(lagged * cos_full, dt, window)[::step]
    sl = slice(None, None, step)
    height = height_full[sl]
    vz = moving_average(vz_full, step)[sl]
    landed = resting_mask(height, vz, cmd, max(1, round(0.5 / (dt * step))))
    rest_m = vehicle.rest_height_m
    if rest_m is None and landed.any():
        rest_m = float(np.median(height[landed]))
    if rest_m is not None:  # touching down, bouncing: contact forces
        landed |= height < rest_m + LANDED_MARGIN_M
    # the smoothing window reaches across a touchdown and past the ends of the log
    reach = max(1, round(max(window, CONTACT_MARGIN_S) / (dt * step)))
    landed = moving_average(landed.astype(np.float64), 2 * reach + 1) > 0.0
    if log.has("thrust_cmd"):  # mixer / motor saturation is no part of the thrust map
        raw = log["thrust_cmd"]
        hover = float(np.median(raw))
        sat = (raw <= SATURATION_LOW_FRACTION * hover) | (raw >= SATURATION_HIGH)
        near = round(window / dt) * 2 + 1
        landed |= moving_average(sat.astype(np.float64), near)[sl] > 0.0
    landed[:reach] = landed[-reach:] = True
    return FlightSignals(
        log=log,
        t=t_full[sl],
        height_m=height,
        vz_m_s=vz,
        height_source=source,
        specific_force_m_s2=f_full[sl],
        accel_source=accel_source,
        cmd=cmd,
        cos_tilt=cos_full[sl],
        landed=landed,
        cmd_band_ratio=command_band_ratio(log["thrust_cmd"], dt) if log.has("thrust_cmd") else 0.0,
        rest_height_m=rest_m,
    )


def pooled_rest_height(
    logs: list[FlightLog], signals: list[FlightSignals], vehicle: VehicleDescription
) -> list[FlightSignals]:
    """Signals again for the logs that never rest, with the median resting height of the logs
    that do: a flight that touches the floor without resting on it (a hard touchdown, a
    bounce) has its contact left out too."""
    known = [s.rest_height_m for s in signals if s.rest_height_m is not None]
    if vehicle.rest_height_m is not None or not known or len(known) == len(signals):
        return signals
    pooled = replace(vehicle, rest_height_m=float(np.median(known)))
    return [
        s if s.rest_height_m is not None else flight_signals(g, pooled)
        for g, s in zip(logs, signals, strict=True)
    ]


MOTIONLESS_FRACTION = 0.25
"""Motionless: the height's range over a window is below this fraction of the flight's own
hover jitter (the median range over windows of its airborne holds)."""


def _window_range(x: FloatArray, n: int) -> FloatArray:
    from scipy.ndimage import maximum_filter1d, minimum_filter1d

    return maximum_filter1d(x, n, mode="nearest") - minimum_filter1d(x, n, mode="nearest")


def resting_mask(
    height_m: FloatArray, vz_m_s: FloatArray, cmd: FloatArray | None, still: int
) -> np.ndarray:
    """Samples resting on the ground, found from the truth: at the lowest height of the flight
    (within 1 cm), still (|vz| < 2 cm/s for ``still`` samples around), and either with a
    thrust command that cannot hold the weight or motionless: for two windows of ``still``
    samples running, the height moves by less than MOTIONLESS_FRACTION of the flight's own
    hover jitter (a vehicle on its gear with the thrust still near hover after touchdown;
    hovering, even close to the floor, keeps moving by the controller's corrections)."""
    low = height_m - float(np.min(height_m)) < LANDED_MARGIN_M
    moving = moving_average((np.abs(vz_m_s) >= 0.02).astype(np.float64), still) > 0.0
    resting = low & ~moving
    supported = np.zeros(len(height_m), dtype=bool)
    if cmd is not None:
        supported = cmd < RESTING_CMD_FRACTION * float(np.median(cmd))
    span = _window_range(height_m, still)
    airborne = ~low & (np.abs(vz_m_s) < 0.1)
    if airborne.sum() >= still:
        jitter = float(np.median(span[airborne]))
        calm = (span < MOTIONLESS_FRACTION * jitter).astype(np.float64)
        motionless = _window_range(calm, 2 * still) == 0.0
        motionless &= calm > 0.0
        supported |= motionless
    return resting & supported


def nominal_ground_ratio(vehicle: VehicleDescription, height_m: FloatArray) -> FloatArray:
    """T_IGE / T_OGE of the GE model the simulator already has (1 for "none")."""
    model = GROUND_EFFECTS.create(vehicle.ground_effect, geometry=vehicle.airframe.geometry)
    return model.thrust_ratio(np.maximum(height_m, 0.0))


def _in_flight(sig: FlightSignals) -> np.ndarray:
    """Samples clear of ground contact and log ends (contact forces are no part of the model)."""
    return ~sig.landed


def _far_samples(
    sig: FlightSignals, vehicle: VehicleDescription
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """(effective command, specific force [m/s^2], time since the log's start [s]) of one
    flight far from the ground, clear of contact, holding height where the flight holds for
    at least 2 s there (nothing but thrust and weight act then: no drag, no inflow, no lag
    to speak of; a drag fitted later would otherwise be half absorbed by the map)."""
    if sig.cmd is None or sig.specific_force_m_s2 is None:
        return None
    far = (sig.height_m >= FAR_Z_OVER_R * vehicle.airframe.rotor_radius_m) & ~sig.landed
    hold = far & (np.abs(sig.vz_m_s) < HOLD_VZ_M_S)
    dt = float(np.median(np.diff(sig.t))) if len(sig.t) > 1 else 0.0
    if dt > 0 and hold.sum() * dt >= 2.0:
        far = hold
    ratio0 = nominal_ground_ratio(vehicle, sig.height_m[far])
    since = sig.t[far] - float(sig.log["t"][0])
    return sig.cmd[far] * ratio0, sig.specific_force_m_s2[far], since


def _block(signals: list[FlightSignals]) -> int:
    dt = float(np.median(np.diff(signals[0].t)))
    return max(1, round(1.0 / dt))  # 1 s of analysis samples


def estimate_vehicle_thrust(
    signals: list[FlightSignals], vehicle: VehicleDescription
) -> ThrustMapEstimate:
    """The thrust map from data far from the ground (or the given one, marked as given)."""
    if vehicle.max_thrust_n is not None:
        k = vehicle.max_thrust_n
        hover_cmd = vehicle.airframe.weight_n / k
        return ThrustMapEstimate(k, (k, k), hover_cmd, 0, FAR_Z_OVER_R, given=True)
    pairs = [x for x in (_far_samples(s, vehicle) for s in signals) if x is not None]
    if not pairs:
        raise MissingColumnsError(
            "the dynamics channel needs column thrust_cmd and a height column (truth_z best)"
        )
    us = np.concatenate([p[0] for p in pairs])
    fs = np.concatenate([p[1] for p in pairs])
    return estimate_thrust_map(us, fs, vehicle, FAR_Z_OVER_R, _block(signals))


HETEROGENEITY_ALPHA = 0.01
"""Per-flight thrust maps are used when Cochran's Q rejects equal maps at this level."""


def per_flight_thrust(
    signals: list[FlightSignals], vehicle: VehicleDescription, pooled: ThrustMapEstimate
) -> ThrustMapEstimate:
    """The thrust map per flight when the flights' own far-from-ground maps differ.

    Every flight with enough far samples gets its own estimate (with its autocorrelation-
    widened standard error); Cochran's Q tests that they are equal. A battery discharging
    from one flight to the next (the hover command rising run by run) rejects it: then each
    such flight's residual is formed with its own map, so a flight-to-flight thrust offset is
    not read as an effect of the heights it flies at. Flights without far samples keep the
    pooled map, and so do all when the maps' spread is below the practical gap at hover. A
    given map (``max_thrust_n``) is never replaced."""
    if pooled.given:
        return pooled
    est: dict[str, tuple[float, float]] = {}
    when: dict[str, float] = {}
    block = _block(signals)
    for sig in signals:
        pair = _far_samples(sig, vehicle)
        if pair is None or len(pair[0]) < 2 * block:
            continue
        try:
            m = estimate_thrust_map(pair[0], pair[1], vehicle, FAR_Z_OVER_R, block)
        except ValueError:
            continue
        se = (m.ci95_n[1] - m.ci95_n[0]) / (2 * 1.96)
        if se > 0:
            est[sig.log.name] = (m.max_thrust_n, se)
            when[sig.log.name] = float(sig.log["t"][0]) + float(np.mean(pair[2]))
    if len(est) < 2:
        return pooled
    from scipy.stats import chi2

    k = np.array([v for v, _ in est.values()])
    w = 1.0 / np.array([se for _, se in est.values()]) ** 2
    mean = float(np.sum(w * k) / np.sum(w))
    q = float(np.sum(w * (k - mean) ** 2))
    p = float(chi2.sf(q, len(k) - 1))
    # a spread of the maps smaller than the practical gap (in specific force at hover) is no
    # difference worth a map per flight: far samples at different heights hold such spreads
    # from a ground effect's far field
    spread = float(np.ptp(k)) * pooled.hover_thrust_cmd / vehicle.airframe.mass_kg
    offsets = (
        p < HETEROGENEITY_ALPHA
        and spread >= PRACTICAL_GAP["dynamics"]
        and _offsets_beat_drift([s for s in signals if s.log.name in est], vehicle, block)
    )
    per = {name: v for name, (v, _) in est.items()} if offsets else {}
    return replace(
        pooled,
        per_flight_n=per,
        heterogeneity_p=p,
        per_flight_t_s={name: when[name] for name in per},
    )


def _offsets_beat_drift(
    signals: list[FlightSignals], vehicle: VehicleDescription, block: int
) -> bool:
    """Do per-flight maps explain the far samples better than one map drifting with the time
    since each flight's start (information criterion, n_eff = samples / block)? A thrust drift
    within every flight also makes flights' far samples differ when they sit at different
    times; that is an effect to diagnose, not a per-flight map."""
    us, fs, ts, ids = [], [], [], []
    for i, sig in enumerate(signals):
        far = _far_samples(sig, vehicle)
        assert far is not None
        us.append(far[0])
        fs.append(vehicle.airframe.mass_kg * far[1])
        ts.append(far[2])
        ids.append(np.full(len(far[0]), i, dtype=np.intp))
    u, f, t = (np.concatenate(x) for x in (us, fs, ts))
    g = np.concatenate(ids)
    offsets = np.zeros((len(u), len(signals)))
    offsets[np.arange(len(u)), g.astype(np.intp)] = u
    drift = np.column_stack([u, u * t])
    n_eff = max(len(u) / max(block, 1), 2.0)

    def ic(design: np.ndarray) -> float:
        coef, *_ = np.linalg.lstsq(design, f, rcond=None)
        ss = float(np.sum((f - design @ coef) ** 2))
        return n_eff * float(np.log(ss / len(u))) + 2.0 * design.shape[1]

    return ic(offsets) < ic(drift)


def dynamics_channel(
    sig: FlightSignals, vehicle: VehicleDescription, thrust: ThrustMapEstimate
) -> Channel | None:
    """The dynamics residual, or None if the log has no thrust command."""
    if sig.cmd is None or sig.specific_force_m_s2 is None:
        return None
    keep = _in_flight(sig)
    height = sig.height_m[keep]
    cmd = sig.cmd[keep]
    max_thrust_n = thrust.for_log(sig.log.name)
    nominal = max_thrust_n * cmd * nominal_ground_ratio(vehicle, height) / vehicle.airframe.mass_kg
    return Channel(
        name="dynamics",
        log=sig.log.name,
        t=sig.t[keep],
        measured=sig.specific_force_m_s2[keep],
        nominal=nominal,
        height_m=height,
        vz_m_s=sig.vz_m_s[keep],
        # the unbroken series too: a lag or a delay of the command runs through the samples
        # left out (contact, saturation), never across the gaps they leave
        inputs={"cmd": cmd, "t_full": sig.t, "cmd_full": sig.cmd},
        constants={
            "max_thrust_n": max_thrust_n,
            "mass_kg": vehicle.airframe.mass_kg,
            "t0_s": float(sig.log["t"][0]),
            "map_t_s": thrust.measured_at_s(sig.log.name, float(sig.log["t"][0])),
            "cmd_band_ratio": sig.cmd_band_ratio,
        },
        source=sig.accel_source,
    )


def thrust_over_hover(sig: FlightSignals) -> FloatArray | None:
    """The thrust command over its median in flight (off the ground) [-], on the analysis
    grid: the rotor wash an altimeter fault model needs (0 with the motors stopped, ~1 in
    hover); None without a thrust command or a sample in flight."""
    if sig.cmd is None or not np.any(~sig.landed):
        return None
    hover = float(np.median(sig.cmd[~sig.landed]))
    if not hover > 0.0:
        return None
    return np.clip(sig.cmd / hover, 0.0, None)


def sensor_channel(sig: FlightSignals, name: str, column: str) -> Channel | None:
    """``column`` minus the reference height at the sensor's own update instants.

    The reference is truth (for the altimeter: vision when there is no truth). None when the
    log lacks the column or a reference that is not the column itself.
    """
    log = sig.log
    if not log.has(column):
        return None
    ref_col = "truth_z" if log.has("truth_z") else "z_vision"
    if ref_col == column or not log.has(ref_col):
        return None
    t, x, ref = log["t"], log[column], log[ref_col]
    if ref_col == "z_vision":
        ref = _unhold(t, ref)
    if is_held(x):
        m = update_mask(x)
    else:
        dt = float(np.median(np.diff(t)))
        step = max(1, round(1.0 / (ANALYSIS_RATE_HZ * dt)))
        x, ref = moving_average(x, step), moving_average(ref, step)
        m = np.zeros(len(t), dtype=bool)
        m[::step] = True
    vz = np.interp(t[m], sig.t, sig.vz_m_s)
    inputs = {"t_full": t, "ref_full": ref}
    wash = thrust_over_hover(sig)
    if wash is not None:
        inputs["thrust_over_weight"] = np.interp(t[m], sig.t, wash)
        inputs["wash_full"] = np.interp(t, sig.t, wash)
    for extra in ("x", "y"):
        if log.has(extra):
            inputs[extra] = log[extra][m]
    return Channel(
        name=name,
        log=log.name,
        t=t[m],
        measured=x[m],
        nominal=ref[m],
        height_m=ref[m],
        vz_m_s=vz,
        inputs=inputs,
        source=f"{column} - {ref_col} at {column} updates",
    )


def build_channels(
    sig: FlightSignals, vehicle: VehicleDescription, thrust: ThrustMapEstimate | None
) -> dict[str, Channel]:
    """Every channel this log supports, by name."""
    channels: dict[str, Channel | None] = {
        "dynamics": dynamics_channel(sig, vehicle, thrust) if thrust else None,
        "altimeter": sensor_channel(sig, "altimeter", "alt"),
        "vision": sensor_channel(sig, "vision", "z_vision"),
    }
    return {k: v for k, v in channels.items() if v is not None and len(v.t) >= 10}
