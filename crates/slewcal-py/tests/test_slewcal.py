"""The Python package against the command line: the same numbers, from the same library.

The CLI is found as $SLEWCAL_CLI, else `slewcal` on PATH, else the workspace's
target/{release,debug}/slewcal (built by `cargo build -p slewcal-cli`).
"""

import csv
import json
import os
import shutil
import subprocess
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


def test_progress_callback_is_called_and_can_stop_the_run():
    s = slewcal.Scenario.default()
    s["study.calibrations"] = ["baseball_stitch"]
    calls = []
    slewcal.run_study(s, progress=calls.append)
    assert calls and calls == list(range(1, len(calls) + 1))

    def stop(n):
        raise RuntimeError(f"stopped at {n}")

    with pytest.raises(RuntimeError, match="stopped at 1"):
        slewcal.run_study(s, progress=stop)


def test_readme_python_session_runs():
    text = (ROOT / "README.md").read_text()
    session = text.split("```python\n", 1)[1].split("```", 1)[0]
    namespace = {}
    exec(compile(session, "README.md", "exec"), namespace)
    assert namespace["d"]["slew"].shape[1] == 4
    assert namespace["sigma"].shape[1] == len(namespace["study"].states)
