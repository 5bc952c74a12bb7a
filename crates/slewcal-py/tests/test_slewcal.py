"""The Python package against the command line: the same numbers, from the same library.

The CLI is found as $SLEWCAL_CLI, else the workspace's target/release/slewcal, else its
target/debug/slewcal (built by `cargo build -p slewcal-cli`), else `slewcal` on PATH.
"""

import contextlib
import csv
import json
import os
import shutil
import signal
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import slewcal

ROOT = Path(__file__).resolve().parents[3]


def cli():
    env = os.environ.get("SLEWCAL_CLI")
    if env:
        return env
    for p in (ROOT / "target" / "release" / "slewcal", ROOT / "target" / "debug" / "slewcal"):
        if p.exists():
            return str(p)
    found = shutil.which("slewcal")
    if found:
        return found
    pytest.fail("no slewcal CLI: set SLEWCAL_CLI or run `cargo build -p slewcal-cli`")


@pytest.fixture(scope="module")
def default_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    run = subprocess.run(
        [cli(), "--quiet", "study", "--json", "--out", str(out)],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(run.stdout), out, slewcal.run_study(slewcal.Scenario.default())


def test_summary_is_the_cli_summary(default_study):
    cli_summary, _, study = default_study
    assert study.summary == cli_summary


def test_sigma_is_the_cli_sigma_csv(default_study):
    _, out, study = default_study
    with open(out / "sigma_baseball_stitch.csv") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    assert header[1:] == study.states
    sigma = study.sigma("baseball_stitch")
    assert sigma.shape == (len(body), len(study.states))
    # The CSV holds 10 significant digits.
    np.testing.assert_allclose(sigma, body[:, 1:], rtol=1e-9, atol=0)
    np.testing.assert_allclose(study.time_s("baseball_stitch"), body[:, 0], atol=1e-6)
    units = default_study[0]["units"]
    assert study.units == [units[n] for n in study.states]
    assert study.units[0] == "m"


def test_index_is_the_cli_index_csv(default_study):
    _, out, study = default_study
    with open(out / "index_slewing.csv") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    assert header[1:] == study.index_columns("slewing")
    np.testing.assert_allclose(study.index("slewing"), body[:, 1:], rtol=1e-9, atol=0)


def test_designed_slew_by_mission(default_study):
    _, _, study = default_study
    a = study.sigma("optimal_slew", "slewing")
    b = study.sigma("optimal_slew", "stabilized")
    assert a.shape == b.shape and not np.array_equal(a, b)
    with pytest.raises(ValueError, match="no run of calibration `nope`"):
        study.sigma("nope")


def test_scenario_keys_round_trip_and_bad_values_name_the_key():
    s = slewcal.Scenario.default()
    assert s["centrifuge.arm_length_m"] == 10.0
    s["centrifuge.arm_length_m"] = 5.0
    assert s["centrifuge.arm_length_m"] == 5.0
    assert slewcal.Scenario.from_toml(s.to_toml())["centrifuge.arm_length_m"] == 5.0
    with pytest.raises(ValueError, match=r"centrifuge\.arm_length_m.*0\.01"):
        s["centrifuge.arm_length_m"] = -1.0
    assert s["centrifuge.arm_length_m"] == 5.0  # unchanged after a refused value
    with pytest.raises(ValueError, match="centrifuge.arm_length_mm"):
        s["centrifuge.arm_length_mm"] = 1.0
    with pytest.raises(KeyError):
        s["nope.key"]
    with pytest.raises(ValueError, match="line 2"):
        slewcal.Scenario.from_toml("[centrifuge]\narm_length_m = 'x'\n")
    s["study.calibrations"] = ["baseball_stitch"]
    assert s["study.calibrations"] == ["baseball_stitch"]


def test_arm_length_changes_the_study_as_the_cli_does(tmp_path):
    s = slewcal.Scenario.default()
    s["centrifuge.arm_length_m"] = 5.0
    s["study.calibrations"] = ["baseball_stitch"]
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    run = subprocess.run(
        [cli(), "--quiet", "study", str(path), "--json", "--out", str(tmp_path / "out")],
        check=True,
        capture_output=True,
        text=True,
    )
    assert slewcal.run_study(slewcal.Scenario.from_file(path)).summary == json.loads(run.stdout)


def test_mission_is_the_cli_mission():
    run = subprocess.run(
        [cli(), "mission", "--json"], check=True, capture_output=True, text=True
    )
    assert slewcal.mission(slewcal.Scenario.default()) == json.loads(run.stdout)


def test_progress_counts_every_fix_and_its_exception_stops_the_study():
    s = slewcal.Scenario.default()
    s["study.calibrations"] = ["baseball_stitch"]
    calls = []
    slewcal.run_study(s, progress=calls.append)
    # One tick per fix of the 30 s stitch (the CLI's sigma CSV has the same rows, less t = 0).
    assert len(calls) > 50 and calls == list(range(1, len(calls) + 1))

    seen = []

    def stop(n):
        seen.append(n)
        if n == 3:
            raise RuntimeError(f"stopped at {n}")

    with pytest.raises(RuntimeError, match="stopped at 3"):
        slewcal.run_study(s, progress=stop)
    assert seen == [1, 2, 3]  # never called after its exception


def worker_threads():
    """An upper bound on the library's worker threads (rayon's pool: the CPUs this process
    may use, or $RAYON_NUM_THREADS)."""
    return max(len(os.sched_getaffinity(0)), int(os.environ.get("RAYON_NUM_THREADS") or 0))


@contextlib.contextmanager
def ctrl_c_at(tick):
    """Yield (progress, ticks): `progress` records every tick in `ticks` and raises nothing;
    at tick `tick` it sends SIGINT to its own process, as Ctrl-C does.

    From that tick on, `progress` waits (without the GIL, on the worker's thread) until
    Python's SIGINT handler has run on the main thread, which the package polls while the
    library works. So the count of ticks depends on no clock: a tick after the handler can
    only be one whose thread was already waiting in `progress` (at most one per worker
    thread), or one let in when the interpreter switched threads inside the handler, before
    its KeyboardInterrupt stopped the run (at most one more per worker thread). The wait's
    60 s is a guard against a hang, not a measurement: if the handler never runs, the
    AssertionError stops the run and fails the test.
    """
    handled = threading.Event()
    ticks = []

    def on_sigint(signum, frame):
        try:
            signal.default_int_handler(signum, frame)  # raises KeyboardInterrupt
        finally:
            handled.set()

    def progress(n):
        ticks.append(n)
        if n == tick:
            os.kill(os.getpid(), signal.SIGINT)
        if n >= tick:
            assert handled.wait(60), "the SIGINT handler never ran"

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield progress, ticks
    finally:
        signal.signal(signal.SIGINT, previous)


def assert_stopped_soon_after(ticks, tick, threads, units):
    """The ticks of a run that Ctrl-C stopped at tick `tick`: numbered 1, 2, … in order, and
    at most two per worker thread after `tick` (see `ctrl_c_at`), far below the `units` of
    the whole run."""
    assert ticks == list(range(1, len(ticks) + 1))
    assert tick <= len(ticks) <= tick + 2 * threads, (ticks, threads)
    assert tick + 2 * threads < units / 4, (tick, threads, units)


def test_an_exception_in_progress_stops_the_montecarlo():
    s = slewcal.Scenario.default()
    seen = []

    def stop(n):
        seen.append(n)
        if n == 2:
            raise ValueError("enough")

    with pytest.raises(ValueError, match="enough"):
        slewcal.montecarlo(s, "baseball_stitch", runs=400, seed=2, progress=stop)
    # Never called after its exception. That the library then skips the runs not begun is
    # counted in Rust (study::montecarlo's prop_a_break_stops_the_montecarlo_before_its_other_runs:
    # a break at run 2 of 200 ends after at most 2 + worker threads runs).
    assert seen == [1, 2]


def test_ctrl_c_stops_a_montecarlo():
    s = slewcal.Scenario.default()
    runs = 400
    with ctrl_c_at(2) as (progress, ticks):
        with pytest.raises(KeyboardInterrupt):
            slewcal.montecarlo(s, "baseball_stitch", runs=runs, seed=2, progress=progress)
    # One tick per finished run; the runs under way when Ctrl-C came may still finish.
    assert_stopped_soon_after(ticks, 2, worker_threads(), runs)


def test_an_exception_in_progress_stops_the_design_at_its_next_evaluation():
    s = slewcal.Scenario.default()
    seen = []

    def stop(n):
        seen.append(n)
        if n == 3:
            raise RuntimeError("design stopped")

    with pytest.raises(RuntimeError, match="design stopped"):
        slewcal.design(s, mission="slewing", progress=stop)
    # Never called after its exception (the whole design makes about a thousand evaluations,
    # `slewcal design --mission slewing`). That the library then stops at its next evaluation
    # is counted in Rust (study::design's prop_a_break_stops_the_design_at_its_next_evaluation:
    # a break at evaluation 3 ends with fewer than 3 + worker threads told).
    assert seen == [1, 2, 3]


def test_readme_python_session_runs():
    text = (ROOT / "README.md").read_text()
    session = text.split("```python\n", 1)[1].split("```", 1)[0]
    namespace = {}
    exec(compile(session, "README.md", "exec"), namespace)
    assert namespace["d"]["slew"].shape[1] == 4
    assert namespace["sigma"].shape[1] == len(namespace["study"].states)


def run_cli(*args, ok=(0,)):
    run = subprocess.run([cli(), "--quiet", *args], capture_output=True, text=True)
    assert run.returncode in ok, run.stderr
    return run


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    # float() reads the CSV's round-trip digits back to the same doubles.
    return rows[0], np.array(rows[1:], dtype=float)


def test_observe_is_the_cli_observe():
    run = run_cli("observe", "--calibration", "baseball_stitch", "--json")
    got = slewcal.observe(slewcal.Scenario.default(), "baseball_stitch")
    assert got == json.loads(run.stdout)
    assert got["rank"] > 0


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """The CLI's data set of the default scenario's baseball stitch, seed 7, and the package's."""
    out = tmp_path_factory.mktemp("sim")
    run_cli("simulate", "--calibration", "baseball_stitch", "--seed", "7", "--out", str(out))
    sim = slewcal.simulate(slewcal.Scenario.default(), "baseball_stitch", seed=7)
    return out, sim


def test_simulate_is_the_cli_simulate(simulated):
    out, sim = simulated
    header, imu = read_csv(out / "imu.csv")
    assert sim["imu_columns"] == header and sim["imu_format"] == "rates"
    assert sim["imu"].shape == imu.shape and imu.shape[1] == 7
    np.testing.assert_array_equal(sim["imu"], imu)
    header, fixes = read_csv(out / "fixes.csv")
    assert sim["fixes_columns"] == header
    np.testing.assert_array_equal(sim["fixes"], fixes)
    assert sim["truth"] == json.loads((out / "truth.json").read_text())
    assert sim["static_intervals"].shape == (0, 2)  # the centrifuge has no static intervals
    # Another seed is another record.
    other = slewcal.simulate(slewcal.Scenario.default(), "baseball_stitch", seed=8)
    assert not np.array_equal(other["imu"], sim["imu"])


def test_estimate_is_the_cli_estimate_of_the_same_record(simulated, tmp_path):
    out, sim = simulated
    run = run_cli(
        "estimate", "--imu", str(out / "imu.csv"), "--fixes", str(out / "fixes.csv"),
        "--calibration", "baseball_stitch", "--out", str(tmp_path), "--json",
        ok=(0, 3),
    )
    cli_estimate = json.loads(run.stdout)
    got = slewcal.estimate(
        slewcal.Scenario.default(), sim["imu"], fixes=sim["fixes"], calibration="baseball_stitch"
    )
    # Only the sources' names differ: files for the CLI, arrays for the package.
    for key, cli_value, py_value in (
        ("imu_file", str(out / "imu.csv"), "(array)"),
        ("fixes_file", str(out / "fixes.csv"), "(array)"),
    ):
        assert cli_estimate.pop(key) == cli_value
        assert got["estimate"].pop(key) == py_value
    assert got["estimate"] == cli_estimate
    assert got["calibration"] == json.loads((tmp_path / "calibration.json").read_text())
    assert len(got["estimate"]["states"]) > 0


def test_pass_prior_each_is_the_cli_estimate_with_pass_prior_each(simulated, tmp_path):
    out, sim = simulated
    run = run_cli(
        "estimate", "--imu", str(out / "imu.csv"), "--fixes", str(out / "fixes.csv"),
        "--calibration", "baseball_stitch", "--passes", "3", "--pass-prior", "each",
        "--out", str(tmp_path), "--json",
        ok=(0, 3),
    )
    cli_estimate = json.loads(run.stdout)
    args = dict(fixes=sim["fixes"], calibration="baseball_stitch", passes=3)
    s = slewcal.Scenario.default()
    got = slewcal.estimate(s, sim["imu"], pass_prior="each", **args)["estimate"]
    for key in ("imu_file", "fixes_file"):
        cli_estimate.pop(key)
        got.pop(key)
    assert got == cli_estimate
    assert got["pass_prior"] == "each" and got["passes"] == 3
    # `once`, the default, is another estimate.
    once = slewcal.estimate(s, sim["imu"], **args)["estimate"]
    assert once["pass_prior"] == "once" and once["states"] != got["states"]
    with pytest.raises(ValueError, match=r'pass_prior = "every"; allowed: "once" or "each"'):
        slewcal.estimate(s, sim["imu"], pass_prior="every", **args)


def test_estimate_names_the_bad_row_and_column(simulated):
    _, sim = simulated
    s = slewcal.Scenario.default()
    imu = sim["imu"].copy()
    imu[5, 0] = imu[4, 0]  # a repeated time
    with pytest.raises(ValueError, match=r"imu row 5, column `time_s`: time .* repeats"):
        slewcal.estimate(s, imu, fixes=sim["fixes"])
    imu = sim["imu"].copy()
    imu[3, 2] = np.nan
    with pytest.raises(ValueError, match=r"imu row 3, column `gyro_y_rad_s`.*not a finite"):
        slewcal.estimate(s, imu, fixes=sim["fixes"])
    with pytest.raises(ValueError, match=r"imu: an array of shape \(n, 7\)"):
        slewcal.estimate(s, sim["imu"][:, :6], fixes=sim["fixes"])
    with pytest.raises(ValueError, match=r"fixes row 0, column `time_s`.*outside the IMU"):
        slewcal.estimate(s, sim["imu"], fixes=sim["fixes"] - [1e4, 0, 0, 0])
    with pytest.raises(ValueError, match="^fixes: no fixes"):
        slewcal.estimate(s, sim["imu"])
    with pytest.raises(ValueError, match="static_intervals: .*rate_table"):
        slewcal.estimate(s, sim["imu"], fixes=sim["fixes"], static_intervals=[(1.0, 2.0)])
    with pytest.raises(ValueError, match="imu_format"):
        slewcal.estimate(s, sim["imu"], fixes=sim["fixes"], imu_format="rate")


def test_rate_table_static_intervals_are_the_cli_static_csv(tmp_path):
    s = slewcal.Scenario.from_toml(
        '[study]\ncalibrations = ["table_sequence"]\n[fixture]\nkind = "rate_table"\n'
    )
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    out = tmp_path / "sim"
    run_cli("simulate", str(path), "--calibration", "table_sequence", "--seed", "3", "--out", str(out))
    sim = slewcal.simulate(s, "table_sequence", seed=3)
    header, static = read_csv(out / "static.csv")
    assert sim["static_columns"] == header
    np.testing.assert_array_equal(sim["static_intervals"], static)
    np.testing.assert_array_equal(sim["imu"], read_csv(out / "imu.csv")[1])
    assert sim["fixes"].shape == (0, 4) and len(sim["static_intervals"]) > 0
    # The estimate on the static intervals given, and on those the detector finds.
    for given in (True, False):
        args = ["--static", str(out / "static.csv")] if given else []
        run = run_cli(
            "estimate", str(path), "--imu", str(out / "imu.csv"), *args,
            "--out", str(tmp_path / "est"), "--json", ok=(0, 3),
        )
        cli_estimate = json.loads(run.stdout)
        got = slewcal.estimate(
            s, sim["imu"], static_intervals=sim["static_intervals"] if given else None
        )["estimate"]
        assert cli_estimate.pop("imu_file") == str(out / "imu.csv")
        assert got.pop("imu_file") == "(array)"
        if given:
            assert cli_estimate.pop("static_source") == str(out / "static.csv")
            assert got.pop("static_source") == "(array)"
        else:
            assert got["static_source"] == "detector"
        assert got["zupts"] > 0
        assert got == cli_estimate


def test_montecarlo_is_the_cli_montecarlo(tmp_path):
    run = run_cli(
        "montecarlo", "--calibration", "baseball_stitch", "--runs", "3", "--seed", "5",
        "--out", str(tmp_path), "--json", ok=(0, 3),
    )
    calls = []
    got = slewcal.montecarlo(
        slewcal.Scenario.default(), "baseball_stitch", runs=3, seed=5, progress=calls.append
    )
    assert got == json.loads(run.stdout)
    assert got["runs"] == 3 and calls == [1, 2, 3]


def test_every_export_has_a_stub_and_a_docstring():
    import ast

    stub = ast.parse((Path(slewcal.__file__).parent / "__init__.pyi").read_text())
    stubbed = {
        n.name: n for n in stub.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))
    }
    for name in slewcal.__all__:
        if name == "__version__":
            continue
        assert name in stubbed, f"{name} has no stub"
        assert ast.get_docstring(stubbed[name]), f"{name}'s stub has no docstring"
        assert getattr(slewcal, name).__doc__, f"{name} has no docstring"


