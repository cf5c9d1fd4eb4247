"""The ``gcs`` command line: the ground station's commands (``gcs.cli``), the sim-to-real gap
diagnoser (``simgap``) and the lab's simulator tools, assembled here above all of them
(``lab``). Each sub-command lives in the module that does the work."""

from __future__ import annotations

import typer

from gcs.cli import register as register_station
from lab.campaign.cli import register as register_campaign
from lab.chaos.cli import register as register_chaos
from lab.diagnose.cli import register as register_gap_bench
from lab.ge_vision.cli import register as register_ge_vision
from lab.reliability.cli import register as register_reliability
from lab.sim.cli import sim_app
from lab.tune.cli import register as register_tune
from simgap.cli import register as register_diagnose

app = typer.Typer(no_args_is_help=True, add_completion=False, help=__doc__)
app.add_typer(sim_app, name="sim")
register_station(app)
register_diagnose(app)
register_gap_bench(app)
register_campaign(app)
register_tune(app)
register_chaos(app)
register_reliability(app)
register_ge_vision(app, sim_app)
