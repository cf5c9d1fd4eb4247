"""config.yaml: typed, validated, complete; errors name the key and the allowed values."""

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from core.settings import ConfigError, Settings, default_config_text, load_settings, parse_settings
from lab.cli import app
from tests.support.paths import PROJECT_ROOT

ROOT_CONFIG = PROJECT_ROOT / "config.yaml"


def _fields(model: object, prefix: str = "") -> set[str]:
    out = set()
    for name in type(model).model_fields:
        value = getattr(model, name)
        if hasattr(type(value), "model_fields") and name not in (
            "ground_effect",
            "detector",
            "controller",
        ):
            out |= _fields(value, f"{prefix}{name}.")
        else:
            out.add(prefix + name)
    return out


def _keys(data: dict, prefix: str = "") -> set[str]:
    out = set()
    for k, v in data.items():
        if isinstance(v, dict) and k not in (
            "params",
            "stream_rates_hz",
            "ground_effect",
            "detector",
            "controller",
        ):
            out |= _keys(v, f"{prefix}{k}.")
        else:
            out.add(prefix + k)
    return out


def test_embedded_default_is_the_root_file_and_valid() -> None:
    assert default_config_text() == ROOT_CONFIG.read_text(encoding="utf-8")
    settings = load_settings()
    assert settings.vehicle.rotor_radius_m == pytest.approx(0.0762)
    assert settings.camera.pitch_deg == -83.0


def test_root_file_documents_every_setting() -> None:
    data = yaml.safe_load(ROOT_CONFIG.read_text(encoding="utf-8"))
    assert _keys(data) == _fields(Settings())


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ({"vehicle": {"mass_kgg": 1.0}}, "vehicle.mass_kgg: unknown key"),
        ({"vehicle": {"mass_kgg": 1.0}}, "allowed keys here: name, dynamics, mass_kg"),
        (
            {"camera": {"pitch_deg": 10.0}},
            "camera.pitch_deg: Input should be less than or equal to 0",
        ),
        ({"camera": {"width_px": "wide"}}, "camera.width_px"),
        ({"autopilot": {"personality": "betaflight"}}, "'px4' or 'ardupilot'"),
        ({"autopilot": {"system_id": 255}}, "autopilot.system_id"),
        ({"ground_effect": {"name": "magic"}}, "allowed: cheeseman_bennett"),
        (
            {"controller": {"name": "lqr"}},
            "controller.name: unknown controller 'lqr'; allowed: altimeter_pd, ftc1, ftc2",
        ),
        (
            {"safety": {"min_altitude_m": 2.0, "max_altitude_m": 1.0}},
            "max_altitude_m must be greater",
        ),
    ],
)
def test_bad_values_name_the_key(override: dict, expected: str) -> None:
    with pytest.raises(ConfigError) as err:
        parse_settings(override, "test.yaml")
    assert expected in str(err.value)
    assert "test.yaml" in str(err.value)


def test_dotted_overrides_and_missing_file(tmp_path: Path) -> None:
    s = load_settings(overrides={"vehicle.mass_kg": 1.5, "controller.name": "pd"})
    assert s.vehicle.mass_kg == 1.5 and s.controller.name == "pd"
    with pytest.raises(ConfigError, match="no such configuration file"):
        load_settings(tmp_path / "absent.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_settings(bad)


def test_cli_config_check(tmp_path: Path) -> None:
    runner = CliRunner()
    ok = runner.invoke(app, ["config", "check"])
    assert ok.exit_code == 0 and "ok" in ok.output
    bad = tmp_path / "bad.yaml"
    bad.write_text("camera:\n  rate_hz: -3\n")
    res = runner.invoke(app, ["config", "check", str(bad)])
    assert res.exit_code == 2
    assert "camera.rate_hz" in res.output


def test_a_file_names_only_what_it_changes(tmp_path: Path) -> None:
    """A partial file lies over the embedded default: its keys change, every other key keeps the
    embedded value (texture_px_per_m 400, not the schema's 200), lists are replaced whole."""
    path = tmp_path / "mine.yaml"
    path.write_text("world:\n  texture_size_m: 2.5\n  boxes: []\nseed: 7\n", encoding="utf-8")
    mine, default = load_settings(path), load_settings()
    assert mine.world.texture_size_m == 2.5 and mine.seed == 7 and mine.world.boxes == []
    assert mine.world.texture_px_per_m == default.world.texture_px_per_m == 400.0
    assert mine.model_dump(exclude={"seed", "world"}) == default.model_dump(
        exclude={"seed", "world"}
    )
    path.write_text("- a list\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_settings(path)
