"""The 16 moored-buoy cases of `benches/ensemble.rs` (the buoy's mass from 50 to 65 t) run
back to back, in one process on one thread (`fhsim.ensemble(jobs=1)`), and through
`fhsim.dask.ensemble` on a local cluster of two worker processes of one thread each, the
cluster started and warmed up (fhsim imported on the workers) before the timing. Target on
the 2-core machine: Dask at least 1.6× faster than one thread.

    python3 benches/dask_ensemble.py [--repeat 5]
"""

import argparse
import pathlib
import statistics
import time

from dask.distributed import Client, LocalCluster

import fhsim
import fhsim.dask

REPO = pathlib.Path(__file__).resolve().parents[1]
MODEL = REPO / "fixtures/marine/moored_buoy.xml"
CASES = {
    "vary": {"Buoy.Mass": {"from": 50000, "to": 65000, "step": 1000}},
    "outputs": ["BuoyLine0.ForceB", "Buoy.Pos"],
    "statistics": ["max", "mean", "std", "p99"],
    "after": 10,
}


def timed(f):
    start = time.perf_counter()
    rows = f()
    assert len(rows) == 16 and all(r["status"] == "ok" for r in rows)
    return time.perf_counter() - start, rows


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            fhsim.dask.ensemble(client, MODEL, CASES)
            one, dask = [], []
            for _ in range(args.repeat):
                t1, rows1 = timed(lambda: fhsim.ensemble(MODEL, CASES, jobs=1))
                t2, rows2 = timed(lambda: fhsim.dask.ensemble(client, MODEL, CASES))
                strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]
                assert strip(rows1) == strip(rows2)
                one.append(t1)
                dask.append(t2)
    m1, m2 = statistics.median(one), statistics.median(dask)
    print(f"one thread       median {m1:.3f} s  ({', '.join(f'{t:.3f}' for t in one)})")
    print(f"dask, 2 workers  median {m2:.3f} s  ({', '.join(f'{t:.3f}' for t in dask)})")
    print(f"speed-up {m1 / m2:.2f}x (target >= 1.6x)")


if __name__ == "__main__":
    main()
