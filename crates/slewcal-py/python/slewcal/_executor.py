"""Sweeps and Monte Carlo runs on any ``concurrent.futures.Executor``.

slewcal has no scheduler of its own: it cuts the work into small tasks and submits them to
the executor it is given — a ``ProcessPoolExecutor``, Dask's ``client.get_executor()``
(a LocalCluster, a dask-jobqueue SLURMCluster, Kubernetes), Ray's
``ray.util.concurrent.futures.RayExecutor`` — or, with ``executor=None``, runs them here on
every core (rayon).

A task is one sweep point, or one block of Monte Carlo runs. It carries only text and
numbers: the base scenario as TOML, the point's overrides as TOML, the job's options as JSON
(or the Monte Carlo's calibration, settings and run indices), the caller's slewcal version and
the worker threads to use. It returns plain arrays. A worker needs slewcal (the same version:
a task refuses to run on another) and numpy installed, nothing else; it reads no file.

Monte Carlo run k draws from the stream (seed, k) wherever it runs, and the report is made
from every run gathered in run order by the same library code as a run here, so a distributed
Monte Carlo equals the local one bit for bit. A task that fails, or a worker lost for good,
raises RuntimeError naming the point or the runs: a result is never silently shorter. (An
executor that retries a lost task, as Dask does, runs the same block again and gets the same
numbers.)
"""

import concurrent.futures as _cf
import math as _math

from . import _slewcal


def _check_version(version):
    if version != _slewcal.__version__:
        raise RuntimeError(
            f"slewcal {_slewcal.__version__} on this worker, {version} on the caller: "
            "install the same slewcal on every worker"
        )


def run_point(version, scenario_toml, overrides_toml, what, options_json, threads):
    """One sweep point on a worker: ``(columns, values)``, or the point's error as text."""
    _check_version(version)
    return _slewcal.run_point_task(scenario_toml, overrides_toml, what, options_json, threads)


def run_montecarlo_block(
    version, scenario_toml, calibration, mission, runs, seed, passes, start, stop, threads,
    pass_prior="once",
):
    """Runs ``start..stop`` of a Monte Carlo on a worker: a dict of numpy arrays."""
    _check_version(version)
    return _slewcal.montecarlo_block_task(
        scenario_toml, calibration, mission, runs, seed, passes, start, stop, threads,
        pass_prior=pass_prior,
    )


def parse_scenario(version, scenario_toml):
    """Parse a task's scenario and nothing else (what a task costs beyond its job)."""
    _check_version(version)
    return _slewcal.parse_scenario_task(scenario_toml)


def _check_threads(threads_per_task):
    if not isinstance(threads_per_task, int) or isinstance(threads_per_task, bool) or threads_per_task < 0:
        raise ValueError(
            f"threads_per_task = {threads_per_task!r}: an integer ≥ 0 is needed "
            "(0: all of a worker's cores)"
        )


def _gather(executor, fn, tasks, name, progress, units):
    """Submit every task, wait for them all, and return their results in task order.
    A task that raises (or a worker lost for good) cancels the others and raises
    RuntimeError naming the task (``name(i)``)."""
    futures = [executor.submit(fn, *t) for t in tasks]
    index = {id(f): i for i, f in enumerate(futures)}
    results = [None] * len(futures)
    done = [False] * len(futures)
    told = 0
    try:
        for f in _cf.as_completed(futures):
            i = index[id(f)]
            try:
                results[i] = f.result()
            except Exception as e:
                raise RuntimeError(
                    f"slewcal: {name(i)} failed on the executor ({type(e).__name__}: {e}); "
                    "no result is returned for part of the work"
                ) from e
            done[i] = True
            if progress is not None:
                for _ in range(units(i)):
                    told += 1
                    progress(told)
    except BaseException:
        for f in futures:
            f.cancel()
        raise
    if not all(done):
        missing = [i for i, d in enumerate(done) if not d]
        raise RuntimeError(f"slewcal: {name(missing[0])} returned no result")
    return results


