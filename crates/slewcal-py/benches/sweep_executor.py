"""Bench: a sweep on worker processes, as ratios measured in one run (no timed assertion).

    python crates/slewcal-py/benches/sweep_executor.py [--dask]

1. Speed-up (the fastest of 3 alternating runs each): a 64-point study sweep (8 arm lengths × 8 fix σ of the default scenario, every
   calibration and mission) on a ProcessPoolExecutor of 2 worker processes against 1, each
   task on one thread (threads_per_task=1). Issue 26 asks for ≥ 1.8×; a machine whose 2 cores
   are shared with other work gives less.
2. Overhead per task: what a task costs beyond its job — the scenario serialized (TOML), the
   task pickled and shipped to a worker, the scenario parsed there, the answer shipped back —
   as the mean of sequential `parse_scenario` tasks on the same executor, against the mean of
   sequential tasks running one default covariance run (the default scenario's baseball stitch,
   judged by both missions) on one thread. Issue 26 asks for ≤ 5 %. Also the part done in
   this process alone (serialize, pickle, unpickle, parse).

With --dask the same on a dask.distributed LocalCluster (1 worker, then 2; processes=True).
"""

import argparse
import concurrent.futures as cf
import multiprocessing
import pickle
import statistics
import sys
import time

import slewcal
from slewcal import _executor

GRID = {
    "centrifuge.arm_length_m": "1:15:8",
    "centrifuge.fix_sigma_m": "1e-4:1e-2:8:log",
}


def timed(f):
    t = time.perf_counter()
    r = f()
    return time.perf_counter() - t, r


def burn(n):
    """The control: a pure-Python CPU loop, no slewcal."""
    s = 0
    for i in range(n):
        s += i * i
    return s


def pools(use_dask):
    if use_dask:
        from dask.distributed import Client, LocalCluster

        for n in (1, 2):
            cluster = LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
            try:
                # pure=False: Dask's default (pure=True) keys a task by its arguments and gives
                # the repeated identical tasks of the overhead and control measurements the
                # first one's result without running them.
                yield n, client.get_executor(pure=False)
            finally:
                client.close()
                cluster.close()
    else:
        ctx = multiprocessing.get_context("spawn")
        for n in (1, 2):
            with cf.ProcessPoolExecutor(n, mp_context=ctx) as ex:
                yield n, ex


def warm(ex, n):
    # Start every worker and import slewcal there before timing.
    list(cf.as_completed([ex.submit(_executor.parse_scenario, slewcal.__version__, "") for _ in range(4 * n)]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dask", action="store_true")
    args = ap.parse_args()
    scenario = slewcal.Scenario.default()
    text = scenario.to_toml()
    v = slewcal.__version__
    # One default covariance run: the default scenario's baseball stitch, both missions.
    single = slewcal.Scenario.default()
    single["study.calibrations"] = ["baseball_stitch"]
    one = slewcal._slewcal.SweepPlan(single, {"centrifuge.arm_length_m": [10.0]}).task(0)
    cov_task = (v, *one, 1)
    times = {}
    csv = {}
    control = {}
    overhead = None
    # 1 and 2 workers alternately, 3 times, the fastest of each: the load of a shared machine
    # changes within seconds, and one pair measured once compares two different machines.
    for n, ex in (p for _ in range(3) for p in pools(args.dask)):
        warm(ex, n)
        t, r = timed(lambda: slewcal.sweep(scenario, GRID, executor=ex, threads_per_task=1))
        assert len(r) == 64 and r.failed == []
        times[n], csv[n] = min(t, times.get(n, t)), r.to_csv()
        # The control on the same workers: what 2 processes can get from this machine now.
        list(ex.map(burn, [1] * (2 * n)))
        c = timed(lambda: list(ex.map(burn, [1_000_000] * 16)))[0]
        control[n] = min(c, control.get(n, c))
        if n == 1 and overhead is None:
            ship = [timed(lambda: ex.submit(_executor.parse_scenario, v, text).result())[0]
                    for _ in range(40)]
            run = [timed(lambda: ex.submit(_executor.run_point, *cov_task).result())[0]
                   for _ in range(8)]
            overhead = (statistics.mean(ship), statistics.mean(run))
    assert csv[1] == csv[2]

    def local():
        t = pickle.loads(pickle.dumps((v, scenario.to_toml())))
        return slewcal._slewcal.parse_scenario_task(t[1])

    here = statistics.mean(timed(local)[0] for _ in range(40))

    # The same in CPU time (every thread of this process), which other work on the machine
    # does not stretch: the task's own part against the covariance run on one thread.
    def cpu(f, n):
        t = time.process_time()
        for _ in range(n):
            f()
        return (time.process_time() - t) / n

    here_cpu = cpu(local, 200)
    run_cpu = cpu(lambda: _executor.run_point(*cov_task), 10)
    kind = "Dask LocalCluster" if args.dask else "ProcessPoolExecutor"
    print(f"{kind}, threads_per_task=1, 64-point study sweep (8 arm lengths x 8 fix sigma):")
    print(f"  1 worker {times[1]:.2f} s, 2 workers {times[2]:.2f} s: speed-up {times[1] / times[2]:.2f}x"
          " (issue 26: >= 1.8x); the two sweep.csv texts identical")
    print(f"  control, 16 pure-Python CPU loops on the same workers: 1 worker {control[1]:.2f} s,"
          f" 2 workers {control[2]:.2f} s: {control[1] / control[2]:.2f}x (what a second"
          " process gets from the machine now; ~2x on 2 free cores)")
    ship, run = overhead
    print(f"  per task: serialize+ship+parse+return {ship * 1e3:.2f} ms, a default covariance run"
          f" task {run * 1e3:.1f} ms: overhead {100 * ship / run:.2f} % (issue 26: <= 5 %)")
    print(f"  of which in this process alone (serialize, pickle, unpickle, parse): {here * 1e3:.3f} ms"
          f" = {100 * here / run:.2f} %")
    print(f"  in CPU time: serialize+pickle+unpickle+parse {here_cpu * 1e3:.3f} ms, the covariance run"
          f" on one thread {run_cpu * 1e3:.1f} ms: {100 * here_cpu / run_cpu:.2f} %")
    try:
        import os
        print(f"  load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    except OSError:
        pass


if __name__ == "__main__":
    sys.exit(main())
