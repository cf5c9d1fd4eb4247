"""Train a network of the thesis family with PyTorch (optional extra ``train``) and export it
to the numpy :class:`~gcs.ge_vision.model.GeNet` (thesis 5.3.2: BCE, Adam, batches of 20,
min-max normalised input); score it on the unseen test flights (the architecture search).
Not needed to fly; imported only by ``gcs ge-vision train``."""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import asdict, dataclass

import numpy as np

from core.optional_extras import import_extra
from gcs.ge_vision.model import Arch, GeNet, normalise
from lab.ge_vision.dataset import Dataset
from lab.ge_vision.evaluate import scores


@dataclass(frozen=True, slots=True)
class History:
    """Per-epoch training loss / accuracy and validation loss / accuracy."""

    train_loss: list[float]
    train_acc: list[float]
    val_loss: list[float]
    val_acc: list[float]


def _torch():
    return import_extra("torch", "training (torch==2.13.0, CPU)")


def build(arch: Arch):
    """The torch module of ``arch`` (NCHW input, logits out)."""
    nn = _torch().nn
    layers: list = []
    c_in = 2
    for _ in range(arch.convs):
        layers += [nn.Conv2d(c_in, arch.units, 3), nn.ReLU(), nn.MaxPool2d(2)]
        c_in = arch.units
    layers.append(nn.Flatten())
    n_in = arch.units * arch.feature_side() ** 2
    for _ in range(arch.dense):
        layers += [nn.Linear(n_in, arch.units), nn.ReLU()]
        n_in = arch.units
    layers.append(nn.Linear(n_in, 1))
    return nn.Sequential(*layers)


def export(arch: Arch, module) -> GeNet:
    """Copy the torch weights into the numpy layouts of :class:`GeNet`."""
    convs = [m for m in module if m.__class__.__name__ == "Conv2d"]
    linears = [m for m in module if m.__class__.__name__ == "Linear"]
    params: dict[str, np.ndarray] = {}
    for i, m in enumerate(convs):
        params[f"conv{i}_w"] = m.weight.detach().numpy().transpose(2, 3, 1, 0)
        params[f"conv{i}_b"] = m.bias.detach().numpy()
    for i, m in enumerate(linears[:-1]):
        params[f"dense{i}_w"] = m.weight.detach().numpy().T
        params[f"dense{i}_b"] = m.bias.detach().numpy()
    params["out_w"] = linears[-1].weight.detach().numpy().T
    params["out_b"] = linears[-1].bias.detach().numpy()
    return GeNet(arch, params)


def mirrored(x: np.ndarray) -> np.ndarray:
    """Flow samples (N, H, W, 2) of the left-right mirrored scene: image columns reversed and
    the horizontal flow negated (the label is unchanged: ground effect has no handedness)."""
    out = x[:, :, ::-1, :].copy()
    out[..., 0] *= -1.0
    return out


def train(
    arch: Arch,
    train_xy: tuple[np.ndarray, np.ndarray],
    val_xy: tuple[np.ndarray, np.ndarray],
    seed: int,
    epochs: int = 15,
    batch: int = 20,
    lr: float = 1e-3,
    mirror: bool = False,
    threads: int = 1,
    patience: int = 0,
) -> tuple[GeNet, History]:
    """Train ``arch`` on raw flow samples (with ``mirror`` also on their mirrored copies) on
    ``threads`` CPU threads; with ``patience`` > 0 stop once the validation loss has not
    improved for that many epochs. Returns the exported network of the epoch with the lowest
    validation loss and the history."""
    torch = _torch()
    torch.manual_seed(seed)
    torch.set_num_threads(threads)
    rng = np.random.default_rng(seed)

    def tensors(xy: tuple[np.ndarray, np.ndarray]):
        x = torch.from_numpy(normalise(xy[0]).transpose(0, 3, 1, 2).copy())
        return x, torch.from_numpy(xy[1].astype(np.float32))

    if mirror:
        train_xy = (np.concatenate([train_xy[0], mirrored(train_xy[0])]),
                    np.concatenate([train_xy[1], train_xy[1]]))  # fmt: skip
    xt, yt = tensors(train_xy)
    xv, yv = tensors(val_xy)
    net = build(arch)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    loss_fn = torch.nn.BCEWithLogitsLoss()
    hist = History([], [], [], [])
    best: tuple[float, GeNet] | None = None
    for _ in range(epochs):
        net.train()
        order = torch.from_numpy(rng.permutation(len(xt)))
        losses, hits = 0.0, 0
        for k in range(0, len(xt), batch):
            idx = order[k : k + batch]
            opt.zero_grad()
            logits = net(xt[idx])[:, 0]
            loss = loss_fn(logits, yt[idx])
            loss.backward()
            opt.step()
            losses += loss.item() * len(idx)
            hits += int(((logits > 0).float() == yt[idx]).sum())
        net.eval()
        with torch.no_grad():  # in batches: a 128-unit conv layer over all samples is ~0.5 GB
            lv = torch.cat([net(xv[k : k + batch])[:, 0] for k in range(0, len(xv), batch)])
            val_loss = float(loss_fn(lv, yv))
            val_acc = float(((lv > 0).float() == yv).float().mean())
        hist.train_loss.append(losses / len(xt))
        hist.train_acc.append(hits / len(xt))
        hist.val_loss.append(val_loss)
        hist.val_acc.append(val_acc)
        if best is None or val_loss < best[0]:
            best = (val_loss, export(arch, net))
            check_export(best[1], val_xy[0][:20], torch.sigmoid(lv[:20]).numpy())
        elif patience and len(hist.val_loss) - 1 - int(np.argmin(hist.val_loss)) >= patience:
            break
    assert best is not None
    return best[1], hist


