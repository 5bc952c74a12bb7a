from typing import Any, Callable, Optional, TypedDict, Union
import concurrent.futures
import os

import numpy as np
import numpy.typing as npt

__version__: str

class Scenario:
    """A scenario: every key of `slewcal scenario`, validated."""

    @staticmethod
    def default() -> "Scenario":
        """The embedded thesis default."""
    @staticmethod
    def from_toml(text: str) -> "Scenario":
        """Parse and validate TOML; ValueError names the key, line and allowed range."""
    @staticmethod
    def from_file(path: "str | os.PathLike[str]") -> "Scenario":
        """Read a scenario file (files it names relative to it)."""
    def to_toml(self) -> str:
        """The scenario as TOML (every key)."""
    def __getitem__(self, key: str) -> Any:
        """`s["centrifuge.arm_length_m"]`; KeyError for an unknown key."""
    def __setitem__(self, key: str, value: Any) -> None:
        """Set and validate a key; ValueError names the key and the allowed range."""

class Study:
    """What `run_study` returns."""

    @property
    def summary(self) -> dict[str, Any]:
        """summary.json's content."""
    @property
    def states(self) -> list[str]:
        """State names: the columns of `sigma`."""
    @property
    def units(self) -> list[str]:
        """The unit of every state."""
    def time_s(self, calibration: str, mission: Optional[str] = None) -> npt.NDArray[np.float64]:
        """Times (s) of a run's rows: t = 0 and every fix."""
    def sigma(self, calibration: str, mission: Optional[str] = None) -> npt.NDArray[np.float64]:
        """1σ of every state (time × state); `mission` picks a designed slew's run."""
    def index(self, mission: str, form: Optional[str] = None) -> npt.NDArray[np.float64]:
        """Mission index (m²), time × run (the runs of `index_columns(mission)`)."""
    def index_columns(self, mission: str) -> list[str]:
        """The calibration of every column of `index(mission)`."""

Progress = Optional[Callable[[int], Any]]
"""``progress(n)``: called with n = 1, 2, … after every unit of work (from worker threads,
one call at a time). An exception it raises, or the KeyboardInterrupt of Ctrl-C, stops the
run at its next unit and is raised; it is not called again after that."""

def run_study(scenario: Scenario, progress: Progress = None) -> Study:
    """Run every calibration the scenario lists and judge them by its missions
    (`slewcal study`); `progress` after every fix of every run."""

def mission(scenario: Scenario) -> list[dict[str, Any]]:
    """Solve and fly the scenario's missions (`slewcal mission --json`)."""

def design(
    scenario: Scenario,
    mission: Optional[str] = None,
    joint: bool = False,
    reorientations: int = 0,
    seed: Optional[int] = None,
    starts: Optional[int] = None,
    progress: Progress = None,
) -> dict[str, Any]:
    """Design one optimized slew (`slewcal design`): index_m2, design, slew (rows time_s,
    ω xyz rad/s), reorientations (rows time_s, rotation vector rad); `progress` after every
    design evaluation (the comparison runs after the design are not interrupted)."""

def observe(
    scenario: Scenario,
    calibration: str,
    mission: Optional[str] = None,
    progress: Progress = None,
) -> dict[str, Any]:
    """Prior-free and information analysis of one calibration (`slewcal observe --json`);
    `progress` after every fix of its covariance run."""

class Simulation(TypedDict):
    imu: npt.NDArray[np.float64]
    imu_columns: list[str]
    imu_format: str
    fixes: npt.NDArray[np.float64]
    fixes_columns: list[str]
    static_intervals: npt.NDArray[np.float64]
    static_columns: list[str]
    truth: dict[str, Any]
    slew: npt.NDArray[np.float64]
    reorientations: npt.NDArray[np.float64]

