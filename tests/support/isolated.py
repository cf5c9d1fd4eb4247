"""Run a command inside a loopback-only network namespace (``unshare -n``, ``lo`` up): the way
every firmware test starts real ArduCopter / PX4 (their fixed ports stay private)."""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Mapping, Sequence
from typing import Any

import pytest

from tests.support.paths import PROJECT_ROOT

ARDUCOPTER_MARKS = [
    pytest.mark.e2e,
    pytest.mark.slow,
    pytest.mark.skipif(
        not os.environ.get("GEBRIDGE_ARDUCOPTER"),
        reason="GEBRIDGE_ARDUCOPTER unset: path of a built arducopter SITL binary",
    ),
]
"""The marks of a test module that flies real ArduCopter: skipped without its binary."""

LOOPBACK_UP = 'ip link set lo up && exec "$@"'


def run_isolated(
    argv: Sequence[str], timeout_s: float, env: Mapping[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """``argv`` in a fresh loopback-only namespace, from the project root; output captured."""
    return subprocess.run(
        ["unshare", "-n", "bash", "-c", LOOPBACK_UP, "bash", *argv],
        capture_output=True, text=True, timeout=timeout_s, cwd=PROJECT_ROOT,
        env={**os.environ, **(env or {})},
    )  # fmt: skip


def last_json(done: subprocess.CompletedProcess[str]) -> dict[str, Any]:
    """The JSON object a probe prints as its last line of output."""
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))
