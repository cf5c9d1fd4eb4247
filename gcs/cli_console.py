"""What every ``gcs`` command shares: the rich console and loading the configuration."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.console import Console

from core.mavlink.urls import LinkUrlError, parse_url
from core.settings import ConfigError, Settings, load_settings


def make_console() -> Console:
    """A console; piped or captured output gets 160 columns instead of squeezed tables."""
    console = Console()
    return console if console.is_terminal else Console(width=160)


def settings_or_exit(
    console: Console, config: Path | None = None, overrides: dict[str, Any] | None = None
) -> Settings:
    """The validated settings, or the offending key printed and exit code 2."""
    try:
        return load_settings(config, overrides)
    except ConfigError as err:
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(2) from None


def link_url_or_exit(console: Console, option: str, url: str | None) -> None:
    """A ``--url``-like option that cannot be used (bad form, or a serial device that is not
    there) printed in one line naming the accepted forms, and exit code 2; before any run
    folder exists."""
    if url is None:
        return
    try:
        parsed = parse_url(url)
    except LinkUrlError as err:
        console.print(f"[red]{option}: {err}[/red]", highlight=False, soft_wrap=True)
        raise typer.Exit(2) from None
    if parsed.scheme == "serial" and not Path(parsed.device).exists():
        console.print(
            f"[red]{option} {url!r}: no device {parsed.device} (is it plugged in?)[/red]",
            highlight=False,
            soft_wrap=True,
        )
        raise typer.Exit(2)
