"""The found effects as a fragment of the project's ``config.yaml`` (``gcs diagnose --export``).

Keys: ``ground_effect`` (a GE thrust model), ``effects`` (drag, actuator lag, ceiling, thrust
drift, and a latency found on the altimeter: the simulator's ``latency`` effect delays the
altimeter), ``altimeter.fault`` (the deterministic GE bias ``ge_bias``, the range jump, or the
fitted random process ``stochastic_ge``) and ``world.ceiling_m``. What the simulator has no
setting for (a latency of the thrust command or of vision, the thrust-map scale) is listed under
``not_exported`` with why, and left out of the fragment. The fragment is checked with the
project's config loader (:func:`core.settings.parse_settings`) before it is written.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from core.settings import parse_settings
from simgap.candidates import Candidate
from simgap.fit import FitResult, Verdict

ALTIMETER_FAULT_OF_FAMILY = {"altimeter_ground_effect": "ge_bias"}
"""Effect families whose simulator counterpart is an altimeter fault plugin."""


def _member_params(fit: FitResult, i: int, member: Candidate) -> dict[str, float]:
    """The fitted parameters of member ``i`` (combined fits prefix the later members)."""
    out = {}
    for k in member.specs:
        key = k if (i == 0 or k == "thrust_scale") else f"{member.effect}.{k}"
        out[k] = round(float(fit.params[key]), 6)
    return out


def fragment(verdict: Verdict) -> tuple[dict[str, Any], dict[str, str]]:
    """(config fragment, {effect: why it is not exported}) of a verdict."""
    frag: dict[str, Any] = {}
    skipped: dict[str, str] = {}
    for fit in verdict.combination:
        for i, m in enumerate(fit.members):
            params = _member_params(fit, i, m)
            scale = params.pop("thrust_scale", None)
            if scale is not None and abs(scale - 1.0) > 0.02:
                skipped[f"thrust_scale@{m.channel}"] = (
                    f"thrust map scale {scale:.3f}: set vehicle.thrust_to_weight accordingly"
                )
            tau = params.pop("estimator_tau_s", None)
            if tau is not None and tau > 0.01:
                skipped[f"estimator_tau_s@{m.channel}"] = (
                    f"the fault reached the log through the autopilot's estimator (lag "
                    f"{tau:.2f} s): the simulator's own estimator filters the exported fault"
                )
            _place(frag, skipped, m, params)
    if verdict.stochastic is not None and verdict.stochastic.recognised:
        if "fault" in frag.get("altimeter", {}):
            skipped[frag["altimeter"]["fault"]["name"]] = "replaced by the random fault process"
        frag.setdefault("altimeter", {})["fault"] = verdict.stochastic.fragment
    return frag, skipped


def _place(
    frag: dict[str, Any], skipped: dict[str, str], m: Candidate, params: dict[str, float]
) -> None:
    where = f"{m.effect}@{m.channel}"
    if m.kind == "ground_effect":
        frag["ground_effect"] = {"name": m.effect, "params": params}
    elif m.family in ALTIMETER_FAULT_OF_FAMILY:
        frag.setdefault("altimeter", {})["fault"] = {
            "name": ALTIMETER_FAULT_OF_FAMILY[m.family],
            "params": params,
        }
    elif m.kind == "thrust_map":
        skipped[where] = (
            f"the vehicle's thrust map is not linear (curvature {params.get('curvature', 0):.2f}):"
            " a property of its motors and ESCs, set in the vehicle's thrust model, not an effect"
        )
    elif m.kind == "fault":
        skipped[where] = "a range jump needs the surface geometry (world.boxes): add it by hand"
    elif m.family == "latency" and m.channel != "altimeter":
        skipped[where] = f"the simulator's latency delays the altimeter, not the {m.channel}"
    elif m.family == "ceiling_effect":
        frag.setdefault("world", {})["ceiling_m"] = params.pop("ceiling_m")
        frag.setdefault("effects", []).append({"name": m.effect, "params": params})
    else:
        frag.setdefault("effects", []).append({"name": m.effect, "params": params})


def check_fragment(frag: Mapping[str, Any], source: str = "<diagnosis export>") -> None:
    """Raise ConfigError (a ValueError) unless the project's config loader accepts it."""
    parse_settings(dict(frag), source)


def write_fragment(verdict: Verdict, path: str | Path) -> tuple[dict[str, Any], dict[str, str]]:
    """Write the verdict's fragment as YAML (a comment lists what is not exported)."""
    frag, skipped = fragment(verdict)
    check_fragment(frag, str(path))
    head = [
        "# effects found by gcs diagnose: merge into config.yaml",
        f"# verdict: {verdict.family} ({verdict.effect}), {verdict.status}",
    ]
    head += [f"# not exported: {k}: {why}" for k, why in skipped.items()]
    body = yaml.safe_dump(frag, sort_keys=False) if frag else "{}\n"
    Path(path).write_text("\n".join(head) + "\n" + body, encoding="utf-8")
    return frag, skipped
