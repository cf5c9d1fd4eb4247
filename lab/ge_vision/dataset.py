"""The GE / normal optical-flow data set generated in the SITL (thesis 5.3.1).

GE flights: forward at constant height (0.7 m) over a table whose top is
``gap`` in {0.2, 0.3, 0.4, 0.5} m below the vehicle at v in {0.05, 0.10, 0.15, 0.20} m/s.
Normal flights: hover then one move (left, right, forward, back, up, down, yaw either way)
with no table. A sample is the Farneback flow (FRAME_PX x FRAME_PX x 2, pixels per frame)
between consecutive 100x100 frames, labelled by the simulator's truth (GE = a rotor over the
table with thrust ratio above the threshold; see :mod:`lab.ge_vision.flight`). The frames of a
GE flight outside its GE interval are normal samples too (the table is in view, no push).
Splits are by flight (never frames of one flight in two splits) and each split is balanced by
drawing the larger class down at random (seeded).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcs.ge_vision.flow_input import dense_flow
from gcs.ge_vision.table_cases import Table
from lab.ge_vision.flight import Frame, Segment, flight_settings, fly

FLIGHT_HEIGHT_M = 0.7
GAPS_M = (0.2, 0.3, 0.4, 0.5)
SPEEDS_M_S = (0.05, 0.10, 0.15, 0.20)
NORMAL_MOVES: dict[str, tuple[tuple[float, float, float], float]] = {
    "left": ((0.0, 0.2, 0.0), 0.0),
    "right": ((0.0, -0.2, 0.0), 0.0),
    "forward": ((0.2, 0.0, 0.0), 0.0),
    "back": ((-0.2, 0.0, 0.0), 0.0),
    "up": ((0.0, 0.0, 0.2), 0.0),
    "down": ((0.0, 0.0, -0.2), 0.0),
    "ccw": ((0.0, 0.0, 0.0), 0.5),
    "cw": ((0.0, 0.0, 0.0), -0.5),
}
"""Normal-set moves: world velocity [m/s] and yaw rate [rad/s] (thesis 5.3.1's list)."""
SPLITS = ("train", "val", "test")


@dataclass(frozen=True, slots=True)
class FlightSpec:
    """One data-set flight: name, table (None: normal flight), start [m], plan, seed, split."""

    name: str
    table: Table | None
    start_m: tuple[float, float, float]
    plan: tuple[Segment, ...]
    seed: int
    split: str


def ge_flight(
    gap_m: float, speed_m_s: float, seed: int, split: str, y_m: float = 0.0
) -> FlightSpec:
    """Forward at FLIGHT_HEIGHT_M over a table ``gap_m`` below, from 0.3 m before its edge
    to 0.4 m past it, ``y_m`` to the left of the table's centre line."""
    table = Table(height_m=FLIGHT_HEIGHT_M - gap_m)
    start = (table.x0_m - 0.3, y_m, FLIGHT_HEIGHT_M)
    plan = (Segment(0.5, (0.0, 0.0, 0.0)), Segment(0.7 / speed_m_s, (speed_m_s, 0.0, 0.0)))
    name = f"ge-gap{gap_m:.1f}-v{speed_m_s:.2f}-y{y_m:+.2f}"
    return FlightSpec(name, table, start, plan, seed, split)


def normal_flight(move: str, rep: int, seed: int, split: str) -> FlightSpec:
    """Hover 0.5 s, then ``move`` for 4 s, at a height drawn from ``seed`` (0.5-0.9 m)."""
    vel, yaw_rate = NORMAL_MOVES[move]
    z0 = float(np.random.default_rng(seed).uniform(0.5, 0.9))
    plan = (Segment(0.5, (0.0, 0.0, 0.0)), Segment(4.0, vel, yaw_rate))
    return FlightSpec(f"normal-{move}-{rep}", None, (0.0, 0.0, z0), plan, seed, split)


NORMAL_REPS = ("train", "train", "val", "test")
"""Split of each repetition of the 8 normal moves."""


def flight_specs(seed: int) -> list[FlightSpec]:
    """The full set: the 16 GE flights of the thesis grid (10 train, 2 val, 4 test, drawn by
    ``seed``), a second train pass of the grid 0.15 m off the centre line, and the 8 normal
    moves once per entry of NORMAL_REPS."""
    rng = np.random.default_rng(seed)
    combos = [(g, v) for g in GAPS_M for v in SPEEDS_M_S]
    order = rng.permutation(len(combos))
    split_of = {int(i): "test" for i in order[:4]} | {int(i): "val" for i in order[4:6]}
    seeds = rng.integers(0, 2**31, size=2 * len(combos) + len(NORMAL_REPS) * len(NORMAL_MOVES))
    specs = [
        ge_flight(g, v, int(seeds[i]), split_of.get(i, "train")) for i, (g, v) in enumerate(combos)
    ]
    k = len(combos)
    for g, v in combos:
        specs.append(ge_flight(g, v, int(seeds[k]), "train", y_m=0.15))
        k += 1
    for rep, split in enumerate(NORMAL_REPS):
        for move in NORMAL_MOVES:
            specs.append(normal_flight(move, rep, int(seeds[k]), split))
            k += 1
    return specs


def flight_flows(spec: FlightSpec) -> Iterator[tuple[np.ndarray, Frame]]:
    """(flow into frame, frame) for every frame of the flight after the first."""
    prev: np.ndarray | None = None
    for frame in fly(flight_settings(spec.table), spec.start_m, spec.plan, spec.seed):
        if prev is not None:
            yield dense_flow(prev, frame.image), frame
        prev = frame.image


@dataclass(frozen=True, slots=True)
class Dataset:
    """x: (N, FRAME_PX, FRAME_PX, 2) float32 flow; y: (N,) 1 = GE; flight: (N,) index into
    ``names``; split: (N,) index into SPLITS; vz: (N,) true vertical speed [m/s]."""

    x: np.ndarray
    y: np.ndarray
    flight: np.ndarray
    split: np.ndarray
    vz: np.ndarray
    names: tuple[str, ...]

    def part(self, split: str) -> tuple[np.ndarray, np.ndarray]:
        mask = self.split == SPLITS.index(split)
        return self.x[mask], self.y[mask]

    def save(self, path: str | Path) -> None:
        np.savez_compressed(
            path, x=self.x, y=self.y, flight=self.flight, split=self.split, vz=self.vz,
            names=np.array(self.names),
        )  # fmt: skip

    @classmethod
    def load(cls, path: str | Path) -> Dataset:
        with np.load(path) as f:
            return cls(
                f["x"], f["y"], f["flight"], f["split"], f["vz"], tuple(str(n) for n in f["names"])
            )


def build_dataset(specs: list[FlightSpec], seed: int, normal_keep: float = 0.5) -> Dataset:
    """Fly every spec, keep every GE sample and each normal one with probability
    ``normal_keep`` (memory: normal frames outnumber GE ones about 8 to 1), then balance each
    split (seeded)."""
    rng = np.random.default_rng(seed)
    xs, ys, fl, sp, vz = [], [], [], [], []
    for i, spec in enumerate(specs):
        for flow, frame in flight_flows(spec):
            if not frame.ge and rng.random() >= normal_keep:
                continue
            xs.append(flow)
            ys.append(int(frame.ge))
            fl.append(i)
            sp.append(SPLITS.index(spec.split))
            vz.append(frame.vz_m_s)
    y, split = np.array(ys, dtype=np.int8), np.array(sp, dtype=np.int8)
    keep: list[np.ndarray] = []
    for s in range(len(SPLITS)):
        ge = np.flatnonzero((split == s) & (y == 1))
        normal = np.flatnonzero((split == s) & (y == 0))
        n = min(len(ge), len(normal))
        keep += [rng.choice(ge, n, replace=False), rng.choice(normal, n, replace=False)]
    idx = np.sort(np.concatenate(keep))
    return Dataset(
        x=np.stack(xs)[idx].astype(np.float32),
        y=y[idx],
        flight=np.array(fl, dtype=np.int16)[idx],
        split=split[idx],
        vz=np.array(vz)[idx],
        names=tuple(s.name for s in specs),
    )
