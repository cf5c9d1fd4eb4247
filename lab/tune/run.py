"""Run a tuning spec: build the problem, run each optimiser of ``runs`` on the executor, and
return a JSON-able record (the thesis's numbers beside ours where there are any)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from lab.campaign.executors import Executor, make_executor
from lab.campaign.expand import canonical_value, validate
from lab.tune import full_model, reduced_model
from lab.tune.optimize import (
    BatchObjective,
    Counter,
    Gradient,
    OptResult,
    fd_gradient,
    polak_ribiere,
    quasi_newton,
)
from lab.tune.problems import Bounded, FullObjective, ReducedObjective, ScenarioObjective
from lab.tune.signals import ShapedNoise
from lab.tune.spec import (
    FullSection,
    ReducedSection,
    RunSpec,
    ScenarioSection,
    SignalSpec,
    TuneSpec,
    seed_list,
)

FULL_GAIN_NAMES = tuple(
    f"{g}{i}" for g in ("kp", "kv", "keta", "komega") for i in (1, 2, 3)
)  # Table 4.6 names


def _signals(
    specs: Sequence[SignalSpec] | None, rng: np.random.Generator, n: int, dt: float
) -> np.ndarray | None:
    if specs is None:
        return None
    rngs = rng.spawn(len(specs))
    noises: list[ShapedNoise] = [s.noise() for s in specs]
    return np.stack([s.sample(r, n, dt) for s, r in zip(noises, rngs, strict=True)], axis=1)


def reduced_problem(sec: ReducedSection) -> reduced_model.PDTuning:
    """The PDTuning of ``sec``, its test signals drawn from ``signal_seed``."""
    n = round(sec.duration_s / sec.dt_s)
    z_rng, rate_rng, input_rng = np.random.default_rng(sec.signal_seed).spawn(3)
    z = None if sec.z_ref_signal is None else sec.z_ref_signal.noise().sample(z_rng, n, sec.dt_s)
    return reduced_model.PDTuning(
        x0=tuple(sec.x0), refs=tuple(sec.refs), r_weight=sec.r_weight,  # type: ignore[arg-type]
        duration_s=sec.duration_s, dt_s=sec.dt_s, z_ref_signal=z,
        rate_disturbance=_signals(sec.rate_disturbance, rate_rng, n, sec.dt_s),
        input_disturbance=_signals(sec.input_disturbance, input_rng, n, sec.dt_s),
    )  # fmt: skip


def full_problem(sec: FullSection) -> full_model.BacksteppingTuning:
    n = round(sec.duration_s / sec.dt_s)
    ref_rng, dist_rng = np.random.default_rng(sec.signal_seed).spawn(2)
    return full_model.BacksteppingTuning(
        p_ref=tuple(sec.p_ref), psi_ref=sec.psi_ref, gamma_u=tuple(sec.gamma_u),  # type: ignore[arg-type]
        gamma_tau=tuple(sec.gamma_tau), r_weight=sec.r_weight,  # type: ignore[arg-type]
        duration_s=sec.duration_s, dt_s=sec.dt_s,
        reference_signal=_signals(sec.reference_signal, ref_rng, n, sec.dt_s),
        torque_disturbance=_signals(sec.torque_disturbance, dist_rng, n, sec.dt_s),
    )  # fmt: skip


Bounds = Sequence[tuple[float | None, float | None]]


def optimise(
    spec: TuneSpec, run: RunSpec, obj: BatchObjective, x0: np.ndarray,
    adjoint: Gradient | None = None, bounds: Bounds | None = None,
) -> tuple[OptResult, float]:  # fmt: skip
    """One optimiser run: (result, wall seconds)."""
    cnt = Counter(obj)
    if run.gradient == "adjoint":
        if adjoint is None:
            raise ValueError("this problem has no adjoint gradient")
        grad = adjoint
    else:
        grad = fd_gradient(cnt, spec.fd_step, run.gradient)
    t0 = time.perf_counter()
    if run.method == "cg":
        res = polak_ribiere(cnt, x0, grad, max_iter=spec.max_iter, gtol=spec.gtol, ftol=spec.ftol)
    else:
        method: Literal["BFGS", "L-BFGS-B"] = "BFGS" if run.method == "bfgs" else "L-BFGS-B"
        res = quasi_newton(cnt, x0, grad, method=method, max_iter=spec.max_iter, gtol=spec.gtol,
                           bounds=bounds if run.method == "lbfgsb" else None)  # fmt: skip
    return res, time.perf_counter() - t0


def _run_record(res: OptResult, run: RunSpec, wall: float, names: Sequence[str], values) -> dict:
    return {
        "method": run.method,
        "gradient": run.gradient,
        "values": dict(zip(names, values, strict=True)),
        "J": res.fun,
        "iterations": res.n_iter,
        "cost_evaluations": res.points,
        "parallel_batches": res.batches,
        "wall_s": wall,
        "message": res.message,
        "history": [[i, f, g] for i, f, g in res.history],
    }


def _first_below(history: list[tuple[int, float, float]], level: float) -> int | None:
    return next((i for i, f, _ in history if f <= level), None)


def tune_reduced(spec: TuneSpec, sec: ReducedSection, ex: Executor) -> dict[str, Any]:
    prob = reduced_problem(sec)
    obj = ReducedObjective(prob, ex)
    x0 = np.asarray(sec.initial, dtype=np.float64)
    record: dict[str, Any] = {"initial_J": reduced_model.cost(prob, x0), "runs": []}
    for run in spec.runs:
        res, wall = optimise(spec, run, obj, x0, obj.adjoint, [(0.0, None)] * obj.n)
        entry = _run_record(res, run, wall, reduced_model.GAIN_NAMES, res.x.tolist())
        if sec.compare_table_4_3:
            entry["first_iteration_below"] = {
                k: _first_below(res.history, v["J"])
                for k, v in reduced_model.THESIS_TABLE_4_3.items()
            }
        record["runs"].append(entry)
    if sec.compare_table_4_3:
        record["thesis_table_4_3"] = {
            k: {
                "gains": dict(zip(reduced_model.GAIN_NAMES, v["gains"], strict=True)),
                "J_thesis": v["J"],
                "J_of_thesis_gains_here": reduced_model.cost(prob, v["gains"]),
            }
            for k, v in reduced_model.THESIS_TABLE_4_3.items()
        }
    return record


def tune_full(spec: TuneSpec, sec: FullSection, ex: Executor) -> dict[str, Any]:
    prob = full_problem(sec)
    obj = FullObjective(prob, ex)
    x0 = np.asarray(sec.initial, dtype=np.float64)
    record: dict[str, Any] = {"initial_J": full_model.cost(prob, x0), "runs": []}
    for run in spec.runs:
        res, wall = optimise(spec, run, obj, x0, None, [(0.0, None)] * obj.n)
        record["runs"].append(_run_record(res, run, wall, FULL_GAIN_NAMES, res.x.tolist()))
    return record


def _stats(values: np.ndarray) -> dict[str, float]:
    return {
        "mean": float(np.mean(values)),
        "sd": float(np.std(values, ddof=1)) if values.size > 1 else 0.0,
    }


def tune_scenario(spec: TuneSpec, sec: ScenarioSection, ex: Executor) -> dict[str, Any]:
    overrides = tuple((k, canonical_value(v)) for k, v in sec.set.items())
    params = tuple(Bounded(p.path, p.initial, p.lower, p.upper) for p in sec.params)
    rows = [sec.controller] + ([sec.baseline] if sec.baseline else [])
    start = tuple(sorted({**dict(overrides), **{p.path: p.initial for p in params}}.items()))
    validate(sec.scenario, start, rows)  # paths, plugin parameters and rows, before any run
    train, test = tuple(seed_list(sec.train_seeds)), tuple(seed_list(sec.test_seeds))
    obj = ScenarioObjective(sec.scenario, sec.controller, params, train, ex, overrides)
    u0 = obj.initial_u()
    names = [p.path for p in params]
    record: dict[str, Any] = {
        "scenario": sec.scenario, "controller": sec.controller, "set": dict(sec.set),
        "train_seeds": list(train), "test_seeds": list(test), "runs": [],
        "initial": obj.values_of(u0),
    }  # fmt: skip
    test_before = obj.rmse_by_seed([u0], test)[0]
    record["test_rmse_before"] = _stats(test_before)
    if sec.baseline is not None:
        record["baseline"] = sec.baseline
        record["test_rmse_baseline"] = _stats(obj.rmse_by_seed([u0], test, sec.baseline)[0])
    for run in spec.runs:
        res, wall = optimise(spec, run, obj, u0, None, None)
        values = list(obj.values_of(res.x).values())
        entry = _run_record(res, run, wall, names, values)
        entry["train_rmse_before"] = res.history[0][1]
        after = obj.rmse_by_seed([res.x], test)[0]
        entry["test_rmse_after"] = _stats(after)
        entry["test_seeds_improved"] = int(np.sum(after < test_before))
        record["runs"].append(entry)
    return record


def run_tuning(
    spec: TuneSpec, *, executor: str | None = None, workers: int | None = None,
    address: str | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Run ``spec`` (arguments override the spec's executor settings); the JSON-able record."""
    name = executor or spec.executor
    t0 = time.perf_counter()
    with make_executor(name, workers or spec.workers, address or spec.address) as ex:
        section = spec.section()
        if isinstance(section, ReducedSection):
            body = tune_reduced(spec, section, ex)
        elif isinstance(section, FullSection):
            body = tune_full(spec, section, ex)
        else:
            body = tune_scenario(spec, section, ex)
        n_workers = ex.workers
    return {
        "name": spec.name, "problem": spec.problem, "executor": name, "workers": n_workers,
        "fd_step": spec.fd_step, "wall_s": time.perf_counter() - t0, **body,
    }  # fmt: skip
