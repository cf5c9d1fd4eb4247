"""The soak's recording growth is per *simulated* minute, read from the flight CSV: a paced
simulation runs slower than the proxy's clock (wall x speed), which overstated the minutes and
understated the growth ~3x in a 30-minute paced soak."""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path

from lab.reliability.soak import Sampling, SoakSample, _newest_t_s, summarise


def _sample(k: int) -> SoakSample:
    wall = 10.0 * k
    return SoakSample(
        wall_s=wall,
        proxy_s=2.0 * wall,  # the proxy's clock at speed 2
        sim_s=0.5 * wall if k else math.nan,  # the paced simulation: a quarter of that
        rss_mb={"gcs": 240.0 + wall / 120.0},  # 1 MB per simulated minute ...
        anon_mb={"gcs": 200.0 + wall / 240.0},  # ... of which the heaps 0.5 MB
        cpu={"gcs": 0.3},
        asyncio_tasks=13,
        gc_objects=1000,
        c_in_use_mb=150.0 + wall / 240.0,  # 0.5 MB per simulated minute
        c_free_mb=2.0,
        python_blocks=100_000,
        proxy_in_flight=0,
        tlog_bytes=int(1e6 * 0.5 * wall / 60.0),  # 1 MB per simulated minute
        csv_bytes=0,
        frames_bytes=0,
    )


def test_growth_is_per_simulated_minute() -> None:
    out = summarise([_sample(k) for k in range(30)])
    assert math.isclose(out["tlog_mb_per_sim_min"], 1.0, rel_tol=1e-3)
    assert math.isclose(out["gcs"]["rss_mb_per_sim_min"], 1.0, rel_tol=1e-3)
    assert math.isclose(out["gcs"]["anon_mb_per_sim_min"], 0.5, rel_tol=1e-3)
    assert math.isclose(out["c_in_use_per_sim_min"], 0.5, rel_tol=1e-3)
    assert abs(out["c_free_per_sim_min"]) < 1e-9 and abs(out["python_blocks_per_sim_min"]) < 1e-9


def test_the_newest_complete_row_gives_the_simulation_time(tmp_path: Path) -> None:
    csv = tmp_path / "flight.csv"
    assert math.isnan(_newest_t_s(csv))  # not written yet
    csv.write_text("t,z_ref\n")
    assert math.isnan(_newest_t_s(csv))  # the header only
    csv.write_text("t,z_ref\n12.4,1.0\n" + "".join(f"{t:.2f},0.48\n" for t in range(13, 900)))
    with csv.open("a") as f:
        f.write("900.5,0.4")  # a row still being written
    assert _newest_t_s(csv) == 899.0


def test_samples_live_in_their_file_and_read_back_whole(tmp_path: Path) -> None:
    lines = tmp_path / "soak-samples.jsonl"
    sampling = Sampling(tmp_path, 10.0, lines)
    assert sampling.samples() == []  # nothing sampled yet
    written = [_sample(k) for k in range(1, 4)]
    lines.write_text("".join(json.dumps(asdict(s)) + "\n" for s in written))
    assert sampling.samples() == written
