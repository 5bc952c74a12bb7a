"""Sweeps and Monte Carlo runs on executors (slewcal.sweep, slewcal.montecarlo with
executor=): a ProcessPoolExecutor and a Dask LocalCluster(n_workers=2, processes=True) give
the CLI's sweep.csv and sweep.json byte for byte and the local Monte Carlo bit for bit; a
worker killed mid-run ends in a clear error or the retried block's identical numbers, never a
shorter result.

The scenario is a small one (one calibration of 20 s, one mission, one covector form) so that
each test takes a few seconds. Dask's tests are skipped where dask.distributed is not
installed (it is a dev dependency: `pip install ./crates/slewcal-py[dev]`).
"""

import concurrent.futures as cf
import json
import multiprocessing
import os
import signal
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import slewcal

from test_slewcal import cli

SMALL = """[study]
calibrations = ["baseball_stitch"]
missions = ["slewing"]
covectors = ["fixed_time"]

[calibration]
duration_s = 20.0
"""

# 12 points: 3 arm lengths × 4 fix σ (the first key slowest, as the CLI's --vary).
VARY = {
    "centrifuge.arm_length_m": "2,5,10",
    "centrifuge.fix_sigma_m": "1e-4:1e-2:4:log",
}


def small():
    return slewcal.Scenario.from_toml(SMALL)


def cli_sweep(tmp_path, *extra, vary=VARY, ok=(0,)):
    scenario = tmp_path / "small.toml"
    scenario.write_text(SMALL)
    out = tmp_path / "cli"
    args = [cli(), "--quiet", "sweep", str(scenario), "--out", str(out), *extra]
    for k, v in vary.items():
        args += ["--vary", f"{k}={v}"]
    run = subprocess.run(args, capture_output=True, text=True)
    assert run.returncode in ok, run.stderr
    return (out / "sweep.csv").read_text(), (out / "sweep.json").read_text()


@pytest.fixture(scope="module")
def pool():
    # spawn: a forked child of a process with Rust threads may inherit a held lock.
    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        yield ex


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def cli_12(tmp_path_factory):
    return cli_sweep(tmp_path_factory.mktemp("sweep12"))


def check_12(got, cli_12):
    csv_text, json_text = cli_12
    assert len(got) == 12 and got.failed == []
    assert got.to_csv() == csv_text
    assert got.to_json() == json_text


def test_a_local_sweep_is_the_cli_sweep(cli_12):
    got = slewcal.sweep(small(), VARY)
    check_12(got, cli_12)
    # The arrays beside the text: points × columns, points × keys, with their names.
    assert got.keys == list(VARY)
    assert got.values.shape == (12, len(got.columns)) and got.values.dtype == np.float64
    assert got.overrides.shape == (12, 2)
    assert list(got.overrides[:, 0]) == [2.0] * 4 + [5.0] * 4 + [10.0] * 4
    assert got.errors == [None] * 12
    report = json.loads(cli_12[1])
    assert got.columns == report["columns"] and got.best == report["best"]
    i = got.columns.index(report["best"]["column"])
    assert got.values[report["best"]["point"], i] == report["best"]["value"]
    assert np.nanargmin(got.values[:, i]) == report["best"]["point"]


def test_a_sweep_on_a_process_pool_is_the_cli_sweep(pool, cli_12):
    told = []
    got = slewcal.sweep(small(), VARY, executor=pool, progress=told.append)
    check_12(got, cli_12)
    assert told == list(range(1, 13))


def test_a_sweep_on_a_dask_local_cluster_is_the_cli_sweep(dask_client, cli_12):
    got = slewcal.sweep(small(), VARY, executor=dask_client.get_executor())
    check_12(got, cli_12)


