"""``gcs ge-vision dataset|train|eval`` and ``gcs sim table-pass`` (thesis 5.3, 6.3)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table as RichTable

from gcs.cli_console import make_console

ge_app = typer.Typer(no_args_is_help=True, help="GE detection from optical flow (thesis 5.3).")
console = make_console()


@ge_app.command("dataset")
def dataset_cmd(
    out: Annotated[Path, typer.Option(help="output .npz")] = Path("ge_flow_dataset.npz"),
    seed: int = 0,
) -> None:
    """Fly the SITL data-set flights and save the balanced flow samples with their splits."""
    from lab.ge_vision.dataset import SPLITS, build_dataset, flight_specs

    ds = build_dataset(flight_specs(seed), seed)
    ds.save(out)
    for i, name in enumerate(SPLITS):
        m = ds.split == i
        console.print(f"{name}: {int(m.sum())} samples, {int(ds.y[m].sum())} GE")
    console.print(f"saved {out}")


def parse_arch(text: str):
    """``c-l-d`` (e.g. ``2-32-0``) as an :class:`~gcs.ge_vision.model.Arch`."""
    from gcs.ge_vision.model import Arch

    try:
        return Arch(*(int(v) for v in text.split("-")))
    except (TypeError, ValueError) as err:
        msg = f"architecture must be convs-units-dense, e.g. 2-32-0: {err}"
        raise typer.BadParameter(msg) from err


@ge_app.command("train")
def train_cmd(
    data: Annotated[Path, typer.Option(help=".npz from `gcs ge-vision dataset`")],
    out: Annotated[Path, typer.Option(help="trained network .npz")] = Path("ge_cnn.npz"),
    seed: Annotated[list[int] | None, typer.Option(help="training seed; repeat: spread")] = None,
    epochs: Annotated[int, typer.Option(min=1)] = 15,
    search: Annotated[bool, typer.Option(help="train the thesis's 27 architectures")] = False,
    arch: Annotated[
        list[str] | None, typer.Option(help="architecture convs-units-dense, e.g. 1-32-0; repeat")
    ] = None,
    mirror: Annotated[bool, typer.Option(help="add left-right mirrored samples")] = False,
    threads: Annotated[int, typer.Option(min=1, help="torch CPU threads")] = 1,
    patience: Annotated[
        int, typer.Option(min=0, help="stop after this many epochs without a lower val loss; 0 off")
    ] = 0,
    train_samples: Annotated[
        int, typer.Option(min=0, help="class-balanced subset of the train split; 0 = all")
    ] = 0,
    subset_seed: Annotated[int, typer.Option(help="seed of the --train-samples draw")] = 0,
    json_out: Annotated[Path | None, typer.Option("--json", help="write the runs as JSON")] = None,
    markdown: Annotated[Path | None, typer.Option(help="write a ranked markdown table")] = None,
) -> None:
    """Train the chosen 2-conv-32 network, or --arch / --search ones, and score each on the
    test flights (needs the optional extra ``train``: PyTorch). The chosen architecture (else
    the first one) is saved to --out, one file per seed (NAME-seedS.npz) when several."""
    import json

    from core.optional_extras import MissingExtraError, import_extra
    from gcs.ge_vision.model import CHOSEN, THESIS_FAMILY
    from lab.ge_vision.dataset import Dataset
    from lab.ge_vision.train import SPREAD_FIELDS, fit_and_score, markdown_table, mean_sd

    try:
        import_extra("torch", "gcs ge-vision train")
    except MissingExtraError as err:
        console.print(str(err), style="red", markup=False, highlight=False)
        raise typer.Exit(2) from None
    archs = list(THESIS_FAMILY) if search else [parse_arch(a) for a in arch or []] or [CHOSEN]
    seeds = seed or [0]
    keep = CHOSEN if CHOSEN in archs else archs[0]
    wide = Console(width=max(console.width, 150))  # the run table has 11 columns
    ds = Dataset.load(data)
    settings = {"data": str(data), "epochs": epochs, "patience": patience, "threads": threads,
                "train_samples": train_samples, "subset_seed": subset_seed, "mirror": mirror,
                "batch": 20, "seeds": seeds}  # fmt: skip
    runs = []
    table = RichTable("architecture", "seed", "params", "epochs (best)", "val loss", "val acc",
                      "test acc", "precision", "recall", "ms/frame", "train s")  # fmt: skip
    for a in archs:
        for s in seeds:
            net, r = fit_and_score(a, ds, s, epochs, patience, train_samples, subset_seed,
                                   mirror, threads)  # fmt: skip
            runs.append(r)
            table.add_row(
                r.arch, str(s), str(r.params), f"{r.epochs_run} ({r.best_epoch})",
                f"{r.best_val_loss:.3f}", f"{r.val_acc:.3f}", f"{r.test_accuracy:.3f}",
                f"{r.test_precision:.3f}", f"{r.test_recall:.3f}", f"{r.infer_ms:.2f}",
                f"{r.train_s:.0f}",
            )  # fmt: skip
            console.print(f"{r.arch} seed {s}: val loss {r.best_val_loss:.3f}, "
                          f"test acc {r.test_accuracy:.3f} ({r.train_s:.0f} s)")  # fmt: skip
            if a == keep:
                path = out if len(seeds) == 1 else out.with_stem(f"{out.stem}-seed{s}")
                net.save(path)
                console.print(f"saved {path}")
            if json_out is not None:  # rewritten after every run: partial searches survive
                doc = {"settings": settings, "runs": [x.as_json() for x in runs]}
                json_out.write_text(json.dumps(doc, indent=1) + "\n")
    wide.print(table)
    if len(seeds) > 1:
        spread = RichTable("architecture", *(f"{f} mean +- sd" for f in SPREAD_FIELDS))
        for a in archs:
            mine = [r for r in runs if r.arch == a.name]
            spread.add_row(a.name, *("{:.3f} +- {:.3f}".format(*mean_sd(mine, f))
                                     for f in SPREAD_FIELDS))  # fmt: skip
        wide.print(spread)
    if markdown is not None:
        markdown.write_text(markdown_table(runs))


@ge_app.command("eval")
def eval_cmd(
    model: Annotated[Path | None, typer.Option(help="network .npz; default: shipped")] = None,
    data: Annotated[Path | None, typer.Option(help="data set .npz for balanced scores")] = None,
    seed: int = 0,
    on_frames: int = 3,
    off_frames: int = 3,
) -> None:
    """Detection scores on the unseen (test) flights, raw and with the hold; the FoE trend."""
    from gcs.ge_vision.detector import FrameHold
    from gcs.ge_vision.model import GeNet
    from lab.ge_vision.dataset import Dataset, flight_specs
    from lab.ge_vision.evaluate import detect_flight, foe_trend, scores

    net = GeNet.load(model)
    table = RichTable("samples", "n", "GE", "accuracy", "precision", "recall", "false pos.")

    def row(name: str, s: object) -> None:
        table.add_row(name, *(f"{getattr(s, k):.3f}" if isinstance(getattr(s, k), float)
                              else str(getattr(s, k)) for k in
                              ("n", "positives", "accuracy", "precision", "recall",
                               "false_positives")))  # fmt: skip

    if data is not None:
        x, y = Dataset.load(data).part("test")
        row("balanced test set (raw)", scores(y, net.probability(x) > 0.5))
    tests = [s for s in flight_specs(seed) if s.split == "test"]
    for veto in (False, True):
        runs = [detect_flight(s, net, FrameHold(on_frames, off_frames), veto=veto) for s in tests]
        truth = np.concatenate([r.truth for r in runs])
        tag = " + climb veto" if veto else ""
        row(f"test flights, every frame, raw{tag}",
            scores(truth, np.concatenate([r.raw for r in runs])))  # fmt: skip
        row(f"test flights, every frame, held{tag}",
            scores(truth, np.concatenate([r.held for r in runs])))  # fmt: skip
        for r in runs:
            if r.name.startswith(("normal-up", "normal-down")):
                row(f"{r.name} (held{tag})", scores(r.truth, r.held))
    console.print(table)
    trends = RichTable("GE test flight", "normal slope", "GE slope", "normal median v",
                       "GE median v", "n normal/GE")  # fmt: skip
    for spec in tests:
        if spec.table is None:
            continue
        f = foe_trend(spec, seed)
        trends.add_row(
            spec.name, f"{f.normal_slope_px_s:.1f} px/s", f"{f.ge_slope_px_s:.1f} px/s",
            f"{f.normal_median_px:.1f} px", f"{f.ge_median_px:.1f} px", f"{f.normal_n}/{f.ge_n}",
        )  # fmt: skip
    console.print("FoE vertical coordinate v (pixels, down; 160x120 camera):")
    console.print(trends)


def table_pass_cmd(
    case: Annotated[str, typer.Option(help="5.3 (0.3 m gap at 0.7 m) or 6.3 (1 m table)")] = "6.3",
    seed: int = 0,
    speed: Annotated[float | None, typer.Option(help="forward speed [m/s]")] = None,
    law: Annotated[list[str] | None, typer.Option(help="laws to fly; default: all")] = None,
) -> None:
    """Forward flight over a table: height error over it for each law (thesis 5.3 / 6.3)."""
    import dataclasses

    from gcs.ge_vision.table_cases import CASE_5_3, CASE_6_3
    from lab.ge_vision.table_pass import LAWS, run_table_pass

    cases = {"5.3": CASE_5_3, "6.3": CASE_6_3}
    if case not in cases:
        raise typer.BadParameter(f"case must be one of {sorted(cases)}")
    c = cases[case] if speed is None else dataclasses.replace(cases[case], speed_m_s=speed)
    table = RichTable("law", "RMSE [m]", "peak [m]", "climb [m]", "climb prevented", "exit dip [m]")
    laws = law or list(LAWS)
    unknown = sorted(set(laws) - set(LAWS))
    if unknown:
        raise typer.BadParameter(f"unknown law(s) {unknown}; known: {', '.join(LAWS)}")
    for name in laws:
        r = run_table_pass(c, name, seed)
        prevented = "yes" if r.climb_m < 0.25 * (c.height_m - c.gap_m) else "no"
        table.add_row(
            name,
            f"{r.rmse_m:.4f}",
            f"{r.peak_m:.4f}",
            f"{r.climb_m:.3f}",
            prevented,
            f"{r.exit_dip_m:.3f}",
        )
    console.print(
        f"table-pass {case}: flight {c.height_m:.2f} m, table top {c.height_m - c.gap_m:.2f} m, "
        f"{c.speed_m_s:.2f} m/s, seed {seed}; errors over the table; climb prevented = climb "
        "below a quarter of the table height; exit dip: start height minus the lowest height "
        "after the table"
    )
    console.print(table)


def register(app: typer.Typer, sim_app: typer.Typer) -> None:
    """Add ``ge-vision`` to the main app and ``table-pass`` to ``gcs sim``."""
    app.add_typer(ge_app, name="ge-vision")
    sim_app.command("table-pass")(table_pass_cmd)
