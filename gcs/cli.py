"""``gcs-station``: the ground-station command line alone (fly, replay, convert, calibrate,
config, plugins). It imports neither the simulator (``sitl``) nor the lab, so it is what a
companion computer or a laptop pointed at a real drone installs and runs; the full ``gcs``
command (``lab.cli``) adds the diagnoser, the simulator tools and the benchmarks to it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gcs.app.cli import fly
from gcs.calibrate.cli import register as register_calibrate
from gcs.cli_console import make_console, settings_or_exit
from gcs.record.convert import convert
from gcs.replay.cli import replay

console = make_console()


def config_check(
    file: Annotated[
        Path | None, typer.Argument(help="YAML file; default: the embedded config")
    ] = None,
) -> None:
    """Validate a configuration file; exit 2 with the offending key on error."""
    settings_or_exit(console, file)
    console.print(f"{file or 'embedded default config.yaml'}: ok")


def list_plugins() -> None:
    """List every registered plugin by kind."""
    from plugins.controllers import CONTROLLERS
    from plugins.detectors import DETECTORS
    from plugins.effects import EFFECTS
    from plugins.faults import ALTIMETER_FAULTS
    from plugins.ground_effect import GROUND_EFFECTS

    for reg in (GROUND_EFFECTS, ALTIMETER_FAULTS, EFFECTS, CONTROLLERS, DETECTORS):
        console.print(f"[bold]{reg.kind}[/bold]: {', '.join(reg.names())}")


def register(app: typer.Typer) -> None:
    """Put the ground-station sub-commands on ``app``."""
    config_app = typer.Typer(no_args_is_help=True, help="Configuration files.")
    config_app.command("check")(config_check)
    app.add_typer(config_app, name="config")
    app.command("fly")(fly)
    app.command("convert")(convert)
    app.command("replay")(replay)
    app.command("plugins")(list_plugins)
    register_calibrate(app)


app = typer.Typer(no_args_is_help=True, add_completion=False, help=__doc__)
register(app)
