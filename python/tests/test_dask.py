"""`fhsim.dask.ensemble` on a local cluster of two worker processes gives the CLI's rows."""

import json

import pytest
from dask.distributed import Client, LocalCluster

import fhsim
import fhsim.dask
from conftest import FIXTURES, cli_ensemble, without_wall

MODEL = FIXTURES / "marine/moored_buoy.xml"
CASES = {
    "vary": {"Buoy.Mass": {"from": 50000, "to": 57000, "step": 1000}},
    "outputs": ["BuoyLine0.ForceB", "Buoy.Pos"],
    "statistics": ["max", "mean", "std", "p99", "t_max"],
    "after": 10.0,
}


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as c:
            yield c


def test_dask_rows_equal_the_cli_rows(client, fhsim_bin, tmp_path):
    (tmp_path / "cases.json").write_text(json.dumps(CASES))
    cli = cli_ensemble(fhsim_bin, MODEL, tmp_path / "cases.json", tmp_path / "rows.jsonl", "--jobs", "2")
    assert len(cli) == 8
    rows = fhsim.dask.ensemble(client, MODEL, CASES)
    assert [r["index"] for r in rows] == list(range(8))
    assert without_wall(rows) == cli
    # More partitions than workers, the cases from a file, and the model as text.
    rows = fhsim.dask.ensemble(client, MODEL.read_text(), tmp_path / "cases.json", partitions=5)
    assert without_wall(rows) == cli


def test_a_bad_case_fails_on_the_client(client):
    with pytest.raises(fhsim.InputError) as caught:
        fhsim.dask.ensemble(client, MODEL, dict(CASES, vary={"Buoy.Mass": [-5.0]}))
    assert "case 0" in str(caught.value)
