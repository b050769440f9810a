"""`fhsim.run`, `fhsim.check` and the exceptions, against the `fhsim` CLI on the same files."""

import csv
import json
import math
import re
import threading

import numpy as np
import pytest

import fhsim
from conftest import FIXTURES, cli_run

RUN_FIXTURES = [
    "quickstart.xml",
    "marine/moored_buoy.xml",
    "marine/net_cage.xml",
    "sea/line_in_jonswap.xml",
    "rk/arenstorf_erk.xml",
    "bdf/robertson.xml",
]


@pytest.mark.parametrize("name", RUN_FIXTURES)
def test_run_gives_the_cli_final_state_bit_for_bit(fhsim_bin, tmp_path, name):
    model = FIXTURES / name
    stats, code = cli_run(fhsim_bin, model, tmp_path)
    assert code == 0, stats
    result = fhsim.run(model)
    # JSON numbers are written shortest round-trip, so equal floats are equal bits.
    assert result.final_state.tolist() == stats["final_state"]
    assert result.state_names == stats["state_names"]
    assert result.t_final == stats["t_final"]
    for key in ["steps", "rhs_evals", "jac_evals", "newton_iters", "err_test_fails"]:
        assert result.stats[key] == stats[key], key
    assert result.stats["status"] == "ok"
    assert result.values.shape == (len(result.times), len(result.names))
    assert result.names == result.state_names + result.output_names
    # The observed outputs at the end are those the CLI reports.
    for column, value in stats["final_outputs"].items():
        assert result.column(column)[-1] == value, column


