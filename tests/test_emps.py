"""The EMPS rig on the bench: reference tables, the emps kind, the emps scenario, pulses, asymmetric friction, replay."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from actuator_bench.config.scenario import load_scenario
from actuator_bench.control.reference import TableReference, load_table, reference_arrays
from actuator_bench.errors import ScenarioError
from actuator_bench.runs.runner import run_scenario

ROOT = Path(__file__).resolve().parents[1]
EMPS_MAT = ROOT / "data" / "emps" / "DATA_EMPS.mat"


def _write_table(path: Path, t, q, header: str = "time,position") -> Path:
    rows = "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(t, q))
    path.write_text(f"# a reference table\n{header}\n{rows}\n")
    return path


def _table_scenario(tmp_path: Path, t, q, duration: float) -> Path:
    _write_table(tmp_path / "ref.csv", t, q)
    (tmp_path / "sc.yaml").write_text(
        "name: table_test\n"
        f"sim: {{duration: {duration}}}\n"
        "reference: {kind: table, file: ref.csv}   # relative to this file\n")
    return tmp_path / "sc.yaml"


# ---- reference.kind: table


def test_table_reference_in_run_is_numpy_interp_at_every_control_step(tmp_path, monkeypatch):
    rng = np.random.default_rng(3)
    t = np.concatenate([[0.013], np.cumsum(rng.uniform(0.0007, 0.031, 40)) + 0.013])   # uneven, off the control grid
    q = np.cumsum(rng.normal(0.0, 0.02, t.size))
    sc_path = _table_scenario(tmp_path, t, q, duration=1.2)
    other = tmp_path / "elsewhere"
    other.mkdir()
    monkeypatch.chdir(other)        # the file is found relative to the scenario, not the working directory
    sc = load_scenario(sc_path)
    res = run_scenario(sc)
    time = res.traces["time"]
    assert time.size == 1200 and time[-1] > t[-1]     # past the last sample: held
    expected = np.interp(time, t, q)                   # the independent expectation (and it holds at both ends)
    assert np.max(np.abs(res.traces["theta_ref"] - expected)) <= 1e-9
    assert res.traces["theta_ref"][0] == q[0] and res.traces["theta_ref"][-1] == q[-1]
    # omega_ref: the segment's slope (finite difference of the table), 0 outside
    i = 500
    seg = np.searchsorted(t, time[i], side="right") - 1
    assert res.traces["omega_ref"][i] == pytest.approx((q[seg + 1] - q[seg]) / (t[seg + 1] - t[seg]), rel=1e-12)
    assert res.traces["omega_ref"][-1] == 0.0 and np.all(res.traces["alpha_ref"] == 0.0)


def test_table_reference_written_scenario_loads_again(tmp_path):
    sc = load_scenario(_table_scenario(tmp_path, [0.0, 1.0], [0.0, 0.5], 0.5))
    assert Path(sc.reference.file).is_absolute() and Path(sc.reference.file).name == "ref.csv"
    again = tmp_path / "again.yaml"
    again.write_text(sc.to_yaml())
    assert load_scenario(again).reference == sc.reference


@pytest.mark.parametrize("content, needle", [
    (None, "no such file"),
    ("time,angle\n0,0\n1,1\n", "header 'time,position'"),
    ("time,position\n0,0\n", "at least 2 rows"),
    ("time,position\n0,0\n1,nan\n", "NaN"),
    ("time,position\n0,0\n1,1\n1,2\n", "strictly increasing"),
    ("time,position\n0,0\n2,1\n1,2\n", "strictly increasing"),
    ("time,position\n0,0\n1,x\n", "two numbers"),
])
def test_table_reference_refusals_are_one_line_naming_the_key(tmp_path, content, needle):
    path = tmp_path / "bad.csv"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ScenarioError) as err:
        load_scenario("paper_simulation", ["reference.kind=table", f"reference.file={path}"])
    msg = str(err.value)
    assert "reference.file" in msg and needle in msg and "\n" not in msg


def test_table_reference_without_a_file_is_refused():
    with pytest.raises(ScenarioError, match="reference.file"):
        load_scenario("paper_simulation", ["reference.kind=table"])


def test_table_arrays_hold_outside_and_interpolate_inside(tmp_path):
    path = _write_table(tmp_path / "r.csv", [1.0, 2.0, 4.0], [1.0, 3.0, -1.0])
    th, om, al = reference_arrays(TableReference(file=str(path)), np.array([0.0, 1.0, 1.5, 3.0, 4.0, 9.0]))
    assert th.tolist() == [1.0, 1.0, 2.0, 1.0, -1.0, -1.0]
    assert om.tolist() == [0.0, 2.0, 2.0, -2.0, 0.0, 0.0]
    assert load_table(str(path))[0].flags.writeable is False
