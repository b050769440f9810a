"""An ensemble on a Dask cluster: each task runs one shard of the cases, as one task of a job
array runs ``fhsim ensemble --shard K/N``, and the shards' rows are merged in case order.

>>> from dask.distributed import Client, LocalCluster
>>> import fhsim.dask
>>> with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster, \\
...         Client(cluster) as client:
...     rows = fhsim.dask.ensemble(client, "model.xml", "cases.json")

The rows are those of ``fhsim ensemble`` and :func:`fhsim.ensemble` on the same cases, but
for ``wall_s``. A model given as a path is read by each worker, so the workers must see the
same file system (as on one machine, or a cluster's shared disk); XML text travels with the
tasks.
"""

from __future__ import annotations

import json
from typing import Any, Dict, List, Optional

from . import _fhsim, _cases, _model, Cases, Model

__all__ = ["ensemble"]


def _run_shard(model: str, is_path: bool, cases: str, cases_file: Optional[str], k: int, n: int) -> List[str]:
    """One task: shard ``k`` of ``n`` on the worker's thread (JSON lines); the client has
    checked every case, so the task builds each once, to run it."""
    return _fhsim.ensemble(model, is_path, cases, cases_file, 1, (k, n), "none")


def _threads(client: Any) -> int:
    """The worker threads of the cluster (one task runs on each)."""
    workers = client.scheduler_info().get("workers", {})
    return max(1, sum(int(w.get("nthreads", 1)) for w in workers.values()))


def ensemble(client: Any, model: Model, cases: Cases, partitions: Optional[int] = None) -> List[Dict[str, Any]]:
    """Run every case of ``cases`` (a cases file's path or its parsed JSON) of ``model`` on
    the cluster of ``client`` (a ``dask.distributed.Client``) and return the rows in case
    order, as :func:`fhsim.ensemble` does.

    The cases are dealt round-robin into ``partitions`` shards (default: the cluster's worker
    threads), each a task that runs its cases one after another. Every case is checked on the
    client before any task is submitted, so a bad case raises :class:`fhsim.InputError` here
    and not on a worker; a case that fails or panics while running is a row with its reason.
    """
    text, is_path = _model(model)
    cases_text, cases_file = _cases(cases)
    count = _fhsim.check_cases(text, is_path, cases_text, cases_file)
    n = max(1, min(partitions or _threads(client), count))
    futures = [
        client.submit(_run_shard, text, is_path, cases_text, cases_file, k, n, pure=False, key=f"fhsim-shard-{k}-of-{n}")
        for k in range(n)
    ]
    lines = [line for part in client.gather(futures) for line in part]
    return [json.loads(line) for line in _fhsim.merge_rows(lines)]
