"""SITL flights past a table, their GE labels, and the flow data set (thesis 5.3.1)."""

import numpy as np
import pytest

from lab.ge_vision.dataset import (
    SPLITS,
    build_dataset,
    flight_specs,
    ge_flight,
    normal_flight,
)
from lab.ge_vision.flight import flight_settings, fly


def test_ge_label_only_over_the_table_while_pushed_up():
    spec = ge_flight(0.3, 0.2, seed=5, split="test")
    frames = list(fly(flight_settings(spec.table), spec.start_m, spec.plan, spec.seed))
    ge = [f for f in frames if f.ge]
    assert ge, "no GE frames over a table 0.3 m below"
    edge = spec.table.x0_m - 0.12 - 0.08  # arm length + rotor radius ahead of the centre
    assert all(f.x_m > edge for f in ge)
    assert all(not f.ge for f in frames if f.x_m < edge)
    z_before = np.mean([f.z_m for f in frames if f.x_m < edge])
    assert max(f.z_m for f in frames) - z_before > 0.2  # the range jump lifts it (6.3)
    assert max(f.vz_m_s for f in ge) > 0.2


def test_normal_flight_has_no_ge_and_frames_are_100x100():
    spec = normal_flight("up", 0, seed=1, split="train")
    frames = list(fly(flight_settings(None), spec.start_m, spec.plan, spec.seed))
    assert not any(f.ge for f in frames)
    assert frames[0].image.shape == (100, 100) and frames[0].image.dtype == np.uint8


def test_specs_split_by_flight_and_cover_the_thesis_grid():
    specs = flight_specs(0)
    grid = [s for s in specs if s.table is not None and s.start_m[1] == 0.0]
    extra = [s for s in specs if s.table is not None and s.start_m[1] != 0.0]
    assert len(grid) == 16 and {s.split for s in grid} == set(SPLITS)
    assert len(extra) == 16 and {s.split for s in extra} == {"train"}
    assert len({s.name for s in specs}) == len(specs)
    moves = {s.name.split("-")[1] for s in specs if s.table is None}
    assert moves == {"left", "right", "forward", "back", "up", "down", "ccw", "cw"}
    assert flight_specs(0) == specs and flight_specs(1) != specs


@pytest.mark.e2e
def test_dataset_balanced_seeded_and_split_by_flight():
    specs = [ge_flight(0.2, 0.2, 11, "train"), normal_flight("cw", 0, 12, "train"),
             ge_flight(0.3, 0.2, 13, "test"), normal_flight("left", 0, 14, "test")]  # fmt: skip
    a = build_dataset(specs, seed=4)
    assert a.x.shape[1:] == (100, 100, 2) and a.x.dtype == np.float32
    for s in (0, 2):
        m = a.split == s
        assert m.sum() > 10 and a.y[m].sum() * 2 == m.sum()
    for f in np.unique(a.flight):
        assert len(np.unique(a.split[a.flight == f])) == 1
    assert np.abs(a.x[a.y == 1]).mean() > 0.0
    b = build_dataset(specs, seed=4)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.y, b.y)