def simulate(
    scenario: Scenario,
    calibration: str,
    seed: int = 1,
    mission: Optional[str] = None,
    zero_errors: bool = False,
    errors: Optional[dict[str, float]] = None,
    noise: bool = True,
    progress: Progress = None,
) -> Simulation:
    """Simulate a calibration on the nonlinear system (`slewcal simulate`): the IMU record
    (columns `imu_columns`, as imu.csv), the fixes (as fixes.csv), a rate table's static
    intervals (as static.csv), truth.json's content, a designed slew's rates and
    reorientations. `errors` injects these instrument errors (by state name, the others
    zero) instead of the prior's draw. `progress` after every 100 IMU samples and after the
    last one (ceil(rows / 100) calls; the covariance run that prepares the calibration is
    not counted)."""

class EstimateResult(TypedDict):
    estimate: dict[str, Any]
    calibration: dict[str, Any]

def estimate(
    scenario: Scenario,
    imu: Union[npt.ArrayLike, str, os.PathLike[str]],
    fixes: Optional[npt.ArrayLike] = None,
    static_intervals: Optional[npt.ArrayLike] = None,
    calibration: Optional[str] = None,
    mission: Optional[str] = None,
    imu_format: str = "rates",
    passes: int = 1,
    time_offset_s: float = 0.0,
    max_gap_s: float = 0.0,
    progress: Progress = None,
    pass_prior: str = "once",
    imu_options: Optional[dict[str, Any]] = None,
) -> EstimateResult:
    """Estimate every instrument error from recorded data (`slewcal estimate`): `imu` rows
    as imu.csv's in `imu_format` ("rates" or "increments"), or the path of an IMU log in any
    format `read_imu` reads (read with `imu_options`, a dict of `read_imu`'s keywords; raw
    counts also by the scenario's sensor.counts), `fixes` rows (time_s, x_m, y_m,
    z_m), `static_intervals` rows (start_s, end_s; on a rate table, else its detector).
    ValueError names the argument, row and column of bad data. Returns estimate.json's and
    calibration.json's content (`estimate["consistent"]` is False when the data do not fit
    the model). `progress` after every measurement update (fix or zero-velocity update) of
    every pass: passes × updates calls (the covariance run that prepares the calibration is
    not counted). `pass_prior` ("once" or "each") is `--pass-prior`: what the passes after the
    first do with the prior (counted once: the Bayesian estimate; restarted at each pass, as
    PSINS does: the data's own fit)."""

class ImuLog(TypedDict):
    imu: npt.NDArray[np.float64]
    imu_columns: list[str]
    imu_format: str
    read: dict[str, Any]

def read_imu(
    path: Union[str, os.PathLike[str]],
    format: Optional[str] = None,
    topic: Optional[str] = None,
    stamp: str = "header",
    time_zero: str = "stamp",
    counts: Optional[dict[str, float]] = None,
    imu_gyro: Optional[Union[str, os.PathLike[str]]] = None,
    max_gap_s: float = 0.0,
) -> ImuLog:
    """Read an IMU log as `slewcal estimate --imu` does: `format` "slewcal_csv", "euroc"
    (EuRoC / TUM-VI / Kalibr CSV), "mcap_ros2" (ROS 2 bag in MCAP), "rosbag1" (ROS 1 bag),
    "imu_tk" (two ASCII files of raw counts, `imu_gyro` the gyro's), detected by content
    when None; a bag's `topic` (its only IMU topic when None) and `stamp` ("header" or
    "log"); `time_zero` "stamp" (the file's stamps) or "first" (t = 0 at the first sample,
    exact to the ns); `counts` the scale and offset of raw counts (gyro_scale_rad_s,
    gyro_offset_counts, accel_scale_m_s2, accel_offset_counts). Returns the rows (time_s,
    gyro xyz, accel xyz) and the read report (duplicates_dropped, file_format, gaps).
    ValueError names the file and the line or message of bad data."""

