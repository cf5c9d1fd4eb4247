"""Benchmarks and commands that need an optional extra name it and its install command when it
is missing (the package is made unimportable in a child process: ``sys.modules[name] = None``,
Python's own way to block an import), instead of a traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.paths import PROJECT_ROOT

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

ROOT = PROJECT_ROOT



def _run_without(module: str, code: str) -> subprocess.CompletedProcess[str]:
    prelude = f"import sys; sys.modules[{module!r}] = None; "
    return subprocess.run(
        [sys.executable, "-c", prelude + code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=240,
    )


def _script(path: str, *args: str) -> str:
    return (
        f"import runpy; sys.argv = [{path!r}, *{list(args)!r}]; "
        f"runpy.run_path({path!r}, run_name='__main__')"
    )


def _gcs(*args: str) -> str:
    return f"from lab.cli import app; app({list(args)!r})"


@pytest.mark.parametrize(
    ("module", "code", "extra"),
    [
        ("rotorpy", _script("benchmarks/bench_physics.py", "--seconds", "0.01"), "bench"),
        ("ray", _script("benchmarks/bench_campaign.py", "2"), "ray"),
        ("atheris", _script("fuzz/fuzz_bridge.py", "tlog"), "fuzz"),
        ("ray", _gcs("campaign", "{spec}", "--executor", "ray"), "ray"),
        ("torch", _gcs("ge-vision", "train", "--data", "missing.npz"), "train"),
    ],
)
def test_missing_extra_names_the_extra_and_the_command(
    module: str, code: str, extra: str, tmp_path: Path
) -> None:
    spec = tmp_path / "c.yaml"  # a one-run campaign
    spec.write_text("name: c\nscenarios: [hover-ge]\ncontrollers: [pd]\nseeds: {count: 1}\n")
    out = _run_without(module, code.replace("{spec}", str(spec)))
    text = out.stdout + out.stderr
    assert out.returncode == 2, text[-2000:]
    assert f"optional extra '{extra}'" in text and f"pip install -e '.[{extra}]'" in text, text
    assert "Traceback" not in text, text[-2000:]


def test_every_named_extra_is_in_pyproject() -> None:
    import tomllib

    from core.optional_extras import EXTRAS

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    for extra, package in EXTRAS.values():
        assert extra in extras, (extra, package)
