"""``link.signing_key_file``: the key read from a file (64 hex digits, whitespace ignored);
errors name the file and the problem, never the file's content."""

from __future__ import annotations

from pathlib import Path

import pytest

from core.settings import ConfigError, LinkSettings, load_settings
from gcs.link.signing import SigningKeyError, link_signing_key

KEY = bytes(range(32))


def test_the_key_is_read_from_the_file(tmp_path: Path) -> None:
    path = tmp_path / "vehicle.key"
    path.write_text(f"{KEY.hex()[:32]}\n  {KEY.hex()[32:]}\n", encoding="ascii")
    assert link_signing_key(LinkSettings(signing_key_file=str(path))) == KEY
    assert link_signing_key(LinkSettings()) is None


def test_a_missing_or_bad_file_names_the_file_not_the_content(tmp_path: Path) -> None:
    missing = tmp_path / "none.key"
    with pytest.raises(SigningKeyError, match=r"none\.key'?: cannot read it"):
        link_signing_key(LinkSettings(signing_key_file=str(missing)))
    short = tmp_path / "short.key"
    short.write_text("deadbeef" * 4, encoding="ascii")
    with pytest.raises(SigningKeyError, match=r"short\.key.*64 hex digits") as err:
        link_signing_key(LinkSettings(signing_key_file=str(short)))
    assert "deadbeef" not in str(err.value)


def test_one_key_source_and_setup_needs_a_key() -> None:
    with pytest.raises(ConfigError, match="not both"):
        load_settings(overrides={"link.signing_key_hex": "ab" * 32, "link.signing_key_file": "k"})
    with pytest.raises(ConfigError, match="signing_setup needs a key"):
        load_settings(overrides={"link.signing_setup": True})
