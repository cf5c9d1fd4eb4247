"""Campaign specs, overrides and grid expansion: validation with clear errors, run keys."""

from __future__ import annotations

import pytest

from gcs.scenarios import bebop_hover, hover_ge
from lab.campaign.expand import expand, run_key
from lab.campaign.overrides import OverrideError, apply_override, build_spec
from lab.campaign.spec import CampaignSpecError, load_campaign, parse_campaign
from tests.support.paths import PROJECT_ROOT

BASE = {"name": "t", "scenarios": ["hover-ge"], "controllers": ["pd"], "seeds": {"count": 2}}


def test_unknown_key_and_bad_values_name_the_key():
    with pytest.raises(CampaignSpecError, match="seedz"):
        parse_campaign({**BASE, "seedz": 3})
    with pytest.raises(CampaignSpecError, match=r"grid\.vision_delay_s"):
        parse_campaign({**BASE, "grid": {"vision_delay_s": []}})
    with pytest.raises(CampaignSpecError, match="executor"):
        parse_campaign({**BASE, "executor": "dask"})
    with pytest.raises(CampaignSpecError, match="both in set and grid"):
        parse_campaign({**BASE, "set": {"fault": "none"}, "grid": {"fault": ["none"]}})
    with pytest.raises(CampaignSpecError, match="distinct"):
        parse_campaign({**BASE, "seeds": [1, 1]})


def test_every_example_campaign_file_is_valid_and_expands():

    files = sorted(PROJECT_ROOT.joinpath("campaigns").glob("*.yaml"))
    assert files
    for f in files:
        tasks = expand(load_campaign(f))
        assert len(tasks) == len({t.key for t in tasks}) > 0


def test_override_paths_walk_fields_mappings_and_tuples():
    spec = hover_ge()
    s = apply_override(spec, "fault_params.magnitude_m", 0.3)
    assert s.fault_params["magnitude_m"] == 0.3 and "magnitude_m" not in spec.fault_params
    s = apply_override(spec, "detector_params.w.1", 0.7)
    assert s.detector_params["w"] == (2.0, 0.7)
    s = apply_override(spec, "controllers.ftc1.params.ka_pos", 0.6)
    assert s.controllers["ftc1"].params["ka_pos"] == 0.6
    assert s.controllers["pd"] is spec.controllers["pd"]
    assert apply_override(spec, "vision_delay_s", 0).vision_delay_s == 0.0


def test_swapping_a_plugin_drops_the_old_plugins_parameters():
    spec = hover_ge()  # scheduled faults with the author's 0.2 s sample period
    assert spec.fault == "scheduled" and "sample_period_s" in spec.fault_params
    s = apply_override(spec, "fault", "stochastic_ge")
    assert s.fault == "stochastic_ge" and dict(s.fault_params) == {}
    assert apply_override(spec, "fault", "scheduled").fault_params == spec.fault_params


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("vision_delay", 0.1, "unknown field; allowed: .*vision_delay_s"),
        ("controllers.ftc9.params.ka_pos", 0.1, "no such key; have: pd, ftc1"),
        ("detector_params.w.5", 1.0, "index out of range"),
        ("vision_delay_s", "fast", "expected a number"),
        ("thrust_limited", 1, "expected true/false"),
        ("rmse_from_s", 99.0, r"rmse_from_s = 99.0 s lies outside the 30.0 s flight"),
        ("name", "x", "cannot be overridden"),
    ],
)
def test_bad_override_is_a_clear_error(path, value, message):
    with pytest.raises(OverrideError, match=message):
        apply_override(hover_ge(), path, value)


def test_plugin_names_and_parameters_are_checked_before_any_run():
    bad_param = {
        **BASE,
        "grid": {"fault_params.magnitud_m": [0.1]},
        "set": {"fault": "stochastic_ge"},
    }
    with pytest.raises(OverrideError, match="magnitud_m"):
        expand(parse_campaign(bad_param))
    with pytest.raises(OverrideError, match=r"unknown.*'nope'"):
        expand(parse_campaign({**BASE, "grid": {"ground_effect": ["thesis", "nope"]}}))
    with pytest.raises(OverrideError, match="unknown controller 'lqr'"):
        expand(parse_campaign({**BASE, "controllers": ["lqr"]}))
    with pytest.raises(OverrideError, match="unknown scenario"):
        expand(parse_campaign({**BASE, "scenarios": ["mars-hover"]}))


def test_expansion_is_the_full_product_with_stable_distinct_keys():
    c = parse_campaign(
        {**BASE, "scenarios": ["hover-ge", "bebop-hover"], "controllers": ["pd", "ftc1"],
         "seeds": {"start": 3, "count": 2},
         "grid": {"vision_delay_s": [0.0, 0.05], "fault_params.magnitude_m": [0.1, 0.2, 0.3]},
         "set": {"fault": "stochastic_ge"}}
    )  # fmt: skip
    tasks = expand(c)
    assert len(tasks) == 2 * 6 * 2 * 2
    assert len({t.key for t in tasks}) == len(tasks)
    assert [t.key for t in expand(c)] == [t.key for t in tasks]
    t = tasks[0]
    assert t.key == run_key(t.scenario, t.controller, t.seed, t.overrides)
    assert run_key(t.scenario, t.controller, t.seed + 1, t.overrides) != t.key
    assert dict(t.point) == {"vision_delay_s": 0.0, "fault_params.magnitude_m": 0.1}
    # an int and a float grid value are the same input
    as_int = expand(parse_campaign({**BASE, "grid": {"vision_delay_s": [0]}}))
    as_float = expand(parse_campaign({**BASE, "grid": {"vision_delay_s": [0.0]}}))
    assert [t.key for t in as_int] == [t.key for t in as_float]


def test_build_spec_applies_overrides_in_order():
    s = build_spec("bebop-hover", {"fault": "none", "vision_period_s": 0.1})
    assert (s.fault, s.vision_period_s) == ("none", 0.1)
    assert bebop_hover().fault == "stochastic_ge"


def test_run_keys_do_not_depend_on_key_order_and_overlapping_paths_are_rejected():
    a = {**BASE, "set": {"fault": "stochastic_ge", "duration_s": 8.0}}
    b = {**BASE, "set": {"duration_s": 8.0, "fault": "stochastic_ge"}}
    assert [t.key for t in expand(parse_campaign(a))] == [t.key for t in expand(parse_campaign(b))]
    overlap = {**BASE, "set": {"detector_params": {"w": [1, 1], "j_th": 0.2}},
               "grid": {"detector_params.j_th": [0.1]}}  # fmt: skip
    with pytest.raises(OverrideError, match="overlap"):
        expand(parse_campaign(overlap))
