"""`fhsim.ensemble` against `fhsim ensemble`, and its statistics against numpy on the series
`fhsim.run` records."""

import json

import numpy as np
import pytest

import fhsim
from conftest import FIXTURES, cli_ensemble, without_wall

MODEL = FIXTURES / "marine/moored_buoy.xml"
CASES = {
    "vary": {"Buoy.Mass": [50000, 56000, 62000], "rtol": [1e-6, 1e-7]},
    "combine": "grid",
    "outputs": ["BuoyLine0.ForceB", "Buoy.Pos"],
    "statistics": ["max", "min", "mean", "std", "p50", "p99", "t_max"],
    "after": 10.0,
}


@pytest.fixture(scope="module")
def cli_rows(fhsim_bin, tmp_path_factory):
    d = tmp_path_factory.mktemp("ensemble")
    (d / "cases.json").write_text(json.dumps(CASES))
    return cli_ensemble(fhsim_bin, MODEL, d / "cases.json", d / "rows.jsonl", "--jobs", "1")


def test_rows_equal_the_cli_rows(cli_rows, tmp_path):
    assert len(cli_rows) == 6
    assert without_wall(fhsim.ensemble(MODEL, CASES, jobs=2)) == cli_rows
    # The cases as a file, too.
    (tmp_path / "cases.json").write_text(json.dumps(CASES))
    assert without_wall(fhsim.ensemble(MODEL, tmp_path / "cases.json", jobs=1)) == cli_rows


def test_shards_run_every_case_once(cli_rows):
    for n in [1, 2, 4, 7]:
        parts = [fhsim.ensemble(MODEL, CASES, jobs=1, shard=(k, n)) for k in range(n)]
        indices = sorted(r["index"] for p in parts for r in p)
        assert indices == list(range(6)), n
        for k, p in enumerate(parts):
            assert all(r["index"] % n == k for r in p)
        assert without_wall([r for p in parts for r in p]) == cli_rows


def test_statistics_equal_numpy_on_the_recorded_series():
    rows = fhsim.ensemble(MODEL, CASES, jobs=2)
    for row in rows:
        run = fhsim.run(MODEL, row["overrides"])
        keep = run.times >= CASES["after"]
        t = run.times[keep]
        series = {name: run.column(name)[keep] for name in run.output_names}
        for port in CASES["outputs"]:
            xyz = np.stack([series[f"{port}[{k}]"] for k in range(3)])
            series[f"|{port}|"] = np.sqrt((xyz**2).sum(axis=0))
        for column, stats in row["statistics"].items():
            x = series[column]
            expected = {
                "max": x.max(),
                "min": x.min(),
                "mean": x.mean(),
                "std": x.std(),
                "p50": np.percentile(x, 50),
                "p99": np.percentile(x, 99),
                "t_max": t[np.argmax(x)],
            }
            for key, value in expected.items():
                assert stats[key] == pytest.approx(value, rel=1e-12, abs=1e-9 * max(1.0, abs(value))), (column, key)


def test_a_bad_case_is_an_input_error_naming_it():
    cases = dict(CASES, vary={"Buoy.Mass": [50000, -1.0]})
    with pytest.raises(fhsim.InputError) as caught:
        fhsim.ensemble(MODEL, cases)
    assert "case 1 (Buoy.Mass = -1)" in str(caught.value)
    assert caught.value.file == str(MODEL) and caught.value.errors


def test_a_bad_cases_file_is_located(tmp_path):
    path = tmp_path / "cases.json"
    path.write_text('{"vary": {"Buoy.Mass": [1]},\n "outputs": ["Buoy.Pos"],\n "colour": 3}')
    with pytest.raises(fhsim.InputError) as caught:
        fhsim.ensemble(MODEL, path)
    assert caught.value.file == str(path)
    assert caught.value.errors[0][:2] == (3, 2), caught.value.errors
    assert 'unknown key "colour"' in caught.value.errors[0][2]
