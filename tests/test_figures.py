"""The paper's figures as PNG: one file per figure, valid, large enough, not blank; compare pairs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from actuator_bench.compare import compare, write_compare
from actuator_bench.runner import run_scenario, write_run
from actuator_bench.scenario import load_scenario

pytest.importorskip("matplotlib")
from matplotlib.image import imread  # noqa: E402

from actuator_bench.sinks.figures import FIGURE_FILES, select_pair, write_figures  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _check_png(path, min_w=600, min_h=400):
    assert path.is_file(), path
    assert path.read_bytes()[:8] == PNG_MAGIC, path
    img = imread(path)
    h, w = img.shape[:2]
    assert w >= min_w and h >= min_h, (path.name, w, h)
    rgb = img[..., :3]
    assert float(rgb.std()) > 0.02, f"{path.name} looks blank"
    # ink: a fair share of pixels are not background white
    assert float(np.mean(rgb.mean(axis=-1) < 0.9)) > 0.01, f"{path.name} has almost no ink"
    return w, h


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fig_run")
    write_run(run_scenario(load_scenario("paper_simulation", ["sim.duration=2", "controller.kind=paper_smooth"])), d)
    return d


@pytest.fixture(scope="module")
def compare_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fig_cmp")
    sc = load_scenario("paper_simulation", ["sim.duration=2"])
    write_compare(compare(sc, ["pd", "paper_smooth", "coulomb_ff"]), d, sc.name)
    return d


def test_run_figures(run_dir):
    paths = write_figures(run_dir)
    assert [p.name for p in paths] == list(FIGURE_FILES)
    for p in paths:
        assert p.parent == run_dir / "figures"
        _check_png(p)


def test_compare_figures_side_by_side(compare_dir, run_dir):
    paths = write_figures(compare_dir)
    assert [p.name for p in paths] == list(FIGURE_FILES)
    single_w = _check_png(run_dir / "figures" / "fig07_tracking.png")[0]
    for p in paths:
        w, h = _check_png(p)
        if p.name != "fig11_deadzone_friction.png":
            assert w > 1.4 * single_w, f"{p.name}: the without/with pair should be side by side"


def test_select_pair_is_pd_and_best_other(compare_dir):
    variants = json.loads((compare_dir / "compare.json").read_text())["variants"]
    pair = select_pair(variants)
    assert pair[0] == "pd" and len(pair) == 2
    others = {n: m["rms_error"] for n, m in variants.items() if n != "pd"}
    assert pair[1] == min(others, key=others.get)


def test_all_columns_and_missing_traces(tmp_path, compare_dir):
    # a run without the observer traces still gets every figure
    d = tmp_path / "bare"
    res = run_scenario(load_scenario("paper_simulation", ["sim.duration=1"]))
    traces = {k: v for k, v in res.traces.items() if k not in ("friction_hat", "j_hat", "w_hat", "mu_hat", "w_true")}
    d.mkdir()
    np.savez(d / "traces.npz", **traces)
    for p in write_figures(d):
        _check_png(p)
    paths = write_figures(compare_dir, columns="all")
    assert len(paths) == len(FIGURE_FILES)


def test_not_a_run_dir(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_figures(tmp_path)