def test_numpy_integers_stay_integers_and_a_dict_is_refused():
    s = slewcal.Scenario.default()
    key = "centrifuge.fixes_per_revolution"
    assert isinstance(s[key], int)
    s[key] = np.int64(4)
    assert s[key] == 4 and isinstance(s[key], int)
    assert "fixes_per_revolution = 4\n" in s.to_toml()
    s["centrifuge.arm_length_m"] = np.float64(7.5)
    assert s["centrifuge.arm_length_m"] == 7.5
    s["study.calibrations"] = ("baseball_stitch",)
    assert s["study.calibrations"] == ["baseball_stitch"]
    with pytest.raises(ValueError, match=r"scenario key `study\.calibrations`.*not dict"):
        s["study.calibrations"] = {"baseball_stitch": 1}
    assert s["study.calibrations"] == ["baseball_stitch"]
    with pytest.raises(ValueError, match=r"scenario key `centrifuge\.arm_length_m`.*not set"):
        s["centrifuge.arm_length_m"] = {1.0}


def test_observe_simulate_and_estimate_count_their_units():
    s = slewcal.Scenario.default()
    ticks = []
    got = slewcal.observe(s, "baseball_stitch", progress=ticks.append)
    assert got == slewcal.observe(s, "baseball_stitch")
    # One tick per fix of the 30 s stitch: the rows of its fixes.
    sim = slewcal.simulate(s, "baseball_stitch", seed=7)
    n_fixes = sim["fixes"].shape[0]
    assert n_fixes == 74 and ticks == list(range(1, n_fixes + 1))

    ticks = []
    told = slewcal.simulate(s, "baseball_stitch", seed=7, progress=ticks.append)
    for key in ("imu", "fixes", "static_intervals", "slew", "reorientations"):
        np.testing.assert_array_equal(told[key], sim[key])
    assert told["truth"] == sim["truth"]
    # One tick per 100 IMU rows, the last block counted though shorter: 3001 rows, 31.
    rows = sim["imu"].shape[0]
    assert rows == 3001 and ticks == list(range(1, -(-rows // 100) + 1))

    ticks = []
    passes = 2
    est = slewcal.estimate(
        s, sim["imu"], fixes=sim["fixes"], calibration="baseball_stitch", passes=passes,
        progress=ticks.append,
    )
    assert est == slewcal.estimate(
        s, sim["imu"], fixes=sim["fixes"], calibration="baseball_stitch", passes=passes
    )
    # One tick per fix in each pass.
    assert ticks == list(range(1, passes * n_fixes + 1))


def test_an_exception_in_progress_stops_observe_simulate_and_estimate():
    s = slewcal.Scenario.default()
    sim = slewcal.simulate(s, "baseball_stitch", seed=7)
    runs = {
        "observe": lambda p: slewcal.observe(s, "baseball_stitch", progress=p),
        "simulate": lambda p: slewcal.simulate(s, "baseball_stitch", seed=7, progress=p),
        "estimate": lambda p: slewcal.estimate(
            s, sim["imu"], fixes=sim["fixes"], calibration="baseball_stitch", progress=p
        ),
    }
    for name, run in runs.items():
        seen = []

        def stop(n):
            seen.append(n)
            if n == 3:
                raise RuntimeError(f"{name} stopped")

        with pytest.raises(RuntimeError, match=f"{name} stopped"):
            run(stop)
        # Never called after its exception; the library stops at that unit (counted in Rust:
        # prop_a_break_stops_the_observed_run_at_its_fix and
        # prop_a_break_stops_the_simulation_and_the_estimate_at_their_unit).
        assert seen == [1, 2, 3], name


def test_ctrl_c_stops_observe_simulate_and_estimate():
    s = slewcal.Scenario.default()
    sim = slewcal.simulate(s, "baseball_stitch", seed=7)
    n_fixes = sim["fixes"].shape[0]
    runs = {
        "observe": (lambda p: slewcal.observe(s, "baseball_stitch", progress=p), n_fixes),
        "simulate": (
            lambda p: slewcal.simulate(s, "baseball_stitch", seed=7, progress=p),
            -(-sim["imu"].shape[0] // 100),
        ),
        "estimate": (
            lambda p: slewcal.estimate(
                s, sim["imu"], fixes=sim["fixes"], calibration="baseball_stitch", progress=p
            ),
            n_fixes,
        ),
    }
    for name, (run, units) in runs.items():
        with ctrl_c_at(2) as (progress, ticks):
            with pytest.raises(KeyboardInterrupt):
                run(progress)
        # Each of these ticks from one thread (the library call's).
        assert_stopped_soon_after(ticks, 2, 1, units)


def test_an_unaligned_array_is_read_as_its_values():
    # A view of a buffer at an odd offset (as arrays come back from other processes): its
    # values are read (copied to aligned memory), never sliced where they lie.
    s = slewcal.Scenario.default()
    sim = slewcal.simulate(s, "baseball_stitch", seed=7)
    imu = sim["imu"]
    buf = bytearray(imu.nbytes + 1)
    odd = np.frombuffer(buf, dtype=np.float64, offset=1, count=imu.size).reshape(imu.shape)
    odd[:] = imu
    assert not odd.flags.aligned
    want = slewcal.allan(imu)
    got = slewcal.allan(odd)
    np.testing.assert_array_equal(got["adev"], want["adev"])