def test_a_grid_of_lists_and_a_list_of_points_are_the_same_sweep(cli_12):
    arms = [2, 5, 10]  # integers: a float key's values become floats, as the CLI's do
    sigmas = [float(x) for x in np.logspace(-4, -2, 4)]
    sigmas[0], sigmas[-1] = 1e-4, 1e-2  # the CLI's LO:HI:N ends are exact
    got = slewcal.sweep(small(), {"centrifuge.arm_length_m": arms, "centrifuge.fix_sigma_m": sigmas})
    points = [
        {"centrifuge.arm_length_m": a, "centrifuge.fix_sigma_m": s} for a in arms for s in sigmas
    ]
    listed = slewcal.sweep(small(), points)
    assert listed.to_csv() == got.to_csv()
    assert got.to_csv() == cli_12[0]


def test_a_bad_key_is_named_with_its_range_before_anything_runs(pool):
    with pytest.raises(ValueError) as e:
        slewcal.sweep(small(), {"centrifuge.arm_length_m": [5.0, 500.0]}, executor=pool)
    text = str(e.value)
    assert "centrifuge.arm_length_m" in text and "500" in text and "100" in text, text
    with pytest.raises(ValueError, match="what"):
        slewcal.sweep(small(), VARY, what="studdy")
    with pytest.raises(ValueError, match="threads_per_task"):
        slewcal.sweep(small(), VARY, executor=pool, threads_per_task=-1)
    with pytest.raises(ValueError, match="block_runs"):
        slewcal.montecarlo(small(), "baseball_stitch", runs=4, executor=pool, block_runs=0)
    with pytest.raises(ValueError, match="no_such"):
        slewcal.sweep(small(), {"centrifuge.no_such_key": [1.0]})


def test_a_failed_point_on_a_pool_is_recorded_as_the_cli_records_it(pool, tmp_path):
    vary = {"mission.range_m": "1000,650000"}  # 1 km is out of the vehicle's reach
    csv_text, json_text = cli_sweep(tmp_path, vary=vary, ok=(3,))
    got = slewcal.sweep(small(), vary, executor=pool)
    assert got.failed == [0] and got.errors[1] is None
    assert "cannot be reached" in got.errors[0]
    assert np.isnan(got.values[0]).all() and np.isfinite(got.values[1]).all()
    assert got.to_csv() == csv_text and got.to_json() == json_text


def test_to_pandas_has_the_keys_error_and_columns():
    pd = pytest.importorskip("pandas")
    got = slewcal.sweep(small(), {"centrifuge.arm_length_m": "2,5"})
    df = got.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == [*got.keys, "error", *got.columns]
    assert np.array_equal(df[got.columns].to_numpy(), got.values)


def mc(**kw):
    return slewcal.montecarlo(small(), "baseball_stitch", runs=40, seed=7, **kw)


@pytest.fixture(scope="module")
def mc_local():
    return mc()


def test_a_montecarlo_on_a_process_pool_is_the_cli_montecarlo(pool, mc_local, tmp_path):
    scenario = tmp_path / "small.toml"
    scenario.write_text(SMALL)
    run = subprocess.run(
        [cli(), "--quiet", "montecarlo", str(scenario), "--calibration", "baseball_stitch",
         "--runs", "40", "--seed", "7", "--out", str(tmp_path / "cli"), "--json"],
        capture_output=True, text=True,
    )
    assert run.returncode in (0, 3), run.stderr
    told = []
    got = mc(executor=pool, block_runs=6, progress=told.append)
    # Every number bit for bit (the CLI's JSON holds the shortest text of each double).
    assert got == json.loads(run.stdout) == mc_local
    assert got["runs"] == 40 and told == list(range(1, 41))


def test_a_montecarlo_with_pass_prior_each_on_a_pool_is_the_local_one(pool):
    # 3 passes that restore the prior's mean at each pass (PSINS's), in blocks on workers:
    # the local run bit for bit, and not the "once" Monte Carlo (so the setting reached them).
    kw = dict(runs=6, seed=5, passes=3)
    local = slewcal.montecarlo(small(), "baseball_stitch", pass_prior="each", **kw)
    got = slewcal.montecarlo(
        small(), "baseball_stitch", executor=pool, block_runs=2, pass_prior="each", **kw
    )
    assert got == local
    once = slewcal.montecarlo(small(), "baseball_stitch", executor=pool, block_runs=2, **kw)
    assert once != local and once["runs"] == local["runs"] == 6
    with pytest.raises(ValueError, match=r'pass_prior = "every"; allowed: "once" or "each"'):
        slewcal.montecarlo(small(), "baseball_stitch", executor=pool, pass_prior="every", **kw)


