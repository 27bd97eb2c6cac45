"""What `bvs eval` shows: distinct column titles, figure titles, the class legend drawn on
the `*_classes.png` images, and the x̄ table printed at the end."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from matplotlib.figure import Figure

from bvs import eval as beval
from bvs import ground
from bvs.cli.main import main
from bvs.eval import plots
from bvs.eval.metrics import METRIC_KEYS
from bvs.eval.tables import COLUMNS, HEADER, overall_table
from bvs.testing.scenes import make_dataset


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("report") / "flowerbox")


def test_column_titles_are_distinct_and_in_the_thesis_order():
    assert len(set(HEADER)) == len(HEADER)
    assert HEADER[0] == "Name" and list(COLUMNS) == list(METRIC_KEYS)
    assert HEADER[1:7] == ("∫ROC", "∫PR", "F̂0.5", "F0.5", "F̂1", "F1")
    assert COLUMNS["acc_best"] != COLUMNS["acc_fixed"]
    assert "best" in COLUMNS["acc_best"] and "fixed" in COLUMNS["acc_fixed"]


def test_tables_name_both_accuracies(dataset, tmp_path):
    res = beval.evaluate(dataset, tmp_path / "out", stereo="gt", progress=False, plots=False)
    md = (tmp_path / "out" / "table.md").read_text()
    for line in (ln for ln in md.splitlines() if ln.startswith("| Name")):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[-2:] == ["Accuracy (best)", "Accuracy (fixed)"]
    table = overall_table(beval.json_safe(res))
    assert "Accuracy (best)" in table and "Accuracy (fixed)" in table
    mean = res["overall"]["mean"]
    row = next(ln for ln in table.splitlines() if ln.startswith("| x̄ (mean)"))
    cells = [c.strip() for c in row.strip("|").split("|")][1:]
    assert cells == [f"{mean[k]:.3f}" for k in METRIC_KEYS]


def test_figure_titles_name_dataset_and_disparity_source(dataset, tmp_path, monkeypatch):
    titles = {}
    real = Figure.savefig

    def record(fig, path, *args, **kwargs):
        titles[str(path).rsplit("/", 1)[-1]] = fig.get_suptitle()
        return real(fig, path, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", record)
    beval.evaluate(dataset, tmp_path / "out", stereo="precomputed", progress=False)
    assert set(titles) == {"roc_pr_grid.png", "best.png", "worst.png"}
    for name, title in titles.items():
        assert "flowerbox" in title, name
        assert "disparity precomputed (meta/disparities)" in title, name
    assert "ROC" in titles["roc_pr_grid.png"] and "PR" in titles["roc_pr_grid.png"]
    assert plots.figure_title({"dataset": "/x/ds", "stereo": "elas", "elas_preset": "thesis",
                               "frames": 3}) == "ds: disparity ELAS (thesis preset), 3 frames"
    assert "ground truth" in plots.figure_title({"dataset": "d", "stereo": "gt"})


def test_classes_images_carry_the_legend(dataset, tmp_path):
    beval.evaluate(dataset, tmp_path / "out", stereo="gt", progress=False)
    files = sorted((tmp_path / "out" / "examples").glob("*_classes.png"))
    assert files
    colours = {k: np.array(v, np.uint8) for k, v in ground.PREDICTION_COLOURS.items()}
    for f in files:
        img = cv2.imread(str(f))
        h, w = 192, 256                                   # the frames of make_dataset
        assert img.shape[0] > h and img.shape[1] == w     # legend band below the frame
        band = img[h:]
        cell = w // 4
        for i, key in enumerate(("TP", "FN", "FP", "TN")):
            swatch = band[:, i * cell:(i + 1) * cell].reshape(-1, 3)
            is_class = (swatch == colours[key]).all(axis=1)
            assert is_class.mean() > 0.6, (f.name, key)   # mostly the class colour
            assert not is_class.all(), (f.name, key)      # with its label written on it


def test_legend_keeps_the_class_image_and_labels_wide_images():
    rng = np.random.default_rng(1)
    pred, truth = rng.random((100, 1028)) > 0.5, rng.random((100, 1028)) > 0.5
    classes = ground.prediction_classes(pred, truth)
    img = plots.classes_with_legend(classes)
    assert np.array_equal(img[:100], classes)
    allowed = {tuple(v) for v in ground.PREDICTION_COLOURS.values()}
    assert {tuple(p) for p in img.reshape(-1, 3).tolist()} <= allowed
    small = plots.classes_with_legend(classes[:10, :40])
    assert small.shape[1] == 40 and small.shape[0] > 10


def test_cli_prints_the_mean_table_at_the_end(dataset, tmp_path, capsys):
    rc = main(["eval", str(dataset), "--stereo", "gt", "--quiet", "--no-plots", "--workers",
               "1", "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out.splitlines()
    assert rc == 0
    assert out[0].startswith("| Name") and "Accuracy (fixed)" in out[0]
    assert out[2].startswith("| x̄ (mean)") and out[3].startswith("| x̄ (std)")
    assert "6 frames in 2 videos" in out[-1] and "table.md" in out[-1]