def check_export(net: GeNet, flows: np.ndarray, torch_p: np.ndarray) -> None:
    """RuntimeError unless the numpy network reproduces the torch probabilities."""
    err = float(np.max(np.abs(net.probability(flows) - torch_p)))
    if err > 1e-4:
        raise RuntimeError(f"exported network differs from torch by {err:.2e}")


def balanced_subset(
    xy: tuple[np.ndarray, np.ndarray], n: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` samples (n // 2 of each class, in data-set order) drawn without replacement."""
    x, y = xy
    per_class = n // 2
    picks = []
    for label in (0, 1):
        idx = np.flatnonzero(y == label)
        if len(idx) < per_class:
            raise ValueError(f"need {per_class} samples of class {label}, have {len(idx)}")
        picks.append(rng.choice(idx, per_class, replace=False))
    keep = np.sort(np.concatenate(picks))
    return x[keep], y[keep]


def ms_per_frame(net: GeNet, flows: np.ndarray, repeats: int = 20) -> float:
    """Median wall time [ms] of the numpy forward pass on one flow sample (100x100x2)."""
    net.probability(flows[0])
    times = []
    for k in range(repeats):
        t0 = time.perf_counter()
        net.probability(flows[k % len(flows)])
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


@dataclass(frozen=True, slots=True)
class RunResult:
    """One trained (architecture, seed): the best-validation-loss epoch and its scores on the
    balanced test split (unseen flights) at probability 0.5; ``infer_ms`` numpy, per frame."""

    arch: str
    convs: int
    units: int
    dense: int
    seed: int
    params: int
    train_samples: int
    epochs_run: int
    best_epoch: int
    best_val_loss: float
    val_acc: float
    test_accuracy: float
    test_precision: float
    test_recall: float
    infer_ms: float
    train_s: float

    def as_json(self) -> dict[str, float | int | str | None]:
        """Fields as a dict, NaN (no positive prediction: precision undefined) as None."""
        return {k: None if isinstance(v, float) and math.isnan(v) else v
                for k, v in asdict(self).items()}  # fmt: skip


def fit_and_score(
    arch: Arch,
    ds: Dataset,
    seed: int,
    epochs: int = 15,
    patience: int = 0,
    train_samples: int = 0,
    subset_seed: int = 0,
    mirror: bool = False,
    threads: int = 1,
) -> tuple[GeNet, RunResult]:
    """Train ``arch`` on the train split (``train_samples`` > 0: a class-balanced subset drawn
    with ``subset_seed``, the same for every architecture and training seed), pick the epoch
    by validation loss, score it on the test split."""
    train_xy = ds.part("train")
    if train_samples:
        train_xy = balanced_subset(train_xy, train_samples, np.random.default_rng(subset_seed))
    t0 = time.perf_counter()
    net, hist = train(arch, train_xy, ds.part("val"), seed, epochs=epochs, mirror=mirror,
                      threads=threads, patience=patience)  # fmt: skip
    train_s = time.perf_counter() - t0
    x_test, y_test = ds.part("test")
    s = scores(y_test, net.probability(x_test) > 0.5)
    best = int(np.argmin(hist.val_loss))
    return net, RunResult(
        arch=arch.name, convs=arch.convs, units=arch.units, dense=arch.dense, seed=seed,
        params=sum(v.size for v in net.params.values()), train_samples=len(train_xy[1]),
        epochs_run=len(hist.val_loss), best_epoch=best + 1, best_val_loss=hist.val_loss[best],
        val_acc=hist.val_acc[best], test_accuracy=s.accuracy, test_precision=s.precision,
        test_recall=s.recall, infer_ms=ms_per_frame(net, x_test), train_s=train_s,
    )  # fmt: skip


SPREAD_FIELDS = ("best_val_loss", "val_acc", "test_accuracy", "test_precision", "test_recall")


def mean_sd(results: list[RunResult], field: str) -> tuple[float, float]:
    """Mean and sample standard deviation (0 for one run) of ``field`` over ``results``."""
    v = [getattr(r, field) for r in results]
    return statistics.fmean(v), statistics.stdev(v) if len(v) > 1 else 0.0


def markdown_table(results: list[RunResult]) -> str:
    """The search table in markdown, ranked by best validation loss (the thesis's criterion
    next to the parameter count)."""
    head = ("| rank | architecture | params | epochs (best) | best val loss | val acc | "
            "test acc | test precision | test recall | ms/frame |")  # fmt: skip
    lines = [head, "|" + "---|" * 10]
    ranked = sorted(results, key=lambda r: r.best_val_loss)
    for i, r in enumerate(ranked, 1):
        lines.append(
            f"| {i} | {r.arch} | {r.params:,} | {r.epochs_run} ({r.best_epoch}) | "
            f"{r.best_val_loss:.3f} | {r.val_acc:.3f} | {r.test_accuracy:.3f} | "
            f"{r.test_precision:.3f} | {r.test_recall:.3f} | {r.infer_ms:.2f} |"
        )
    return "\n".join(lines) + "\n"
