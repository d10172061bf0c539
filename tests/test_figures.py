"""The paper's figures and the probe plots: what each panel draws (read back from the matplotlib
Figure objects and checked against the traces and closed forms), the PNGs, and one-line refusals
of missing or corrupt inputs through the CLI."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from actuator_bench.config.scenario import load_scenario
from actuator_bench.config.yamlio import yaml_load
from actuator_bench.errors import InputFileError, ScenarioError
from actuator_bench.outputs.files import write_compare, write_run
from actuator_bench.runs.compare import compare, compare_document
from actuator_bench.runs.runner import TRACE_COLUMNS, run_scenario

pytest.importorskip("matplotlib")
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.image import imread  # noqa: E402

from actuator_bench.outputs import figures as F  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SETTLE = 0.2     # [s] metrics.settle of the fixtures


def cli(*args):
    return subprocess.run([sys.executable, "-m", "actuator_bench", *args], capture_output=True, text=True, timeout=300)


def _check_png(path, min_w=600, min_h=400):
    assert path.is_file(), path
    assert path.read_bytes()[:8] == PNG_MAGIC, path
    img = imread(path)
    h, w = img.shape[:2]
    assert w >= min_w and h >= min_h, (path.name, w, h)
    rgb = img[..., :3]
    assert float(rgb.std()) > 0.02, f"{path.name} looks blank"
    assert float(np.mean(rgb.mean(axis=-1) < 0.9)) > 0.01, f"{path.name} has almost no ink"
    return w, h


def _run(tmp_path_factory, name, kind, duration, *extra):
    d = tmp_path_factory.mktemp(name)
    write_run(run_scenario(load_scenario("paper_simulation", [f"sim.duration={duration}", f"controller.kind={kind}",
                                                              f"metrics.settle={SETTLE}", *extra])), d)
    return d


@pytest.fixture(scope="module")
def smooth_dir(tmp_path_factory):
    return _run(tmp_path_factory, "fig_smooth", "paper_smooth", 1.0)


@pytest.fixture(scope="module")
def pd_dir(tmp_path_factory):
    # pd sticks for ~0.7 s on this scenario; a 0.5 Hz reference makes it slide both ways within 2 s
    return _run(tmp_path_factory, "fig_pd", "pd", 2.0, "reference.frequency=0.5")


@pytest.fixture(scope="module")
def compare_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fig_cmp")
    sc = load_scenario("paper_simulation", ["sim.duration=1.0"])
    res = compare(sc, ["pd", "paper_smooth", "coulomb_ff"])
    write_compare(d, compare_document(res, sc.name), runs=res)
    return d


@pytest.fixture(scope="module")
def figs():
    """The Figure objects of a directory, built once per module (tests only read them; Figures made
    without pyplot need no closing)."""
    cache = {}

    def make(d):
        if d not in cache:
            cache[d] = F.make_figures(d)
        return cache[d]
    return make


def _traces(d):
    with np.load(d / "traces.npz") as z:
        return {k: z[k] for k in z.files}


def _scenario(d):
    return yaml_load((d / "scenario.yaml").read_text())


def _line(ax, gid):
    found = [ln for ln in ax.get_lines() if ln.get_gid() == gid]
    assert len(found) <= 1, gid
    return found[0] if found else None


def _legend_texts(ax):
    leg = ax.get_legend()
    return [] if leg is None else [t.get_text() for t in leg.get_texts()]


# --------------------------------------------------------------------------------------------------
# files


@pytest.mark.slow
def test_run_and_compare_write_every_figure_as_png(smooth_dir, compare_dir):
    paths = F.write_figures(smooth_dir)
    assert [p.name for p in paths] == list(F.FIGURE_FILES)
    single_w = {}
    for p in paths:
        assert p.parent == smooth_dir / "figures"
        single_w[p.name] = _check_png(p)[0]
    for p in F.write_figures(compare_dir):
        w, _ = _check_png(p)
        if p.name != "fig11_deadzone_friction.png":
            assert w > 1.4 * single_w[p.name], f"{p.name}: the without/with pair should be side by side"
    assert not list((smooth_dir / "figures").glob(".*.tmp")), "temporary files left behind"


@pytest.mark.slow
def test_select_pair_is_pd_and_best_paper_variant(compare_dir):
    variants = json.loads((compare_dir / "compare.json").read_text())["variants"]
    pair = F.select_pair(variants)
    paper = {n: m["rms_error"] for n, m in variants.items() if n.startswith("paper")}
    assert pair == ["pd", min(paper, key=paper.get)]
    assert [r.name for r in F.load_runs(compare_dir)] == pair
    assert [r.name for r in F.load_runs(compare_dir, columns="all")] == list(variants)


def test_required_columns_are_what_a_run_writes():
    assert set(F.REQUIRED_COLUMNS) <= set(TRACE_COLUMNS)


# --------------------------------------------------------------------------------------------------
# what each figure draws


def test_fig14_friction_against_the_reducer_velocity_with_the_eq2_curve(pd_dir, figs):
    tr, sc = _traces(pd_dir), _scenario(pd_dir)
    ax = figs(pd_dir)["fig14_friction_velocity.png"].axes[0]
    pts = _line(ax, "friction_true")
    np.testing.assert_array_equal(pts.get_xdata(), tr["omega_reducer"])
    np.testing.assert_array_equal(pts.get_ydata(), tr["friction_true"])
    assert "reducer" in ax.get_xlabel() and "[rad/s]" in ax.get_xlabel() and "[N·m]" in ax.get_ylabel()
    # the model curve is eq (2) with the plant's values, written out here in closed form
    f = sc["plant"]["friction"]
    a0, a1, a2, beta = f["coulomb"], f["stiction"], f["viscous"], f["stribeck"]

    def eq2(w):
        return np.sign(w) * (a0 + a1 * np.exp(-beta * np.abs(w)) + a2 * np.abs(w))

    curves = [ln for ln in ax.get_lines() if (ln.get_gid() or "").startswith("model")]
    assert len(curves) == 2
    xs = np.concatenate([c.get_xdata() for c in curves])
    for c in curves:
        np.testing.assert_allclose(c.get_ydata(), eq2(np.asarray(c.get_xdata())), rtol=1e-12)
    assert xs.min() <= tr["omega_reducer"].min() < 0 < tr["omega_reducer"].max() <= xs.max()
    assert any("eq (2) model" in t and "plant" in t for t in _legend_texts(ax))
    # where the shaft slides, the applied friction lies on eq (2) of the velocity on the x axis;
    # against the load velocity (the other side of the play) it would not
    w_r, w_l, fr = tr["omega_reducer"], tr["omega_load"], tr["friction_true"]
    sliding = np.abs(w_r) > 1e-3
    assert sliding.sum() > 300 and (w_r[sliding] < 0).any() and (w_r[sliding] > 0).any()
    on_curve = np.abs(fr - eq2(w_r))[sliding] <= 1e-9 * (a0 + a1)
    assert on_curve.mean() > 0.99
    assert (np.abs(fr - eq2(w_l))[sliding] <= 1e-9 * (a0 + a1)).mean() < 0.5


def test_a_variant_without_estimates_gets_no_estimate_lines_but_says_so(tmp_path, pd_dir, figs):
    tr = _traces(pd_dir)
    # pd records no estimate; older run directories recorded them as zeros for every variant
    assert not set(tr) & set(F.ESTIMATE_COLUMNS)
    zeros = tmp_path / "zeros"
    shutil.copytree(pd_dir, zeros)
    np.savez(zeros / "traces.npz", **tr, **{k: np.zeros_like(tr["time"]) for k in F.ESTIMATE_COLUMNS})
    for d in (pd_dir, zeros):
        fs = figs(d)
        for name, fig in fs.items():
            for ax in fig.axes:
                gids = {ln.get_gid() for ln in ax.get_lines()}
                assert not gids & {"friction_hat", "mu_hat", "j_hat", "w_hat", "c_hat"}, (d.name, name, gids)
        a11 = fs["fig11_deadzone_friction.png"].axes
        assert any(F.NO_ESTIMATE in t and "hat" in t for t in _legend_texts(a11[1]))    # F-hat
        assert any(t.startswith("ĵ") and F.NO_ESTIMATE in t for t in _legend_texts(a11[0]))
        assert any(F.NO_ESTIMATE in t for t in _legend_texts(fs["fig14_friction_velocity.png"].axes[0]))
        top, bottom = fs["fig10_transmitted_torque.png"].axes
        assert any(t.startswith("ŵ") and F.NO_ESTIMATE in t for t in _legend_texts(top))
        assert any(F.NO_ESTIMATE in t for t in _legend_texts(bottom))
        assert _line(a11[1], "friction_true") is not None and _line(top, "w_true") is not None


def test_fig11_draws_the_estimates_a_variant_has(smooth_dir, figs):
    tr = _traces(smooth_dir)
    left, right = figs(smooth_dir)["fig11_deadzone_friction.png"].axes
    np.testing.assert_array_equal(_line(left, "j_hat").get_ydata(), tr["j_hat"])
    np.testing.assert_array_equal(_line(right, "friction_hat").get_ydata(), tr["friction_hat"])
    j0 = _scenario(smooth_dir)["plant"]["backlash"]["half_width"]
    assert sorted(_line(left, g).get_ydata()[0] for g in ("j0", "-j0")) == [-j0, j0]
    assert not any(F.NO_ESTIMATE in t for ax in (left, right) for t in _legend_texts(ax))


def test_fig10_w_hat_against_w_true_and_C_against_K_dtheta_plus_w_hat(smooth_dir, figs):
    tr, sc = _traces(smooth_dir), _scenario(smooth_dir)
    top, bottom = figs(smooth_dir)["fig10_transmitted_torque.png"].axes
    w_hat, w_true = _line(top, "w_hat"), _line(top, "w_true")
    np.testing.assert_array_equal(w_hat.get_xdata(), tr["time"])
    np.testing.assert_array_equal(w_hat.get_ydata(), tr["w_hat"])
    # w_true is the nonlinear part of eq (3), C - K*dtheta with the plant's K
    k_plant = sc["plant"]["backlash"]["stiffness"]
    np.testing.assert_allclose(w_true.get_ydata(), tr["torque_transmitted"] - k_plant * tr["delta_theta"], atol=1e-9)
    np.testing.assert_array_equal(_line(bottom, "torque_transmitted").get_ydata(), tr["torque_transmitted"])
    # C-hat from what the controller assumed (the nominal K) and what it measured (the encoders)
    k_nom = sc["nominal"]["backlash"]["stiffness"]
    dth_meas = tr["theta_load_meas"] - tr["theta_motor_meas"] / sc["plant"]["gear_ratio"]
    c_hat = _line(bottom, "c_hat")
    np.testing.assert_allclose(c_hat.get_ydata(), k_nom * dth_meas + tr["w_hat"], rtol=1e-12, atol=1e-9)
    assert "nominal.backlash.stiffness" in c_hat.get_label()


@pytest.mark.parametrize("where, key", [("nominal", "nominal.backlash.stiffness"),
                                        pytest.param("observer", "controller.observer.stiffness", marks=pytest.mark.slow),
                                        pytest.param("plant", "plant.backlash.stiffness", marks=pytest.mark.slow)])
def test_fig10_nominal_stiffness_prefers_the_nominal_section(smooth_dir, where, key):
    tr, sc = _traces(smooth_dir), _scenario(smooth_dir)
    sc = json.loads(json.dumps(sc))
    k = {"nominal": 2.0e4, "observer": 1.5e4, "plant": sc["plant"]["backlash"]["stiffness"]}[where]
    if where == "nominal":      # preferred even beside the key older run directories have
        sc["nominal"]["backlash"]["stiffness"] = k
        sc["controller"].setdefault("observer", {})["stiffness"] = 3.0e4
    elif where == "observer":   # an older run directory: the belief lived under controller.observer
        del sc["nominal"]
        sc["controller"].setdefault("observer", {})["stiffness"] = k
    else:                       # neither recorded
        del sc["nominal"]
        sc["controller"].get("observer", {}).pop("stiffness", None)
    run = F.RunData("paper_smooth", tr, {}, sc)
    top, bottom = F.build_figures([run])["fig10_transmitted_torque.png"].axes
    c_hat = _line(bottom, "c_hat")
    dth = tr["theta_load_meas"] - tr["theta_motor_meas"] / sc["plant"]["gear_ratio"]
    np.testing.assert_allclose(c_hat.get_ydata(), k * dth + tr["w_hat"], rtol=1e-12, atol=1e-9)
    assert key in c_hat.get_label()
    assert ("plant's" in c_hat.get_label()) == (where == "plant")
    assert any("≠ plant K" in t for t in _legend_texts(top)) == (where != "plant")


def test_fig7_error_panel_and_the_settle_window(smooth_dir, figs):
    tr = _traces(smooth_dir)
    top, bottom = figs(smooth_dir)["fig07_tracking.png"].axes
    np.testing.assert_allclose(_line(bottom, "error").get_ydata(), tr["theta_load"] - tr["theta_ref"], atol=1e-12)
    assert "error" in bottom.get_ylabel() and "[rad]" in bottom.get_ylabel()
    for ax in (top, bottom):
        spans = [p for p in ax.patches if p.get_gid() == "settle"]
        assert len(spans) == 1
        x0, x1 = spans[0].get_x(), spans[0].get_x() + spans[0].get_width()
        assert x0 == pytest.approx(tr["time"][0]) and x1 == pytest.approx(SETTLE)
        assert any(F.NOT_SCORED in t and f"{SETTLE:g} s" in t for t in _legend_texts(ax))
    # settle = 0: everything is scored, nothing shaded
    run = F.RunData("x", tr, {}, {"metrics": {"settle": 0.0}})
    assert not [p for ax in F.build_figures([run])["fig07_tracking.png"].axes for p in ax.patches if p.get_gid() == "settle"]


def test_fig8_shows_the_play_between_the_j0_lines(smooth_dir, figs):
    tr, sc = _traces(smooth_dir), _scenario(smooth_dir)
    top, bottom = figs(smooth_dir)["fig08_reducer_io.png"].axes
    np.testing.assert_array_equal(_line(top, "theta_reducer").get_ydata(), tr["theta_reducer"])
    np.testing.assert_array_equal(_line(top, "theta_load").get_ydata(), tr["theta_load"])
    np.testing.assert_allclose(_line(bottom, "delta_theta").get_ydata(), tr["theta_load"] - tr["theta_reducer"], atol=1e-12)
    j0 = sc["plant"]["backlash"]["half_width"]
    assert _line(bottom, "j0").get_ydata()[0] == j0 and _line(bottom, "-j0").get_ydata()[0] == -j0
    # the play is visible: delta_theta reaches the edges of the lines drawn
    assert np.abs(tr["delta_theta"]).max() > 0.9 * j0


def _covered(fig):
    """(axes title, legend) pairs whose legend box contains a data point, measured as saved."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    r = canvas.get_renderer()
    bad = []
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None:
            continue
        box = leg.get_window_extent(r)
        for ln in ax.get_lines():
            if not ln.get_gid() or len(ln.get_xdata()) < 2:
                continue
            xy = np.column_stack([ln.get_xdata(), ln.get_ydata()]).astype(float)
            if len(xy) <= 10:     # a horizontal j0 line: sample its length
                xy = np.column_stack([np.interp(np.linspace(0, 1, 500), [0, 1], xy[[0, -1], 0]),
                                      np.interp(np.linspace(0, 1, 500), [0, 1], xy[[0, -1], 1])])
            p = ln.get_transform().transform(xy)
            if ((p[:, 0] > box.x0) & (p[:, 0] < box.x1) & (p[:, 1] > box.y0) & (p[:, 1] < box.y1)).any():
                bad.append((ax.get_title(), ln.get_gid()))
    return bad


