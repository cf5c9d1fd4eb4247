"""Reading the project's YAML inputs (config, campaign and tuning specs): one set of checks and
one wording of the errors, raised as the caller's own error type."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError


def parse_yaml(text: str, source: str, error: type[Exception]) -> Any:
    """Decode YAML ``text``; ``error`` names ``source`` when it is not valid YAML."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise error(f"{source}: not valid YAML: {err}") from None


def read_yaml(path: str | Path, error: type[Exception], what: str) -> Any:
    """Read and decode the ``what`` file ``path`` (missing, non-UTF-8 and bad YAML -> ``error``)."""
    p = Path(path)
    if not p.is_file():
        raise error(f"{p}: no such {what} file")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:  # found by fuzzing
        raise error(f"{p}: not a UTF-8 text file (byte {err.start})") from None
    return parse_yaml(text, str(p), error)


def describe_validation(err: ValidationError) -> str:
    """One indented ``key.path: reason`` line per pydantic error."""
    lines = []
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"]) or "<root>"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        elif e["type"] == "literal_error":
            msg = f"{msg} (got {e.get('input')!r})"
        lines.append(f"  {key}: {msg}")
    return "\n".join(lines)
