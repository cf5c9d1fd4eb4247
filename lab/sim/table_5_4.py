"""Readings of the thesis's Table 5.4 set-up (5.2.3) and their RMSE table.

The text leaves choices open; the author's Simulink model (``simulation/qr_vert_ctrl.slx`` and
``vars.mat`` in github.com/AMatusV/mrotor-sfaults-control, read, not copied) settles most:

- fault: Simulink's Uniform Random Number block with sample time ``sam_tim.bebop`` = 0.2 s,
  switched in on the closed intervals [5, 6], [15, 17], [25, 28] s (the text: "a uniform
  random generator"; the block's default sample time would be 0.1 s);
- inner loop: v_ref -> low-pass 1/(0.05 s + 1) -> saturation +-1 -> discrete PI (10, 10,
  forward Euler, 0.01 s, output +-g/2, no anti-windup, zero initial integral) on the
  unfiltered discrete derivative of ZOH_0.01(z + delta) (eq. 5.24's derivative) -> m (g + u)
  -> actuator lag 1/(0.1 s + 1) (zero initial thrust) -> eq. (5.36) GE -> drag 0.05 vz;
- outer loop: discrete PD (1, 0, 0.1) on e = z_ref - ZOH_0.05(z), unfiltered backward
  difference with no kick at t = 0 (eq. 5.22's derivative);
- detector: y_r and y_i both zero-order holds at 0.2 s, d/dt y_r the discrete derivative at
  0.2 s, J = sqrt(2 r1^2 + 0.5 r2^2) > 0.2;
- FTC 1: k_a = 0.3 when r2 > 0, else 0.1 (keyed on the rate); FTC 2: eq. (5.31) (the file
  has - rho sgn(s); kept as the thesis prints it, rho = 0.01 changes little).

The ``hover-ge`` default takes the file's loops, holds, fault block and keying, and the text's
plant: "besides the double integrator model (5.9), ... (5.36)" - the file's actuator lag and
drag are a reading of their own ("author's full file"). Not modelled: the PI's forward-Euler
integrator (ours is backward, one 0.01 s step apart) and the variable-step solver.

Still open: the RMSE window (the logged error from 0 s includes the 1 m -> 0.5 m step, which
alone gives >= 0.06, so 0.0214 cannot be from 0 s unless the logging differs) and the one
random draw (Simulink seed 0, not reproducible here: we report 20 seeds). ``READINGS`` are
the interpretations measured by ``interpretation_table``, each a change of the ``hover-ge``
default (:func:`gcs.scenarios.hover_ge`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import Any

from rich.markup import escape
from rich.table import Table

from gcs.scenarios import AUTHOR_FAULT_PERIOD_S, AUTHOR_PLANT_EXTRAS, Scenario
from lab.sim.report import run_campaign, summarize, thesis_improvements

PLAIN_MODEL: Mapping[str, Any] = MappingProxyType(
    {
        "vref_filter_s": 0.0,
        "actuator_lag_s": 0.0,
        "drag_n_s_m": 0.0,
        "trimmed_start": True,
        "inner_accel_limit_m_s2": math.inf,
        "inner_anti_windup": True,
        "inertial_period_s": 0.0,
    }
)
"""The text's plant only: the double integrator (5.9) with (5.36), trimmed, y_i continuous."""


def _with_fault_period(spec: Scenario, period_s: float) -> Scenario:
    return dataclasses.replace(
        spec, fault_params=MappingProxyType({**spec.fault_params, "sample_period_s": period_s})
    )


def _ftc1_keyed(spec: Scenario, asymmetry: str) -> Scenario:
    """``spec`` with its ftc1 row keyed on ``asymmetry`` ("rate" or "fault")."""
    row = spec.controllers["ftc1"]
    rows = {
        **spec.controllers,
        "ftc1": dataclasses.replace(
            row, params=MappingProxyType({**row.params, "asymmetry": asymmetry})
        ),
    }
    return dataclasses.replace(spec, controllers=MappingProxyType(rows))


def _text_only(spec: Scenario) -> Scenario:
    """The previous default: the text's plant, fault redrawn every 0.1 s, sign-keyed FTC 1."""
    plain = dataclasses.replace(spec, **PLAIN_MODEL)
    return _ftc1_keyed(_with_fault_period(plain, 0.1), "fault")


Reading = Callable[[Scenario], Scenario]


def _variant(**changes: Any) -> Reading:
    return lambda spec: dataclasses.replace(spec, **changes)


