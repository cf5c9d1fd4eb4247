"""The ray executor on a local ray started by the test: same campaign, same results as local."""

from __future__ import annotations

import dataclasses

import pandas as pd
import pytest
import ray

from lab.campaign.executors import RayExecutor, RunFailed
from lab.campaign.expand import expand
from lab.campaign.runner import run_campaign
from lab.campaign.spec import parse_campaign
from lab.campaign.worker import TIMING_COLUMNS, execute

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

SPEC = {
    "name": "ray-vs-local", "scenarios": ["hover-ge"], "controllers": ["pd", "ftc1"],
    "seeds": {"start": 7, "count": 2},
    "set": {"duration_s": 8.0, "rmse_from_s": 4.0, "fault": "stochastic_ge",
            "fault_params.rate_hz": 0.5, "fault_params.magnitude_m": 0.3},
}  # fmt: skip


def test_same_campaign_same_results_on_local_and_ray(tmp_path):
    c = parse_campaign(SPEC)
    local = run_campaign(c, executor="local", workers=2, out_dir=tmp_path / "local",
                         show_progress=False)  # fmt: skip
    with RayExecutor(workers=2) as ex:
        assert ray.is_initialized() and ex.workers == 2
        tasks = expand(c)
        bad = dataclasses.replace(tasks[0], scenario="mars-hover")
        with pytest.raises(RunFailed, match="run 1 failed: OverrideError: unknown scenario"):
            ex.map(execute, [tasks[0], bad])
        on_ray = run_campaign(c, executor="ray", out_dir=tmp_path / "ray", show_progress=False)
    assert not ray.is_initialized()
    assert on_ray.n_ran == local.n_ran == 4
    drop = list(TIMING_COLUMNS)
    pd.testing.assert_frame_equal(
        local.results.drop(columns=drop), on_ray.results.drop(columns=drop)
    )
