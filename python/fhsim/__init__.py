"""fhsim in Python: run FhSim 3 XML models and ensembles of them, numpy arrays out.

>>> import fhsim
>>> result = fhsim.run("fixtures/quickstart.xml")
>>> result.values.shape        # output times × (states, then observed outputs)
(101, 60)
>>> rows = fhsim.ensemble("model.xml", {"vary": {"Buoy.Mass": [4000, 5000]},
...                                     "outputs": ["Line.ForceB"]})

``model`` is a path (``str`` or ``os.PathLike``) or the XML text itself (a string whose
first character other than white space is ``<``). Bad input raises :class:`InputError`,
whose ``errors`` lists ``(line, column, message)``; a run the integrator cannot finish
raises :class:`SolverError`, with the time reached, the statistics and the results up to
then. Every call releases the GIL while it integrates, so threads of one process run
models at once.

The cases of an ensemble, the keys of ``overrides`` and the rows are those of
``fhsim ensemble`` (the repository's ``docs/ensembles.md``); :mod:`fhsim.dask` runs an
ensemble on a Dask cluster.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

from . import _fhsim
from ._fhsim import InputError, RunResult, SolverError

__all__ = ["run", "check", "geometry", "ensemble", "InputError", "SolverError", "RunResult", "__version__"]

__version__: str = _fhsim.version()

Model = Union[str, "os.PathLike[str]"]
Cases = Union[str, "os.PathLike[str]", Mapping[str, Any]]


def _model(model: Model) -> Tuple[str, bool]:
    """The model as ``(text or path, is_path)``."""
    if isinstance(model, os.PathLike):
        return os.fspath(model), True
    if not isinstance(model, str):
        raise TypeError(f"model must be a path or the XML text, not {type(model).__name__}")
    return model, not model.lstrip().startswith("<")


def _cases(cases: Cases) -> Tuple[str, Optional[str]]:
    """The cases file's JSON text and the name its errors are reported under."""
    if isinstance(cases, Mapping):
        return json.dumps(cases), None
    if isinstance(cases, (str, os.PathLike)):
        path = os.fspath(cases)
        with open(path, encoding="utf-8") as f:
            return f.read(), path
    raise TypeError(f"cases must be a path or the parsed cases JSON (a dict), not {type(cases).__name__}")


def run(model: Model, overrides: Optional[Mapping[str, Union[int, float, str]]] = None) -> RunResult:
    """Run ``model`` to its end, as ``fhsim run`` does, and return what it recorded.

    ``overrides`` sets values before the run, with the keys of a cases file's ``"vary"``:
    ``"Obj.Param"``, ``"Obj.Child.Param"`` (``"Sea.Waves.Seed"``) or an integrator setting
    (``"method"``, ``"linear_solver"``, ``"rtol"``, ``"atol"``, ``"dt"``, ``"extra.KEY"``,
    ``"step_control.KEY"``).

    The result's ``values`` holds a row per output time (the union of the observers'
    ``TOutput`` times, or 101 evenly spaced times without an observer): every state, then
    every output an observer writes. ``final_state`` is the state at ``t_final``, bit for bit
    the ``final_state`` of ``fhsim run --stats``.

    Raises :class:`InputError` for a bad model or override, :class:`SolverError` when the
    integrator stops early (``.partial`` holds the results up to then).
    """
    text, is_path = _model(model)
    return _fhsim.run(text, is_path, None if overrides is None else json.dumps(dict(overrides)))


def check(model: Model) -> Dict[str, Any]:
    """Build ``model`` as a run would, without running it; return its summary (the method,
    the linear solver, the number of states and the Jacobian's pattern, as
    ``fhsim check --json`` prints them). Raises :class:`InputError` for a bad model."""
    text, is_path = _model(model)
    return _fhsim.check(text, is_path)


def geometry(model: Model) -> Dict[str, Any]:
    """What ``model`` looks like, as the browser page draws it (``fhsim check --geometry``):
    ``{"names": [...], "geometry": {"shapes", "seabed", "surface", "bounds"}}``. Each shape
    (a line's or a net's ``mesh`` of nodes and bars, a ``body`` with its solid, a ``point``)
    gives every coordinate as a column index into ``names`` — the columns of
    :func:`run`'s ``values`` — or as ``{"value": x}``; the z axis points down. Raises
    :class:`InputError` for a bad model."""
    text, is_path = _model(model)
    return _fhsim.geometry(text, is_path)


def ensemble(
    model: Model,
    cases: Cases,
    jobs: Optional[int] = None,
    shard: Optional[Tuple[int, int]] = None,
) -> List[Dict[str, Any]]:
    """Run every case of ``cases`` (a cases file's path or its parsed JSON) on ``jobs``
    threads (default: the machine's cores) and return the rows, in case order, as
    ``fhsim ensemble`` writes them: ``index``, ``overrides``, ``status``, ``reason``,
    ``t_reached``, ``statistics`` (column → statistic → value), ``steps``, ``wall_s``.

    ``shard=(k, n)`` runs only the cases whose index is ``k`` modulo ``n`` (0 ≤ k < n), one
    part of a job array. Every case is checked before any runs: :class:`InputError` names the
    first that does not build. A case that fails or panics is a row with its reason.
    """
    text, is_path = _model(model)
    cases_text, cases_file = _cases(cases)
    lines = _fhsim.ensemble(text, is_path, cases_text, cases_file, jobs, shard)
    return [json.loads(line) for line in lines]
