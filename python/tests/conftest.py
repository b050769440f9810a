"""Shared by the Python package's tests: the repository's fixtures and the `fhsim` binary
(built here when it is not, so that the tests compare against the CLI, never skip)."""

import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
FIXTURES = REPO / "fixtures"


@pytest.fixture(scope="session")
def fhsim_bin() -> pathlib.Path:
    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "fhsim"], cwd=REPO, check=True)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    binary = target / "release" / "fhsim"
    assert binary.is_file(), f"cargo build did not give {binary}"
    return binary


def cli_run(fhsim_bin, model, out_dir):
    """`fhsim run MODEL -o OUT --stats OUT/stats.json --quiet`: (the stats JSON, exit code)."""
    stats = pathlib.Path(out_dir) / "stats.json"
    done = subprocess.run(
        [str(fhsim_bin), "run", str(model), "-o", str(out_dir), "--stats", str(stats), "--quiet"],
        capture_output=True,
        text=True,
    )
    assert stats.is_file(), f"fhsim run {model} wrote no statistics: {done.stderr}"
    return json.loads(stats.read_text()), done.returncode


def cli_ensemble(fhsim_bin, model, cases_path, out, *extra):
    """`fhsim ensemble MODEL --cases CASES --out OUT --quiet …`: the rows without `wall_s`, by index."""
    subprocess.run(
        [str(fhsim_bin), "ensemble", str(model), "--cases", str(cases_path), "--out", str(out), "--quiet", *extra],
        check=True,
    )
    return without_wall([json.loads(line) for line in pathlib.Path(out).read_text().splitlines() if line.strip()])


def without_wall(rows):
    """The rows in case order without their wall time (the one field that differs)."""
    rows = sorted(rows, key=lambda r: r["index"])
    for r in rows:
        r.pop("wall_s", None)
    return rows
