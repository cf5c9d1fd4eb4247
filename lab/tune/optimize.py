"""Optimisers over a batch objective (a cost whose evaluations at several points run in
parallel on an executor).

- ``fd_gradient``: the first-order difference gradient (4.7), dJ/dk_j ~ (J(k + h e_j) - J(k)) / h
  (the n shifted points in one parallel batch, J(k) reused: n + 1 simulations), or central
  differences (2n points);
- ``polak_ribiere``: Polak-Ribiere(+) conjugate gradient (4.1.4) with a soft line search whose
  trial steps are also one parallel batch: a geometric ladder of steps around the expected one,
  the best that satisfies Armijo's condition, refined by a parabola through its neighbours;
  restarts on steepest descent when beta < 0, every n iterations or when d is not a descent
  direction;
- ``quasi_newton``: scipy's BFGS / L-BFGS-B with the same gradient, for comparison.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np
from scipy.optimize import minimize

Gradient = Callable[[np.ndarray, float], np.ndarray]
"""(x, J(x)) -> dJ/dx."""

DIVERGED_COST = 1e12
"""The cost given to a point whose simulation diverged (a finite wall the line searches of
both CG and scipy back away from)."""


class BatchObjective(Protocol):
    """A cost of an n-vector; ``values`` evaluates many points (in parallel)."""

    @property
    def n(self) -> int: ...

    def values(self, points: Sequence[np.ndarray]) -> list[float]: ...


@dataclass
class Counter:
    """Wraps an objective, counting the points evaluated and batches sent; a non-finite cost
    becomes ``DIVERGED_COST``."""

    objective: BatchObjective
    points: int = 0
    batches: int = 0

    @property
    def n(self) -> int:
        return self.objective.n

    def values(self, points: Sequence[np.ndarray]) -> list[float]:
        self.points += len(points)
        self.batches += 1
        out = self.objective.values(points)
        return [min(v, DIVERGED_COST) if math.isfinite(v) else DIVERGED_COST for v in out]


def fd_gradient(
    obj: BatchObjective, step: float | np.ndarray, scheme: Literal["forward", "central"] = "forward"
) -> Gradient:
    """The difference gradient of ``obj`` with step(s) ``step`` (eq. 4.7 for "forward")."""

    def grad(x: np.ndarray, fx: float) -> np.ndarray:
        h = np.broadcast_to(np.asarray(step, dtype=np.float64), x.shape)
        eye = np.eye(x.size) * h
        if scheme == "forward":
            up = obj.values([x + e for e in eye])
            return (np.asarray(up) - fx) / h
        vals = obj.values([x + e for e in eye] + [x - e for e in eye])
        return (np.asarray(vals[: x.size]) - np.asarray(vals[x.size :])) / (2.0 * h)

    return grad


@dataclass
class OptResult:
    """Best point, its cost, iterations, the history (iteration, J, |g|_inf), the reason to
    stop, and the objective points evaluated (simulations = points x seeds)."""

    method: str
    x: np.ndarray
    fun: float
    n_iter: int
    message: str
    points: int = 0
    batches: int = 0
    history: list[tuple[int, float, float]] = field(default_factory=list)


def _line_search(
    obj: BatchObjective, x: np.ndarray, fx: float, slope: float, d: np.ndarray, alpha0: float,
    trials: int, c1: float = 1e-4, max_rounds: int = 4,
) -> tuple[float, float] | None:  # fmt: skip
    """(alpha, J(x + alpha d)) satisfying Armijo, or None; see the module."""
    ladder = alpha0 * 2.0 ** (np.arange(trials) - (trials - 2))
    for _ in range(max_rounds):
        vals = np.asarray(obj.values([x + a * d for a in ladder]))
        ok = vals <= fx + c1 * ladder * slope
        if ok.any():
            i = int(np.argmin(np.where(ok, vals, np.inf)))
            best_a, best_f = float(ladder[i]), float(vals[i])
            if i == trials - 1 and trials > 1:  # still falling at the top: look further
                ladder = ladder * 2.0 ** (trials - 1)
                more = np.asarray(obj.values([x + a * d for a in ladder[1:]]))
                j = int(np.argmin(more))
                if more[j] < best_f:
                    return float(ladder[1 + j]), float(more[j])
                return best_a, best_f
            if 0 < i < trials - 1:
                refined = _parabola(ladder[i - 1 : i + 2], vals[i - 1 : i + 2])
                if refined is not None:
                    f_ref = obj.values([x + refined * d])[0]
                    if f_ref < best_f:
                        return refined, f_ref
            return best_a, best_f
        ladder = ladder / 2.0**trials
    return None


def _parabola(a: np.ndarray, f: np.ndarray) -> float | None:
    """Vertex of the parabola through three (alpha, J) points, if it is a minimum inside."""
    if not np.all(np.isfinite(f)):
        return None
    (a0, a1, a2), (f0, f1, f2) = a, f
    den = (a0 - a1) * (a0 - a2) * (a1 - a2)
    c2 = (a2 * (f1 - f0) + a1 * (f0 - f2) + a0 * (f2 - f1)) / den
    if not c2 > 0.0:
        return None
    c1 = (a2**2 * (f0 - f1) + a1**2 * (f2 - f0) + a0**2 * (f1 - f2)) / den
    vertex = -c1 / (2.0 * c2)
    return float(vertex) if a0 < vertex < a2 else None


def polak_ribiere(
    obj: BatchObjective, x0: Sequence[float] | np.ndarray, grad: Gradient, *, max_iter: int = 200,
    gtol: float = 1e-6, ftol: float = 1e-12, ls_trials: int = 6,
    callback: Callable[[int, np.ndarray, float, float], None] | None = None,
) -> OptResult:  # fmt: skip
    """Minimise ``obj`` from ``x0`` by PR+ conjugate gradient (see the module). Stops when
    |g|_inf <= gtol, when an iteration lowers J by less than ftol (1 + |J|), after
    ``max_iter`` iterations, or when the line search finds no decrease along -g."""
    cnt = obj if isinstance(obj, Counter) else Counter(obj)
    x = np.asarray(x0, dtype=np.float64).copy()
    fx = cnt.values([x])[0]
    if fx >= DIVERGED_COST:
        raise ValueError(f"the simulation diverges at the initial point {x.tolist()}")
    g = grad(x, fx)
    d = -g
    alpha = min(1.0, 0.1 * (1.0 + float(np.linalg.norm(x))) / max(float(np.linalg.norm(g)), 1e-300))
    res = OptResult("polak-ribiere cg", x, fx, 0, "max_iter reached")
    res.history.append((0, fx, float(np.max(np.abs(g)))))
    since_restart = 0
    for it in range(1, max_iter + 1):
        if np.max(np.abs(g)) <= gtol:
            res.message = f"gradient below gtol ({gtol:g})"
            break
        slope = float(g @ d)
        if slope >= 0.0:
            d, slope, since_restart = -g, -float(g @ g), 0
        found = _line_search(cnt, x, fx, slope, d, alpha, ls_trials)
        if found is None:
            if since_restart == 0:
                res.message = "line search found no decrease along -g"
                break
            d, since_restart = -g, 0
            continue
        step, f_new = found
        x_new = x + step * d
        g_new = grad(x_new, f_new)
        decrease = fx - f_new
        beta = max(0.0, float(g_new @ (g_new - g)) / max(float(g @ g), 1e-300))
        since_restart += 1
        if since_restart >= x.size:
            beta, since_restart = 0.0, 0
        d_new = -g_new + beta * d
        slope_new = float(g_new @ d_new)
        # Nocedal & Wright (3.60): the next first trial keeps alpha * slope
        alpha = step * slope / slope_new if slope_new < 0.0 else step
        x, fx, g, d = x_new, f_new, g_new, d_new
        res.history.append((it, fx, float(np.max(np.abs(g)))))
        res.n_iter = it
        if callback is not None:
            callback(it, x, fx, float(np.max(np.abs(g))))
        if decrease <= ftol * (1.0 + abs(fx)):
            res.message = f"relative decrease below ftol ({ftol:g})"
            break
    res.x, res.fun, res.points, res.batches = x, fx, cnt.points, cnt.batches
    return res


def quasi_newton(
    obj: BatchObjective, x0: Sequence[float] | np.ndarray, grad: Gradient, *,
    method: Literal["BFGS", "L-BFGS-B"] = "BFGS", max_iter: int = 200, gtol: float = 1e-6,
    bounds: Sequence[tuple[float | None, float | None]] | None = None,
) -> OptResult:  # fmt: skip
    """scipy's quasi-Newton ``method`` with ``grad`` (cost values cached per point)."""
    cnt = obj if isinstance(obj, Counter) else Counter(obj)
    cache: dict[bytes, float] = {}
    history: list[tuple[int, float, float]] = []

    def fun(x: np.ndarray) -> float:
        key = np.asarray(x, dtype=np.float64).tobytes()
        if key not in cache:
            cache[key] = cnt.values([np.asarray(x, dtype=np.float64)])[0]
        return cache[key]

    def jac(x: np.ndarray) -> np.ndarray:
        return grad(np.asarray(x, dtype=np.float64), fun(x))

    def record(xk: np.ndarray) -> None:
        history.append((len(history) + 1, fun(xk), float("nan")))

    options = {"maxiter": max_iter, "gtol": gtol}
    out = minimize(fun, np.asarray(x0, dtype=np.float64), jac=jac, method=method,
                   bounds=bounds, options=options, callback=record)  # fmt: skip
    return OptResult(
        method.lower(),
        np.asarray(out.x),
        float(out.fun),
        int(out.nit),
        str(out.message),
        cnt.points,
        cnt.batches,
        [(0, fun(np.asarray(x0, dtype=np.float64)), math.nan), *history],
    )
