"""Train a network of the thesis family with PyTorch (optional extra ``train``) and export it
to the numpy :class:`~gcs.ge_vision.model.GeNet` (thesis 5.3.2: BCE, Adam, batches of 20,
min-max normalised input). Not needed to fly; imported only by ``gcs ge-vision train``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.ge_vision.model import Arch, GeNet, normalise


@dataclass(frozen=True, slots=True)
class History:
    """Per-epoch training loss / accuracy and validation loss / accuracy."""

    train_loss: list[float]
    train_acc: list[float]
    val_loss: list[float]
    val_acc: list[float]


def _torch():
    try:
        import torch
    except ImportError as err:
        raise RuntimeError(
            "training needs PyTorch: pip install -e '.[train]' (torch==2.13.0, CPU)"
        ) from err
    return torch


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
) -> tuple[GeNet, History]:
    """Train ``arch`` on raw flow samples (with ``mirror`` also on their mirrored copies);
    returns the exported network of the epoch with the lowest validation loss and the
    history."""
    torch = _torch()
    torch.manual_seed(seed)
    torch.set_num_threads(1)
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
        with torch.no_grad():
            lv = net(xv)[:, 0]
            val_loss = float(loss_fn(lv, yv))
            val_acc = float(((lv > 0).float() == yv).float().mean())
        hist.train_loss.append(losses / len(xt))
        hist.train_acc.append(hits / len(xt))
        hist.val_loss.append(val_loss)
        hist.val_acc.append(val_acc)
        if best is None or val_loss < best[0]:
            best = (val_loss, export(arch, net))
            check_export(best[1], val_xy[0][:20], torch.sigmoid(lv[:20]).numpy())
    assert best is not None
    return best[1], hist


def check_export(net: GeNet, flows: np.ndarray, torch_p: np.ndarray) -> None:
    """RuntimeError unless the numpy network reproduces the torch probabilities."""
    err = float(np.max(np.abs(net.probability(flows) - torch_p)))
    if err > 1e-4:
        raise RuntimeError(f"exported network differs from torch by {err:.2e}")