READINGS: Mapping[str, tuple[str, Reading]] = MappingProxyType(
    {
        "default": ("author's loops and holds on the text's plant (5.9) + (5.36)", lambda s: s),
        "RMSE from 0 s": ("statistics over the whole run", _variant(rmse_from_s=0.0)),
        "fault redrawn 0.1 s": (
            "the Uniform Random block's default sample time",
            lambda s: _with_fault_period(s, 0.1),
        ),
        "one fault value per window": (
            "one draw held for each fault window",
            lambda s: _with_fault_period(s, 3.0),
        ),
        "FTC 1 keyed on the fault sign": (
            "k_a+ while delta > 0 (rate-keyed: the author's block)",
            lambda s: _ftc1_keyed(s, "fault"),
        ),
        "no (5.36) GE thrust": ("GE ratio 1", _variant(ground_effect="none")),
        "y_i continuous": ("y_i not held at 0.2 s", _variant(inertial_period_s=0.0)),
        "no v_ref filter": ("without the 0.05 s low-pass", _variant(vref_filter_s=0.0)),
        "trimmed start": ("hover trim at t = 0", _variant(trimmed_start=True)),
        "PI with anti-windup": (
            "integral frozen in saturation",
            _variant(inner_anti_windup=True),
        ),
        "author's full file": (
            "+ actuator lag 0.1 s and drag 0.05 N s/m",
            _variant(**AUTHOR_PLANT_EXTRAS),
        ),
        "author's full file, no drag": (
            "+ actuator lag 0.1 s",
            _variant(actuator_lag_s=AUTHOR_PLANT_EXTRAS["actuator_lag_s"]),
        ),
        "author's full file, FTC 1 sign-keyed": (
            "+ lag and drag, k_a+ while delta > 0",
            lambda s: _ftc1_keyed(dataclasses.replace(s, **AUTHOR_PLANT_EXTRAS), "fault"),
        ),
        "text only (previous default)": (
            "double integrator + (5.36), trimmed, fault 0.1 s, sign-keyed",
            _text_only,
        ),
        "text only, fault redrawn 0.2 s": (
            "as above with the author's fault period",
            lambda s: _with_fault_period(_text_only(s), AUTHOR_FAULT_PERIOD_S),
        ),
        "text only, rate-keyed": (
            "previous default with FTC 1 keyed on the rate",
            lambda s: _ftc1_keyed(_text_only(s), "rate"),
        ),
    }
)
"""Name -> (what it changes, spec transform) of every measured interpretation."""

ROWS = ("pd", "ftc1", "ftc2")


def interpretation_table(
    base: Scenario, seeds: Sequence[int], readings: Sequence[str] | None = None
) -> list[dict[str, Any]]:
    """Per reading: PD / FTC 1 / FTC 2 mean RMSE over ``seeds``, the improvements (thesis
    definition, RMSE_PD / RMSE - 1), seeds better than PD, and the distance to the thesis
    (|PD - 0.0214| and each improvement's gap in points)."""
    thesis_imp = thesis_improvements(base)
    out = []
    for name in readings or list(READINGS):
        what, transform = READINGS[name]
        spec = transform(base)
        summary = summarize(run_campaign(spec, ROWS, seeds), spec)
        entry: dict[str, Any] = {"reading": name, "changes": what}
        for row in ROWS:
            entry[f"{row}_rmse"] = summary[row]["rmse"]
        for row in ROWS[1:]:
            entry[f"{row}_improvement_pct"] = summary[row]["improvement_pct"]
            entry[f"{row}_better_seeds"] = summary[row]["better_seeds"]
            entry[f"{row}_gap_points"] = summary[row]["improvement_pct"] - thesis_imp[row]
        entry["pd_gap_m"] = summary["pd"]["rmse"] - base.thesis["pd"]["rmse"]
        entry["ordering_ok"] = (
            summary["pd"]["rmse"] > summary["ftc1"]["rmse"] > summary["ftc2"]["rmse"]
        )
        out.append(entry)
    return out


def render_interpretations(rows: Sequence[Mapping[str, Any]], n_seeds: int) -> Table:
    """The readings as a table: RMSE of each row, improvements and their gaps to the thesis."""
    table = Table(
        title=f"Table 5.4 readings, {n_seeds} seeds (thesis: PD 0.0214, FTC 1 0.0172 "
        "(+24.4 %), FTC 2 0.0155 (+38.1 %))",
        caption="improvement = RMSE_PD / RMSE - 1; gap = ours - thesis [points]",
    )
    for col in ("reading", "PD", "FTC 1", "vs PD (gap)", "FTC 2", "vs PD (gap)", "order"):
        table.add_column(col, justify="left" if col == "reading" else "right")
    for r in rows:
        table.add_row(
            escape(r["reading"]),
            f"{r['pd_rmse']:.4f}",
            f"{r['ftc1_rmse']:.4f}",
            f"{r['ftc1_improvement_pct']:+.1f} % ({r['ftc1_gap_points']:+.1f})",
            f"{r['ftc2_rmse']:.4f}",
            f"{r['ftc2_improvement_pct']:+.1f} % ({r['ftc2_gap_points']:+.1f})",
            "yes" if r["ordering_ok"] else "no",
        )
    return table