def sweep(
    scenario,
    grid,
    what="study",
    executor=None,
    *,
    calibration=None,
    mission=None,
    runs=50,
    seed=1,
    passes=1,
    threads_per_task=1,
    progress=None,
):
    """Run `what` ("study", "design" or "montecarlo") at every point of `grid` (`slewcal
    sweep`): a dict ``{key: values}`` is the Cartesian grid of its keys (the first slowest;
    values a list, or a string "V1,V2,…" or "LO:HI:N[:log]" as ``--vary`` takes), a list of
    dicts one point each (as ``--points``). Every key is checked against its declared range
    before anything runs (ValueError naming the point, the key and the range).

    With ``executor=None`` the points run here, in parallel on every core; else each point is
    one task submitted to `executor` (any ``concurrent.futures.Executor``), run on
    `threads_per_task` threads (0: all the worker's cores). `calibration`, `mission`, `runs`,
    `seed` and `passes` are the job's (as the CLI's flags). `progress(n)` after every point.

    Returns a SweepResult: ``values`` (points × ``columns``, numpy), ``overrides`` (points ×
    ``keys``), ``errors``, ``failed``, ``best``, ``to_csv()`` and ``to_json()`` (the bytes of
    the CLI's sweep.csv and sweep.json), ``to_pandas()`` (where pandas is installed). A failed
    point is recorded with its error; the others go on.
    """
    plan = _slewcal.SweepPlan(scenario, grid, what, calibration, mission, runs, seed, passes)
    _check_threads(threads_per_task)
    if executor is None:
        return plan.run_local(progress)
    version = _slewcal.__version__
    tasks = [(version, *plan.task(i), threads_per_task) for i in range(len(plan))]
    results = _gather(
        executor, run_point, tasks, lambda i: f"sweep point {i}", progress, lambda i: 1
    )
    return plan.gather(results)


def montecarlo(
    scenario,
    calibration,
    runs=50,
    seed=1,
    mission=None,
    passes=1,
    progress=None,
    executor=None,
    *,
    block_runs=None,
    threads_per_task=1,
    pass_prior="once",
):
    """Simulate and estimate `runs` times against the covariance analysis (`slewcal
    montecarlo`): montecarlo_<calibration>.json's content. `progress(n)` after every run.
    `pass_prior` is `montecarlo --pass-prior` ("once" or "each"), on an executor as here.

    With ``executor=None`` the runs run here on every core; else in blocks of `block_runs`
    runs (default: about an eighth of them, at most 25), one task each, submitted to
    `executor` (any ``concurrent.futures.Executor``), each on `threads_per_task` threads.
    Run k draws from the stream (seed, k) wherever it runs: the result is the local one, bit
    for bit. A lost block raises RuntimeError naming its runs.
    """
    if executor is None:
        return _slewcal.montecarlo(
            scenario, calibration, runs, seed, mission, passes, progress, pass_prior=pass_prior
        )
    _check_threads(threads_per_task)
    text = scenario.to_toml()
    # The plan here first: a bad calibration, mission or setting is raised before any task.
    _slewcal.montecarlo_prepare(
        text, calibration, mission, runs, seed, passes, pass_prior=pass_prior
    )
    if block_runs is None:
        block_runs = max(1, min(25, _math.ceil(runs / 8)))
    if not isinstance(block_runs, int) or block_runs < 1:
        raise ValueError(f"block_runs = {block_runs!r}: an integer ≥ 1 is needed")
    blocks = [(a, min(a + block_runs, runs)) for a in range(0, runs, block_runs)]
    version = _slewcal.__version__
    tasks = [
        (version, text, calibration, mission, runs, seed, passes, a, b, threads_per_task, pass_prior)
        for a, b in blocks
    ]
    results = _gather(
        executor,
        run_montecarlo_block,
        tasks,
        lambda i: f"Monte Carlo runs {blocks[i][0]}..{blocks[i][1] - 1}",
        progress,
        lambda i: blocks[i][1] - blocks[i][0],
    )
    return _slewcal.montecarlo_report(
        text, calibration, mission, runs, seed, passes, results, pass_prior=pass_prior
    )
