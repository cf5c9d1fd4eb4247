"""The thesis's GE-detection network family (5.3.2) with a numpy forward pass.

``c`` conv layers (3x3, valid, ReLU) each followed by 2x2 max-pooling, ``d`` dense ReLU layers,
all of ``l`` units, and a 1-unit sigmoid output; input a min-max normalised 100x100x2 flow.
The chosen network is 2-conv-32-nodes-0-dense. Weights live in a .npz (trained with PyTorch by
:mod:`lab.ge_vision.train`, which is an optional extra); flying needs numpy only.
Layouts: conv weights (3, 3, C_in, C_out); the flatten before the dense layers is channel-major
(C, H, W), as PyTorch's; dense weights (n_in, n_out).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from scipy.special import expit

from gcs.ge_vision.flow_input import FRAME_PX

SHIPPED_MODEL = "ge_cnn_2conv32.npz"
"""The trained 2-conv-32-nodes-0-dense network shipped in gcs/ge_vision/data."""


@dataclass(frozen=True, slots=True)
class Arch:
    """convs in {1, 2, 3}, units in {32, 64, 128}, dense in {0, 1, 2} (thesis 5.3.2)."""

    convs: int = 2
    units: int = 32
    dense: int = 0

    def __post_init__(self) -> None:
        if self.convs not in (1, 2, 3) or self.units not in (32, 64, 128):
            raise ValueError(f"need convs in 1-3 and units in 32/64/128, got {self}")
        if self.dense not in (0, 1, 2):
            raise ValueError(f"need dense in 0-2, got {self.dense}")

    @property
    def name(self) -> str:
        return f"{self.convs}-conv-{self.units}-nodes-{self.dense}-dense"

    def feature_side(self) -> int:
        """Side of the last pooled feature map for a FRAME_PX input."""
        side = FRAME_PX
        for _ in range(self.convs):
            side = (side - 2) // 2
        return side


THESIS_FAMILY = tuple(Arch(c, u, d) for c in (1, 2, 3) for u in (32, 64, 128) for d in (0, 1, 2))
CHOSEN = Arch(2, 32, 0)


def normalise(flow: np.ndarray) -> np.ndarray:
    """Min-max normalise each sample (..., H, W, 2) to [0, 1]; a constant sample gives 0."""
    x = np.asarray(flow, dtype=np.float32)
    batch = x.reshape(-1, *x.shape[-3:])
    lo = batch.min(axis=(1, 2, 3), keepdims=True)
    span = batch.max(axis=(1, 2, 3), keepdims=True) - lo
    out = np.where(span > 0, (batch - lo) / np.where(span > 0, span, 1.0), 0.0)
    return out.reshape(x.shape).astype(np.float32)


def conv3x3_relu(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Valid 3x3 convolution (cross-correlation) + ReLU: (N, H, W, C) -> (N, H-2, W-2, O),
    as nine shifted matrix products."""
    n, h, wd, _c = x.shape
    y = np.empty((n, h - 2, wd - 2, w.shape[3]), dtype=np.float32)
    y[:] = b
    for i in range(3):
        for j in range(3):
            y += x[:, i : i + h - 2, j : j + wd - 2, :] @ w[i, j]
    return np.maximum(y, 0.0, out=y)


def maxpool2(x: np.ndarray) -> np.ndarray:
    """2x2 max-pooling, stride 2, floor: (N, H, W, C) -> (N, H // 2, W // 2, C)."""
    n, h, w, c = x.shape
    x = x[:, : h // 2 * 2, : w // 2 * 2]
    return x.reshape(n, h // 2, 2, w // 2, 2, c).max(axis=(2, 4))


class GeNet:
    """Numpy inference of one network of the family; ``params`` maps the .npz keys
    conv{i}_w/b, dense{i}_w/b, out_w/b to arrays."""

    def __init__(self, arch: Arch, params: dict[str, np.ndarray]) -> None:
        self.arch = arch
        self.params = {k: np.asarray(v, dtype=np.float32) for k, v in params.items()}
        expected = self.param_shapes(arch)
        for key, shape in expected.items():
            got = self.params.get(key)
            if got is None or got.shape != shape:
                raise ValueError(f"{arch.name}: {key} must have shape {shape}, got "
                                 f"{None if got is None else got.shape}")  # fmt: skip

    @staticmethod
    def param_shapes(arch: Arch) -> dict[str, tuple[int, ...]]:
        shapes: dict[str, tuple[int, ...]] = {}
        c_in = 2
        for i in range(arch.convs):
            shapes[f"conv{i}_w"], shapes[f"conv{i}_b"] = (3, 3, c_in, arch.units), (arch.units,)
            c_in = arch.units
        n_in = arch.units * arch.feature_side() ** 2
        for i in range(arch.dense):
            shapes[f"dense{i}_w"], shapes[f"dense{i}_b"] = (n_in, arch.units), (arch.units,)
            n_in = arch.units
        shapes["out_w"], shapes["out_b"] = (n_in, 1), (1,)
        return shapes

    def probability(self, flow: np.ndarray) -> np.ndarray:
        """P(GE) for raw flow samples (N, 100, 100, 2) or one (100, 100, 2) [-]."""
        x = np.asarray(flow, dtype=np.float32)
        single = x.ndim == 3
        x = normalise(x.reshape(-1, *x.shape[-3:]))
        if x.shape[1:] != (FRAME_PX, FRAME_PX, 2):
            raise ValueError(f"flow must be (N, {FRAME_PX}, {FRAME_PX}, 2), got {x.shape}")
        p = self.params
        for i in range(self.arch.convs):
            x = maxpool2(conv3x3_relu(x, p[f"conv{i}_w"], p[f"conv{i}_b"]))
        h = x.transpose(0, 3, 1, 2).reshape(len(x), -1)
        for i in range(self.arch.dense):
            h = np.maximum(h @ p[f"dense{i}_w"] + p[f"dense{i}_b"], 0.0)
        z = (h @ p["out_w"] + p["out_b"])[:, 0]
        prob = expit(z)  # the logistic sigmoid without overflow for large |z|
        return prob[0] if single else prob

    def save(self, path: str | Path) -> None:
        a = self.arch
        arrays: dict[str, Any] = {"arch": np.array([a.convs, a.units, a.dense]), **self.params}
        np.savez(path, **arrays)

    @classmethod
    def load(cls, path: str | Path | None = None) -> GeNet:
        """Load a .npz; None loads the shipped network."""
        if path is None:
            with resources.as_file(resources.files("gcs.ge_vision") / "data" / SHIPPED_MODEL) as f:
                return cls.load(f)
        with np.load(path) as f:
            convs, units, dense = (int(v) for v in f["arch"])
            return cls(Arch(convs, units, dense), {k: f[k] for k in f.files if k != "arch"})
