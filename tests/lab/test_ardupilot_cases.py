"""The ArduPilot SITL generator's cases withhold their effects through what the firmware's
own physics reads (libraries/SITL, ArduPilot master)."""

from __future__ import annotations

from lab.diagnose.generators.ardupilot_sitl_cases import BATTERY_AH, cases


def test_the_battery_case_sets_the_frames_capacity_that_sim_battery_discharges() -> None:
    # SIM_Frame.cpp: battery->setup(model.battCapacityAh, ...); SIM_BATT_CAP_AH only gets a
    # default there and is read nowhere, so a case setting it flew on an endless battery
    drift = [c for c in cases(16) if "thrust_scale_drift" in c.truth]
    assert len(drift) == 4
    for c in drift:
        assert BATTERY_AH[0] <= c.withheld.frame["battCapacityAh"] <= BATTERY_AH[1]
        assert "SIM_BATT_CAP_AH" not in c.withheld.params
        assert c.withheld.params["MOT_BAT_VOLT_MAX"] == 0.0  # the firmware does not compensate
    assert all("battCapacityAh" not in c.withheld.frame for c in cases(16) if c not in drift)