@pytest.mark.slow
def test_legends_do_not_cover_data(compare_dir, pd_dir, figs):
    for d in (compare_dir, pd_dir):
        for name, fig in figs(d).items():
            assert not _covered(fig), (d.name, name, _covered(fig))


@pytest.mark.slow
def test_axis_labels_carry_units(compare_dir, figs):
    for name, fig in figs(compare_dir).items():
        for ax in fig.axes:
            assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel(), (name, ax.get_ylabel())
            if ax.get_xlabel():
                assert "[" in ax.get_xlabel(), (name, ax.get_xlabel())


# --------------------------------------------------------------------------------------------------
# probe plots


@pytest.fixture(scope="module")
def probe_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("probe")
    for what in ("friction", "backlash"):
        r = cli("probe", what, "paper_simulation", "--out", str(d))
        assert r.returncode == 0, r.stderr
        assert str(d / f"{what}.png") in r.stdout
    return d


def _csv(path):
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.mark.slow
def test_probe_writes_friction_and_backlash_png(probe_dir):
    for what in ("friction", "backlash"):
        _check_png(probe_dir / f"{what}.png")


@pytest.mark.slow
def test_friction_probe_plot_measured_against_eq2(probe_dir):
    data = _csv(probe_dir / "friction.csv")
    f = _scenario(probe_dir)["plant"]["friction"]
    fig = F.make_probe_figure(probe_dir / "friction.csv")
    ax, res = fig.axes
    np.testing.assert_array_equal(_line(ax, "measured").get_xdata(), data["omega"])
    np.testing.assert_array_equal(_line(ax, "measured").get_ydata(), data["torque_measured"])
    for c in (ln for ln in ax.get_lines() if (ln.get_gid() or "").startswith("model")):
        w = np.asarray(c.get_xdata())
        ref = np.sign(w) * (f["coulomb"] + f["stiction"] * np.exp(-f["stribeck"] * np.abs(w)) + f["viscous"] * np.abs(w))
        np.testing.assert_allclose(c.get_ydata(), ref, rtol=1e-12)
    order = np.argsort(data["omega"])
    np.testing.assert_allclose(_line(res, "residual").get_ydata(), (data["torque_measured"] - data["torque_model"])[order])
    assert ax.get_xscale() == "symlog" and "[rad/s]" in res.get_xlabel() and "[N·m]" in ax.get_ylabel()
    assert not _covered(fig)


