"""gap-bench --logs: a generator case's flown logs are kept and read back for the same case only."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lab.diagnose.generators.cases import GeneratorCase, flown
from simgap.logs import FlightLog


def _log(name: str) -> FlightLog:
    t = np.arange(0.0, 1.0, 0.01)
    return FlightLog(name=name, columns={"t": t, "truth_z": np.ones_like(t)})


def test_a_case_is_flown_once_and_read_back(tmp_path: Path) -> None:
    flights: list[int] = []

    def fly(case: GeneratorCase) -> tuple[list[FlightLog], list[FlightLog]]:
        flights.append(case.index)
        return [_log(f"train{case.index}")], [_log(f"test{case.index}")]

    case = GeneratorCase("g", 3, "drag", ("drag",), {"c": 1.0}, 7)
    first = flown(case, fly, tmp_path)
    again = flown(case, fly, tmp_path)
    assert flights == [3]
    assert again[0][0].name == first[0][0].name == "train3"
    assert np.array_equal(again[1][0]["t"], first[1][0]["t"])
    # the same index with another withheld effect is flown, not read back
    changed = GeneratorCase("g", 3, "drag", ("drag",), {"c": 2.0}, 7)
    flown(changed, fly, tmp_path)
    assert flights == [3, 3]
    assert flown(case, fly, None) is not None and flights == [3, 3, 3]  # no store: flown
