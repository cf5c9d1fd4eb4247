"""The ``gcs`` command line, assembled here above both the ground station and the simulator
(``lab``). Each sub-command lives in the module that does the work."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gcs.app.cli import fly
from gcs.calibrate.cli import register as register_calibrate
from gcs.chaos.cli import register as register_chaos
from gcs.cli_console import make_console, settings_or_exit
from gcs.diagnose.cli import register as register_diagnose
from gcs.record.convert import convert
from gcs.replay.cli import replay
from lab.campaign.cli import register as register_campaign
from lab.diagnose.cli import register as register_gap_bench
from lab.ge_vision.cli import register as register_ge_vision
from lab.reliability.cli import register as register_reliability
from lab.sim.cli import sim_app
from lab.tune.cli import register as register_tune

app = typer.Typer(no_args_is_help=True, add_completion=False, help=__doc__)
config_app = typer.Typer(no_args_is_help=True, help="Configuration files.")
app.add_typer(config_app, name="config")
app.add_typer(sim_app, name="sim")
console = make_console()
app.command("fly")(fly)
app.command("convert")(convert)
app.command("replay")(replay)
register_diagnose(app)
register_calibrate(app)
register_gap_bench(app)
register_campaign(app)
register_tune(app)
register_chaos(app)
register_reliability(app)
register_ge_vision(app, sim_app)


@config_app.command("check")
def config_check(
    file: Annotated[
        Path | None, typer.Argument(help="YAML file; default: the embedded config")
    ] = None,
) -> None:
    """Validate a configuration file; exit 2 with the offending key on error."""
    settings_or_exit(console, file)
    console.print(f"{file or 'embedded default config.yaml'}: ok")


@app.command("plugins")
def list_plugins() -> None:
    """List every registered plugin by kind."""
    from plugins.controllers import CONTROLLERS
    from plugins.detectors import DETECTORS
    from plugins.effects import EFFECTS
    from plugins.faults import ALTIMETER_FAULTS
    from plugins.ground_effect import GROUND_EFFECTS

    for reg in (GROUND_EFFECTS, ALTIMETER_FAULTS, EFFECTS, CONTROLLERS, DETECTORS):
        console.print(f"[bold]{reg.kind}[/bold]: {', '.join(reg.names())}")