@pytest.mark.slow
def test_backlash_probe_plot_measured_against_the_dead_zone(probe_dir):
    data = _csv(probe_dir / "backlash.csv")
    bl = _scenario(probe_dir)["plant"]["backlash"]
    fig = F.make_probe_figure(probe_dir / "backlash.csv")
    ax, res = fig.axes
    np.testing.assert_array_equal(_line(ax, "measured").get_xdata(), data["delta_theta"])
    c = _line(ax, "model0")
    d = np.asarray(c.get_xdata())
    j0, k = bl["half_width"], bl["stiffness"]
    np.testing.assert_allclose(c.get_ydata(), np.where(np.abs(d) > j0, k * (d - j0 * np.sign(d)), 0.0), atol=1e-9)
    assert j0 in d and -j0 in d, "the model curve has its corners at +-j0"
    assert not _covered(fig)


def test_every_probe_of_the_cli_has_a_plot():
    from actuator_bench.cli.parser import build_parser

    sub = next(a for a in build_parser()._actions if getattr(a, "choices", None) and "probe" in a.choices)
    what = next(a for a in sub.choices["probe"]._actions if a.dest == "what")
    assert set(what.choices) <= set(F.PROBE_PLOTS)


def test_a_new_probe_plot_is_one_table_entry(tmp_path, monkeypatch):
    # e.g. a motor probe's CSV: omega,torque_measured,torque_model, no scenario.yaml beside it
    w = np.linspace(-100.0, 100.0, 11)
    with (tmp_path / "motor.csv").open("w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["omega", "torque_measured", "torque_model"])
        for x in w:
            wr.writerow([x, 0.6 - 0.001 * x + 1e-4, 0.6 - 0.001 * x])
    monkeypatch.setitem(F.PROBE_PLOTS, "motor", F.ProbePlot(
        "motor torque against speed", "omega", "motor speed [rad/s]", "torque_measured", "motor torque [N·m]",
        "torque_model", "torque-speed line"))
    path = F.write_probe_plot(tmp_path / "motor.csv")
    assert path == tmp_path / "motor.png"
    _check_png(path, min_w=500, min_h=350)
    ax, res = F.make_probe_figure(tmp_path / "motor.csv").axes
    np.testing.assert_allclose(_line(ax, "model0").get_ydata(), 0.6 - 0.001 * w)
    np.testing.assert_allclose(_line(res, "residual").get_ydata(), 1e-4, rtol=1e-6)


@pytest.mark.parametrize("content, problem", [("omega,torque\n1,2\n", "no columns torque_measured, torque_model"),
                                              ("", "is empty"), ("omega,torque_measured,torque_model\n1,x,2\n", "not 3 numbers")])
def test_a_bad_probe_csv_is_refused_naming_the_file(tmp_path, content, problem):
    (tmp_path / "friction.csv").write_text(content)
    with pytest.raises(InputFileError, match=problem) as exc:
        F.make_probe_figure(tmp_path / "friction.csv")
    assert str(tmp_path / "friction.csv") in str(exc.value) and isinstance(exc.value, ScenarioError)


# --------------------------------------------------------------------------------------------------
# missing and corrupt inputs: one line, exit 2, no traceback


def _corrupt(kind, src_run, src_cmp, d):
    if kind.startswith("compare"):
        shutil.copytree(src_cmp, d)
    elif kind not in ("missing", "neither"):
        shutil.copytree(src_run, d)
    if kind == "missing":
        return d / "nope", str(d / "nope")
    if kind == "neither":
        d.mkdir()
        return d, str(d)
    npz = d / "traces.npz"
    if kind == "truncated":
        b = npz.read_bytes()
        npz.write_bytes(b[: len(b) // 2])
    elif kind == "crc":
        b = bytearray(npz.read_bytes())
        b[600:700] = bytes(x ^ 0xFF for x in b[600:700])
        npz.write_bytes(bytes(b))
    elif kind == "columns":
        with np.load(npz) as z:
            tr = {k: z[k] for k in z.files if k not in ("omega_reducer", "error")}
        np.savez(npz, **tr)
    elif kind == "text":
        npz.write_text("not an archive\n")
    elif kind == "lengths":
        with np.load(npz) as z:
            tr = {k: z[k] for k in z.files}
        tr["error"] = tr["error"][:-3]
        np.savez(npz, **tr)
    elif kind == "scenario":
        (d / "scenario.yaml").write_text("plant: [1,\n")
        return d, str(d / "scenario.yaml")
    elif kind == "compare_truncated":
        p = d / "compare.json"
        p.write_text(p.read_text()[:40])
        return d, str(p)
    elif kind == "compare_binary":
        (d / "compare.json").write_bytes(b"\xff\xfe\x00\x81garbage")
        return d, str(d / "compare.json")
    elif kind == "compare_variant":     # a variant's own traces are truncated
        p = d / "pd" / "traces.npz"
        p.write_bytes(p.read_bytes()[:100])
        return d, str(p)
    return d, str(npz)


@pytest.mark.parametrize("kind", ["missing", "neither", "truncated", "crc", "columns", "text", "lengths", "scenario",
                                  "compare_truncated", "compare_binary", "compare_variant"])
def test_figures_refuses_missing_or_corrupt_input_in_one_line(tmp_path, pd_dir, compare_dir, kind, cli_in_process):
    d, named = _corrupt(kind, pd_dir, compare_dir, tmp_path / kind)
    r = cli_in_process("figures", str(d))
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert named in lines[0], (named, lines[0])
    assert r.stdout == ""