def test_a_montecarlo_on_a_dask_local_cluster_is_the_local_one(dask_client, mc_local):
    got = mc(executor=dask_client.get_executor(), block_runs=5)
    assert got == mc_local


def test_a_montecarlo_sweep_on_dask_is_the_cli_sweep_csv(dask_client, tmp_path):
    vary = {"centrifuge.arm_length_m": "5,10"}
    opts = ["--what", "montecarlo", "--runs", "12", "--seed", "3"]
    csv_text, json_text = cli_sweep(tmp_path, *opts, vary=vary)
    got = slewcal.sweep(
        small(), vary, what="montecarlo", runs=12, seed=3, executor=dask_client.get_executor()
    )
    assert got.to_csv() == csv_text and got.to_json() == json_text


def test_a_worker_killed_mid_montecarlo_on_a_process_pool_is_a_clear_error(mc_local):
    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        # Kill a worker as the first block comes back (the other blocks under way or queued).
        told = []

        def kill(n):
            if not told:
                os.kill(next(iter(ex._processes)), signal.SIGKILL)
            told.append(n)

        with pytest.raises(RuntimeError) as e:
            mc(executor=ex, block_runs=2, progress=kill)
    text = str(e.value)
    assert "Monte Carlo runs" in text and "no result is returned" in text, text
    assert 0 < len(told) < 40


def test_a_worker_killed_mid_montecarlo_on_dask_is_retried_identically(dask_client, mc_local):
    pids = dask_client.run(os.getpid)
    told = []
    lock = threading.Lock()

    def kill(n):
        with lock:
            if not told:
                os.kill(next(iter(pids.values())), signal.SIGKILL)
            told.append(n)

    try:
        got = mc(executor=dask_client.get_executor(), block_runs=2, progress=kill)
    except RuntimeError as e:
        # The executor gave up on the block: a clear error naming its runs.
        assert "Monte Carlo runs" in str(e), e
        print("dask kill: error", e)
    else:
        print("dask kill: retried", len(told))
        # The nanny restarted the worker and the block ran again: the same numbers.
        assert got == mc_local
    assert 0 < len(told) and told[-1] <= 40
    dask_client.wait_for_workers(2, timeout=60)


def test_a_shorter_result_is_refused():
    text = small().to_toml()
    args = (text, "baseball_stitch", None, 4, 1, 1)
    blocks = [slewcal._executor.run_montecarlo_block(slewcal.__version__, *args, a, b, 1)
              for a, b in [(0, 2), (2, 4)]]
    whole = slewcal._slewcal.montecarlo_report(*args, blocks)
    assert whole == slewcal.montecarlo(small(), "baseball_stitch", runs=4, seed=1)
    with pytest.raises(ValueError, match="2 runs gathered, 4 asked for"):
        slewcal._slewcal.montecarlo_report(*args, blocks[:1])
    with pytest.raises(ValueError, match="run 2 gathered where run 0 belongs"):
        slewcal._slewcal.montecarlo_report(*args, blocks[::-1])
    plan = slewcal._slewcal.SweepPlan(small(), VARY)
    with pytest.raises(ValueError, match="11 results gathered for 12 points"):
        plan.gather([None] * 11)


def test_a_task_refuses_a_worker_of_another_version():
    with pytest.raises(RuntimeError, match="install the same slewcal on every worker"):
        slewcal._executor.parse_scenario("0.0.0-other", small().to_toml())
    assert slewcal._executor.parse_scenario(slewcal.__version__, small().to_toml()) == 1