def montecarlo(
    scenario: Scenario,
    calibration: str,
    runs: int = 50,
    seed: int = 1,
    mission: Optional[str] = None,
    passes: int = 1,
    progress: Progress = None,
    executor: Optional[concurrent.futures.Executor] = None,
    *,
    block_runs: Optional[int] = None,
    threads_per_task: int = 1,
    pass_prior: str = "once",
) -> dict[str, Any]:
    """Simulate and estimate `runs` times against the covariance analysis (`slewcal
    montecarlo`): montecarlo_<calibration>.json's content; `progress` after every run. With
    an `executor` (any concurrent.futures.Executor: ProcessPoolExecutor, Dask's
    client.get_executor(), Ray's RayExecutor) the runs go out in blocks of `block_runs`, one
    task each; run k draws from the stream (seed, k) wherever it runs, so the result is the
    local one bit for bit. A lost block raises RuntimeError naming its runs."""

def allan(
    imu: Union[npt.ArrayLike, str, os.PathLike[str]],
    imu_format: str = "rates",
    progress: Progress = None,
    imu_options: Optional[dict[str, Any]] = None,
) -> dict[str, Any]:
    """The overlapping Allan deviation of a record at rest (`slewcal allan`): allan.json's
    content, with `tau_s` (n_τ,) and `adev`, `lower`, `upper` (n_τ, 6: gyro xyz, accel xyz)
    as numpy arrays. `imu` has an IMU file's columns in `imu_format`, or is the path of an IMU
    log in any format `read_imu` reads (read with `imu_options`, a dict of `read_imu`'s
    keywords but max_gap_s); a gap, a NaN, a saturated channel or fewer than 100 rows is a
    ValueError naming the row (or line, or message), column or length. `progress` after every
    65 536 rows and 16 384 phase points of each channel."""

class SweepResult:
    """What `sweep` returns: numpy arrays and their names."""

    @property
    def keys(self) -> list[str]:
        """The varied keys (the columns of `overrides`)."""
    @property
    def overrides(self) -> npt.NDArray[np.object_]:
        """Every point's value of each key (points × keys)."""
    @property
    def columns(self) -> list[str]:
        """The result columns (of `values`), as sweep.csv names them."""
    @property
    def values(self) -> npt.NDArray[np.float64]:
        """Every point's value of each column (points × columns; NaN where none)."""
    @property
    def errors(self) -> list[Optional[str]]:
        """Every point's error (None where it ran)."""
    @property
    def failed(self) -> list[int]:
        """The points that failed."""
    @property
    def best(self) -> Optional[dict[str, Any]]:
        """The point of the smallest index (sweep.json's `best`)."""
    @property
    def report(self) -> dict[str, Any]:
        """sweep.json's content."""
    def to_csv(self) -> str:
        """sweep.csv's text, as `slewcal sweep` writes it."""
    def to_json(self) -> str:
        """sweep.json's text, as `slewcal sweep` writes it."""
    def to_pandas(self) -> Any:
        """A pandas DataFrame of the keys, `error` and the columns (needs pandas)."""
    def __len__(self) -> int: ...

def sweep(
    scenario: Scenario,
    grid: "dict[str, Any] | list[dict[str, Any]]",
    what: str = "study",
    executor: Optional[concurrent.futures.Executor] = None,
    *,
    calibration: Optional[str] = None,
    mission: Optional[str] = None,
    runs: int = 50,
    seed: int = 1,
    passes: int = 1,
    threads_per_task: int = 1,
    progress: Progress = None,
) -> SweepResult:
    """Run `what` ("study", "design", "montecarlo") at every point of `grid` (`slewcal
    sweep`): a dict {key: values} is a Cartesian grid (values a list or "V1,V2,…" or
    "LO:HI:N[:log]"), a list of dicts one point each. Keys are checked before anything runs
    (ValueError naming the point, key and range). With an `executor` each point is one task;
    else the points run here on every core. A failed point is recorded, the others go on."""