def test_run_rows_are_the_cli_csv_rows(fhsim_bin, tmp_path):
    model = FIXTURES / "marine/moored_buoy.xml"
    cli_run(fhsim_bin, model, tmp_path)
    with open(tmp_path / "moored_buoy.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
    result = fhsim.run(model)
    np.testing.assert_array_equal(result.times, body[:, 0])
    for k, name in enumerate(header[1:], start=1):
        np.testing.assert_array_equal(result.column(name), body[:, k], err_msg=name)


def test_model_as_text_equals_model_as_path():
    path = FIXTURES / "quickstart.xml"
    a, b = fhsim.run(path), fhsim.run(path.read_text())
    np.testing.assert_array_equal(a.values, b.values)
    assert fhsim.run(str(path)).final_state.tolist() == a.final_state.tolist()


def test_overrides_equal_the_value_written_into_the_file():
    path = FIXTURES / "marine/moored_buoy.xml"
    text = path.read_text()
    assert text.count(' Mass="') == 1, "the fixture gives one Mass"
    edited = re.sub(r' Mass="[^"]*"', ' Mass="55000"', text)
    by_override = fhsim.run(text, {"Buoy.Mass": 55000})
    by_file = fhsim.run(edited)
    assert by_override.final_state.tolist() == by_file.final_state.tolist()
    assert by_override.final_state.tolist() != fhsim.run(text).final_state.tolist()
    # An integrator setting by its `fhsim compare` key.
    tight = fhsim.run(text, {"rtol": 1e-8})
    assert tight.stats["steps"] > by_file.stats["steps"] / 2 and tight.info["method"] == "BDF"


def test_check_gives_the_cli_summary(fhsim_bin):
    import subprocess

    model = FIXTURES / "marine/net_cage.xml"
    cli = json.loads(subprocess.run([str(fhsim_bin), "check", str(model), "--json"], capture_output=True, check=True).stdout)
    assert fhsim.check(model) == cli


def test_input_error_carries_line_and_column():
    text = (FIXTURES / "quickstart.xml").read_text()
    bad = text.replace('Mass="', 'Mass="heavy', 1)
    line = next(k for k, l in enumerate(bad.splitlines(), start=1) if 'Mass="heavy' in l)
    with pytest.raises(fhsim.InputError) as caught:
        fhsim.run(bad)
    errors = caught.value.errors
    assert errors and errors[0][0] == line, errors
    col = bad.splitlines()[line - 1].index("Mass=") + 1
    assert errors[0][1] >= col and "Mass" in errors[0][2], errors
    assert caught.value.file is None
    assert f"<xml>:{line}:" in str(caught.value)


def test_input_error_of_a_file_names_the_file(tmp_path):
    path = tmp_path / "bad.xml"
    path.write_text((FIXTURES / "quickstart.xml").read_text().replace('TEnd="', 'TEnd="x', 1))
    with pytest.raises(fhsim.InputError) as caught:
        fhsim.run(path)
    assert caught.value.file == str(path)
    assert caught.value.errors[0][0] > 1
    assert str(path) in str(caught.value)


def test_a_bad_override_is_an_input_error():
    with pytest.raises(fhsim.InputError) as caught:
        fhsim.run(FIXTURES / "quickstart.xml", {"Nobody.Mass": 1})
    assert caught.value.file == "overrides"
    assert "no object 'Nobody'" in caught.value.errors[0][2]


SINGULAR = """<Contents>
  <OBJECTS>
    <Lib LibName="base" SimObject="Equations" Name="E">
      <State Name="y" Initial="1" Rate="-y"/>
      <State Name="x" Initial="0" Rate="-sqrt(x)"/>
    </Lib>
  </OBJECTS>
  <SIMULATION>
    <Timing TStart="0" TEnd="1"/>
    <Integrator Method="BDF"><Jacobian Type="dense"/><LinearSolver Type="DENSE"/></Integrator>
  </SIMULATION>
  <OBSERVERS>
    <Observer Type="Csv" File="out.csv" TOutput="0:0.5:1" States="all"/>
  </OBSERVERS>
</Contents>"""


def test_solver_error_carries_time_statistics_and_partial_results(fhsim_bin, tmp_path):
    model = tmp_path / "singular.xml"
    model.write_text(SINGULAR)
    stats, code = cli_run(fhsim_bin, model, tmp_path)
    assert code != 0 and stats["status"] == "failed"
    with pytest.raises(fhsim.SolverError) as caught:
        fhsim.run(model)
    e = caught.value
    assert e.t == stats["t_final"]
    assert e.stats["status"] == "failed" and e.stats["steps"] == stats["steps"]
    assert "non-finite" in e.reason and "hint:" in str(e)
    # The rows written up to the failure, as the CLI's CSV holds them.
    assert e.partial.times.tolist() == [0.0]
    assert e.partial.values.tolist() == [[1.0, 0.0]]


def test_the_gil_is_released_while_integrating():
    model = (FIXTURES / "marine/moored_buoy.xml").read_text()
    done = threading.Event()
    result = {}

    def work():
        result["run"] = fhsim.run(model)
        done.set()

    counter = 0
    worker = threading.Thread(target=work)
    worker.start()
    # While the run holds no GIL, this thread keeps running Python.
    while not done.is_set():
        counter += 1
    worker.join()
    assert result["run"].stats["status"] == "ok"
    assert counter > 10_000, f"the main thread ran {counter} iterations during the run"


def test_version_and_exports():
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", fhsim.__version__)
    assert issubclass(fhsim.InputError, ValueError)
    assert math.isfinite(fhsim.run(FIXTURES / "quickstart.xml").t_final)


def test_geometry_is_the_cli_geometry_and_indexes_run_values(fhsim_bin):
    import subprocess

    model = FIXTURES / "marine/moored_buoy.xml"
    cli = json.loads(subprocess.run([str(fhsim_bin), "check", str(model), "--geometry"], capture_output=True, check=True).stdout)
    g = fhsim.geometry(model)
    assert g == cli
    names = g["names"]
    line = next(s for s in g["geometry"]["shapes"] if s["object"] == "BuoyLine0")
    # The free nodes are the line's states, the last node its end on the buoy's point.
    assert [names[c] for c in line["nodes"][0]] == [f"BuoyLine0.Nodes[{k}]" for k in range(3)]
    assert [names[c] for c in line["nodes"][-1]] == [f"Buoy.PointPos0[{k}]" for k in range(3)]
    # The states come first in both, so a node's columns index `run`'s values too.
    result = fhsim.run(model)
    assert [result.names[c] for c in line["nodes"][0]] == [names[c] for c in line["nodes"][0]]
