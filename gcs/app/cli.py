"""The ``gcs fly`` command."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from gcs.cli_console import link_url_or_exit, make_console, settings_or_exit

if TYPE_CHECKING:
    from core.settings import Settings
    from gcs.app.flight_data import FlightResult
    from gcs.app.fly import FlyRequest

console = make_console()


def _fmt(value: object, spec: str = ".4f") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return format(value, spec) if isinstance(value, float) and spec != "s" else str(value)


def fly(
    controller: Annotated[
        list[str] | None,
        typer.Option(
            help="bebop-hover: pd | ftc1 | ftc2 | multi | ..._kf; table-pass: uncorrected | pd "
            "| ftc-residual | ftc-cnn | ftc-cnn+residual | ftc-foe (repeatable)"
        ),
    ] = None,
    scenario: Annotated[str, typer.Option(help="bebop-hover | table-pass")] = "bebop-hover",
    case: Annotated[str, typer.Option(help="table-pass case: 5.3 | 6.3 (thesis)")] = "6.3",
    seed: Annotated[int | None, typer.Option(help="simulation seed (default: config seed)")] = None,
    url: Annotated[
        str | None, typer.Option(help="vehicle URL; default: start the built-in SITL")
    ] = None,
    video: Annotated[
        str | None,
        typer.Option(
            help="frames from: udp://[HOST]:PORT (RTP H.264; the built-in SITL then streams "
            "there), rtsp://..., a file, a device index; 'discover' (camera protocol) or "
            "'mavlink' (image stream). Default: the MAVLink image stream on the built-in SITL, "
            "the announced camera stream (else the image stream) on --url"
        ),
    ] = None,
    camera_url: Annotated[
        str | None,
        typer.Option(help="the camera component's own MAVLink link, e.g. udpin://0.0.0.0:14561"),
    ] = None,
    arm: Annotated[
        bool,
        typer.Option(
            "--arm", help="arm and fly the vehicle at --url (without it: preflight checks only)"
        ),
    ] = False,
    config: Annotated[Path | None, typer.Option(help="configuration file")] = None,
    speed: Annotated[float | None, typer.Option(help="built-in SITL speed factor")] = None,
    rerun: Annotated[str | None, typer.Option(help="off | file | spawn | connect")] = None,
    json_file: Annotated[Path | None, typer.Option("--json", help="write the runs as JSON")] = None,
    firmware: Annotated[
        str | None,
        typer.Option(
            help="arducopter | px4: start real SITL firmware (GEBRIDGE_ARDUCOPTER / "
            "GEBRIDGE_PX4) on the project's physics for each flight, fly it, stop both"
        ),
    ] = None,
    firmware_param: Annotated[
        list[str] | None,
        typer.Option(help="NAME=VALUE: a firmware parameter over sitl/data's file (repeatable)"),
    ] = None,
    backend: Annotated[str | None, typer.Option(help="pymavlink | mavsdk (link.backend)")] = None,
) -> None:
    """Fly a scenario: bebop-hover (Table 5.5 set-up; PD then the inner-model law, both scored
    with the Kalman detector, unless --controller is given: pd, ftc1, ftc2 are the thesis rows) or
    table-pass (thesis 5.3 / 6.3; PD then FTC gated by the residual). A vehicle at --url is
    checked (streams, health, frames, SLAM) and armed only with --arm; it flies the first
    controller only unless --controller names more."""
    from core.camera.calibration import CalibrationError
    from gcs.app.fly import FlyRequest, fly_all  # heavy (OpenCV, rerun): only when flying
    from gcs.app.scenario_flights import scenario_flight

    try:
        chosen = scenario_flight(scenario, case)
    except ValueError as err:
        raise typer.BadParameter(str(err)) from None
    default = ["pd_kf", "inner_model"] if scenario == "bebop-hover" else ["pd", "ftc-residual"]
    if url is not None:
        default = default[:1]  # a real vehicle flies one controller unless more are asked for
    controllers = controller or default
    unknown = [c for c in controllers if c not in chosen.controllers()]
    if unknown:
        raise typer.BadParameter(
            f"unknown controller(s) {unknown} for {scenario}; "
            f"choose from: {', '.join(chosen.controllers())}"
        )

    if firmware is not None:
        from gcs.app.firmware_sitl import CAMERA_LISTEN, FIRMWARES, LINKS

        if firmware not in FIRMWARES:
            raise typer.BadParameter(f"--firmware {firmware!r}: choose from {', '.join(FIRMWARES)}")
        if url is not None:
            raise typer.BadParameter("--firmware starts its own vehicle: drop --url")
        url, arm = LINKS[firmware].url, True
        camera_url = camera_url or CAMERA_LISTEN
        config = config or LINKS[firmware].gcs_config
    overrides: dict[str, object] = {}
    if backend is not None:
        overrides["link.backend"] = backend
    if speed is not None:
        overrides["clock.speed_factor"] = speed
    if rerun is not None:
        overrides["rerun.mode"] = rerun
    settings = settings_or_exit(console, config, overrides)
    seed_value = settings.seed if seed is None else seed
    try:  # the scenario's own values under the configuration: a misfit is a config error
        for c in controllers:
            chosen.outer_loop(chosen.vehicle_settings(settings, c), c, seed_value)
    except ValueError as err:
        console.print(f"[red]configuration does not fit {scenario}: {err}[/red]", highlight=False)
        raise typer.Exit(2) from None
    link_url_or_exit(console, "--url", url)
    link_url_or_exit(console, "--camera-url", camera_url)
    if url is None and (arm or camera_url):
        raise typer.BadParameter("--arm and --camera-url are for a vehicle at --url")
    if url is not None and not arm:
        console.print(f"[yellow]{url}: preflight checks only; pass --arm to arm and fly[/yellow]")
    requests = [
        FlyRequest(
            c,
            seed_value,
            url,
            video,
            scenario=scenario,
            case=case,
            arm=url is None or arm,
            camera_url=camera_url,
        )
        for c in controllers
    ]
    try:
        if firmware is not None:
            runs = fly_on_firmware(settings, requests, firmware, speed, tuple(firmware_param or ()))
        else:
            runs = fly_all(settings, requests)
    except CalibrationError as err:  # a camera file that cannot be used: before any flight
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(2) from None
    table = Table(title=f"gcs fly: {chosen.label}")
    columns = [
        ("controller", "controller", "s"),
        ("seed", "seed", "s"),
        ("RMSE [m]", "rmse", ".4f"),
        ("peak [m]", "max_error", ".3f"),
    ]
    if scenario == "table-pass":
        columns += [
            ("climb [m]", "climb_m", ".3f"),
            ("exit dip [m]", "exit_dip_m", ".3f"),
            ("gated", "gate_fraction", ".2f"),
        ]
    else:
        columns += [("precision", "precision", ".2f"), ("recall", "recall", ".2f")]
    if any("rmse_vs_slam" in r for r in runs):
        columns.append(("z_ref - z_vision RMS [m] (no truth)", "rmse_vs_slam", ".4f"))
    columns += [
        ("SLAM ATE [m]", "slam_ate", ".4f"),
        ("latency [ms]", "median_latency_ms", ".1f"),
        ("capture->setpoint [ms]", "median_capture_latency_ms", ".1f"),
        ("landed", "landed", "s"),
    ]
    for title, _, _ in columns:
        table.add_column(title)
    for r in runs:
        table.add_row(*(_fmt(r.get(key), spec) for _, key, spec in columns))
    console.print(table)
    for r in runs:
        if r.get("rmse_against"):
            console.print(f"{r['controller']}: RMSE and peak measured against {r['rmse_against']}")
        if r.get("error"):
            console.print(f"[red]{r['controller']}: {r['error']}[/red]")
        console.print(f"{r['controller']}: " + ", ".join(f"{k} {v}" for k, v in r["files"].items()))
    if json_file is not None:
        json_file.write_text(json.dumps({"runs": runs}, indent=2), encoding="utf-8")
        console.print(f"wrote {json_file}")
    if any(r.get("error") for r in runs):
        raise typer.Exit(1)


def fly_on_firmware(
    settings: Settings,
    requests: list[FlyRequest],
    firmware: str,
    speed: float | None,
    params: tuple[str, ...],
) -> list[FlightResult]:
    """Each request on its own fresh physics + firmware (same seed, same faults), stopped
    when the flight ends, however it ends."""
    import asyncio

    from gcs.app.firmware_sitl import FirmwareSitl, FirmwareStartError
    from gcs.app.fly import fly_once, run_dir_for

    runs: list[FlightResult] = []
    for req in requests:
        run_dir = run_dir_for(settings, req)
        sitl = FirmwareSitl(firmware, req.seed, run_dir, speed, params)  # type: ignore[arg-type]
        try:
            sitl.wait_ready()
            console.print(f"{firmware} up ({sitl.log_path}); flying {req.controller}")
            runs.append(asyncio.run(fly_once(settings, req, run_dir)))  # records beside its log
        except FirmwareStartError as err:
            console.print(f"[red]{err}[/red]", highlight=False)
            raise typer.Exit(2) from None
        finally:
            sitl.stop()
    return runs
