"""Type stubs of the extension module (python/src/lib.rs); use the functions of ``fhsim``."""

from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

class InputError(ValueError):
    """The model, its overrides or the cases are bad."""

    errors: List[Tuple[int, int, str]]
    """(line, column, message) of each error; line 0 where no position is known."""
    file: Optional[str]
    """The file the positions are in: the model's path, the cases file's, "overrides", or
    None for XML text."""

class SolverError(Exception):
    """The integrator stopped before the end of the run."""

    t: float
    """The time reached."""
    reason: str
    """Why it stopped."""
    stats: Dict[str, Any]
    """The statistics so far, with "status" "failed" or "interrupted"."""
    partial: "RunResult"
    """What was recorded up to then."""

class RunResult:
    """What a run recorded."""

    times: npt.NDArray[np.float64]
    """The output times (1-D)."""
    names: List[str]
    """The columns of ``values``: the states, then the observed outputs."""
    state_names: List[str]
    output_names: List[str]
    values: npt.NDArray[np.float64]
    """The values at each output time (2-D: len(times) × len(names))."""
    final_state: npt.NDArray[np.float64]
    """The state at ``t_final``."""
    t_final: float
    stats: Dict[str, Any]
    """The integrator's counters (steps, rhs_evals, jac_evals, …) and "status"."""
    info: Dict[str, Any]
    """The method, the linear solver and the sizes (``fhsim check --json``)."""
    events: List[Dict[str, Any]]
    """The events that occurred: name, t, sign, actions, values."""
    stopped_by: Optional[str]
    """The event whose ``stop`` ended the run, if one did."""
    def column(self, name: str) -> npt.NDArray[np.float64]:
        """The recorded values of column ``name``."""

def run(model: str, is_path: bool, overrides: Optional[str] = None) -> RunResult: ...
def check(model: str, is_path: bool) -> Dict[str, Any]: ...
def geometry(model: str, is_path: bool) -> Dict[str, Any]: ...
def check_cases(
    model: str, is_path: bool, cases: str, cases_file: Optional[str] = None, jobs: Optional[int] = None
) -> int: ...
def ensemble(
    model: str,
    is_path: bool,
    cases: str,
    cases_file: Optional[str] = None,
    jobs: Optional[int] = None,
    shard: Optional[Tuple[int, int]] = None,
    check: str = "all",
) -> List[str]: ...
def merge_rows(lines: List[str]) -> List[str]: ...
def version() -> str: ...
