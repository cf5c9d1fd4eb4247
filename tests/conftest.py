"""Fixtures shared by the whole suite, and the ``e2e`` marker: every test under ``tests/e2e``
flies end to end over real sockets (SITL process, firmware or full ``gcs fly``), so
``pytest -m "not e2e"`` is the fast inner loop."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.support.sitl_rig import LockstepRig

E2E_DIR = Path(__file__).resolve().parent / "e2e"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if E2E_DIR in item.path.resolve().parents:
            item.add_marker(pytest.mark.e2e)


@pytest.fixture
def rig() -> Iterator[LockstepRig]:
    """A lock-step PX4-personality SITL with a raw MAVLink ground station."""
    r = LockstepRig()
    yield r
    r.close()
