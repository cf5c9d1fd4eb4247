"""The architecture-search options of ``gcs ge-vision train``: subset, early stop, seeds, JSON."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from gcs.ge_vision.model import Arch, GeNet
from lab.ge_vision.dataset import SPLITS, Dataset
from lab.ge_vision.train import balanced_subset


def flow_dataset(per_split_class: int, seed: int) -> Dataset:
    """Flows of two kinds: GE = the whole image moving down (v > 0, pushed up) plus noise,
    normal = moving sideways plus noise; every split balanced."""
    rng = np.random.default_rng(seed)
    xs, ys, split = [], [], []
    for s in range(len(SPLITS)):
        for label in (0, 1):
            for _ in range(per_split_class):
                f = rng.normal(0.0, 0.3, size=(100, 100, 2)).astype(np.float32)
                f[..., 1 if label else 0] += rng.uniform(0.5, 1.5)
                xs.append(f)
                ys.append(label)
                split.append(s)
    n = len(ys)
    return Dataset(np.stack(xs), np.array(ys, np.int8), np.zeros(n, np.int16),
                   np.array(split, np.int8), np.zeros(n), ("synthetic",))  # fmt: skip


def test_balanced_subset_is_seeded_and_balanced():
    y = np.array([0] * 30 + [1] * 10)
    x = np.arange(40)
    xa, ya = balanced_subset((x, y), 12, np.random.default_rng(3))
    xb, _ = balanced_subset((x, y), 12, np.random.default_rng(3))
    assert len(ya) == 12 and ya.sum() == 6 and len(set(xa)) == 12
    np.testing.assert_array_equal(xa, xb)
    np.testing.assert_array_equal(ya, y[xa])
    with pytest.raises(ValueError, match="class 1"):
        balanced_subset((x, y), 24, np.random.default_rng(0))


def test_early_stop_ends_patience_epochs_after_the_best_and_same_seed_is_identical():
    pytest.importorskip("torch")
    from lab.ge_vision.train import train

    ds = flow_dataset(10, 0)
    args = (Arch(1, 32, 0), ds.part("train"), ds.part("val"), 0)
    net, hist = train(*args, epochs=8, patience=1, lr=3e-3)  # large step: val loss wobbles
    n = len(hist.val_loss)
    assert n < 8 and n - 1 - int(np.argmin(hist.val_loss)) == 1
    again, _ = train(*args, epochs=8, patience=1, lr=3e-3)
    for k, v in net.params.items():
        np.testing.assert_array_equal(v, again.params[k])


def test_train_cli_seeds_json_and_saved_nets(tmp_path):
    pytest.importorskip("torch")
    from lab.ge_vision.cli import ge_app

    data = tmp_path / "ds.npz"
    flow_dataset(10, 1).save(data)
    out, js, md = tmp_path / "net.npz", tmp_path / "runs.json", tmp_path / "table.md"
    args = ["train", "--data", str(data), "--out", str(out), "--arch", "1-32-0", "--seed", "0",
            "--seed", "1", "--epochs", "3", "--train-samples", "12", "--json", str(js),
            "--markdown", str(md)]  # fmt: skip
    res = CliRunner().invoke(ge_app, args)
    assert res.exit_code == 0, res.output
    runs = json.loads(js.read_text())["runs"]
    assert [r["seed"] for r in runs] == [0, 1]
    shapes = GeNet.param_shapes(Arch(1, 32, 0)).values()
    x, y = Dataset.load(data).part("test")
    for r in runs:
        assert r["train_samples"] == 12 and r["epochs_run"] == 3
        assert r["params"] == sum(int(np.prod(s)) for s in shapes)
        net = GeNet.load(tmp_path / f"net-seed{r['seed']}.npz")
        assert r["test_accuracy"] == pytest.approx(float(((net.probability(x) > 0.5) == y).mean()))
    assert md.read_text().count("1-conv-32-nodes-0-dense") == 2
    bad = CliRunner().invoke(ge_app, ["train", "--data", str(data), "--arch", "4-32-0"])
    assert bad.exit_code != 0 and "convs-units-dense" in bad.output
