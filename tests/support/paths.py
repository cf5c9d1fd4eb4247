"""Where the project's files are, for tests that read them."""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[2]
"""The checkout's root (pyproject.toml, config.yaml, campaigns/, sitl/data/)."""
