//! Command-line arguments.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// Design and judge IMU calibration maneuvers on a centrifuge (covariance analysis of the
/// 33-state error model of Becker 2005).
#[derive(Debug, Parser)]
#[command(name = "slewcal", version, about)]
pub struct Cli {
    /// No progress bars on stderr (they are shown only when stderr is a terminal anyway).
    #[arg(long, global = true)]
    pub quiet: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the default scenario as TOML, with a comment on every key.
    Scenario {
        /// Print the scenario reference as a Markdown table instead.
        #[arg(long)]
        markdown: bool,
    },
    /// Solve and fly the scenario's mission; print the trajectory and the miss sensitivity to
    /// every instrument error.
    Mission {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// Print the missions as JSON instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// Run every calibration the scenario lists and compare them per instrument state and by
    /// the miss they leave on each mission.
    Study {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// Output directory for summary.json, the CSV files, figures/ and report.html.
        #[arg(long, default_value = "slewcal-out")]
        out: PathBuf,
        /// Print summary.json to stdout instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// Rebuild DIR/figures/ and DIR/report.html from the summary.json and CSV files that
    /// `slewcal study --out DIR` wrote.
    Report {
        /// A directory written by `slewcal study --out DIR`.
        dir: PathBuf,
    },
    /// Prior-free and information analysis of one calibration (thesis §4.1–4.2): the
    /// unobservable combinations, the weakest directions, eq. 4.11/4.15/4.21.
    Observe {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// The calibration to analyse.
        #[arg(long)]
        calibration: String,
        /// For a designed slew: the mission it is designed for (default: the first listed).
        #[arg(long)]
        mission: Option<String>,
        /// Print the analysis as JSON instead of the report.
        #[arg(long)]
        json: bool,
    },
    /// Orientation design of the baseball stitch (thesis §3.3): the constant orientation that
    /// minimizes the accelerometer errors' velocity variance along a mission covector, the
    /// eigenvalue bound, and covariance runs of the original and the reoriented stitch.
    Orient {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// Mission whose covector gives λ; default the first of the scenario's study.missions.
        #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(slewcal::scenario::mission_names()))]
        mission: Option<String>,
        /// Which covector of the mission gives λ (its velocity part at launch).
        #[arg(long, default_value = "downrange", value_parser = ["downrange", "crossrange"])]
        covector: String,
        /// Print the design as JSON instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// Design one optimized slew (the calibration `optimized_slew`) and compare it with its
    /// class's floor and every thesis maneuver for the same missions; writes
    /// slew_optimized_slew_<mission>.csv (`joint` for a joint design). On a rate-table
    /// scenario, design the table's sequence under [table_design] instead and write
    /// table_design.toml.
    Design {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// The mission to design for (default: the first of study.missions).
        #[arg(long, conflicts_with = "joint")]
        mission: Option<String>,
        /// One slew for every mission in study.missions (Σ_m ln index_m).
        #[arg(long)]
        joint: bool,
        /// Ideal (known, instantaneous) reorientations the slew makes, their rotations
        /// designed (0: flown motion only). Not for a rate-table scenario.
        #[arg(long, default_value_t = 0)]
        reorientations: usize,
        /// Seed of the random starts (default: optimized_slew.seed, or table_design.seed on a
        /// rate table).
        #[arg(long)]
        seed: Option<u64>,
        /// Random starts besides the greedy slew, the baseball stitch and the six-position
        /// dwell (default: optimized_slew.random_starts), or besides rate_table.rotations on a rate table
        /// (default: table_design.random_starts).
        #[arg(long)]
        starts: Option<usize>,
        /// Output directory for the slew file (or table_design.toml).
        #[arg(long, default_value = "slewcal-out")]
        out: PathBuf,
        /// Print the comparison as JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Simulate a calibration on the nonlinear system and write its recorded data: imu.csv,
    /// fixes.csv (where the fixture has position fixes), static.csv (where it has zero-velocity
    /// updates: the static intervals), truth.json (the injected instrument errors) and
    /// scenario.toml (the scenario `estimate` needs; a designed slew is written as a replay of
    /// slew.csv).
    Simulate {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// The calibration to simulate.
        #[arg(long)]
        calibration: String,
        /// For a designed slew: the mission it is designed for (default: the first listed).
        #[arg(long)]
        mission: Option<String>,
        /// Seed of the instrument errors and the noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output directory.
        #[arg(long, default_value = "slewcal-out")]
        out: PathBuf,
        /// No instrument errors (all zero) instead of a draw from the prior.
        #[arg(long, conflicts_with = "errors")]
        zero_errors: bool,
        /// Inject these instrument errors instead of a draw from the prior: a TOML file of
        /// `state = value` in SI units (states it leaves out are zero), e.g.
        /// examples/psins_19_position_errors.toml.
        #[arg(long, value_name = "FILE")]
        errors: Option<PathBuf>,
        /// No white noise on the readings and the fixes.
        #[arg(long)]
        no_noise: bool,
    },
    /// Estimate every instrument error, with its 1σ, from recorded data: strapdown navigation
    /// and a closed-loop error-state Kalman filter on the position fixes and, on a rate table,
    /// zero-velocity updates in the static intervals. Writes estimate.json; exits 3 (results
    /// written, flagged) if the estimate fails its consistency tests.
    Estimate {
        /// Scenario file (TOML) describing the fixture and the nominal platform attitude; the
        /// embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// IMU file: slewcal's CSV, rates (time_s, gyro_*_rad_s, accel_*_m_s2) or increments
        /// (time_s, dtheta_*_rad, dv_*_m_s); an EuRoC / TUM-VI / Kalibr CSV; a ROS 2 bag in MCAP;
        /// a ROS 1 bag; imu_tk's accelerometer file (with --imu-gyro). See --format.
        #[arg(long)]
        imu: PathBuf,
        /// Fixes CSV: time_s, x_m, y_m, z_m (ECEF reference position of the IMU); optional on
        /// a fixture with zero-velocity updates.
        #[arg(long)]
        fixes: Option<PathBuf>,
        /// Static intervals CSV (start_s, end_s) for the zero-velocity updates, at the
        /// scenario's rate_table.zupt_rate_hz; without it, on a rate table, the static detector
        /// finds them (rate_table.detector_window_s, rate_table.detector_rate_limit_rad_s).
        #[arg(long = "static", value_name = "FILE")]
        static_intervals: Option<PathBuf>,
        #[command(flatten)]
        passes: crate::input::PassArgs,
        /// The calibration profile the platform flew (default: the scenario's first).
        #[arg(long)]
        calibration: Option<String>,
        /// For a designed slew: the mission it is designed for (default: the first listed).
        #[arg(long)]
        mission: Option<String>,
        /// The recording's time stamp (s) of the profile's t = 0: subtracted from every IMU
        /// and fix time, so that data stamped by another clock line up with the profile.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        time_offset_s: f64,
        #[command(flatten)]
        imu_args: crate::input::ImuFileArgs,
        /// The noise measured by `slewcal allan` (its allan.json): its [noise] section replaces
        /// the scenario's, for the filter's Q (white noise) and the consistency tests.
        #[arg(long, value_name = "ALLAN_JSON")]
        noise: Option<PathBuf>,
        /// How to estimate: `filter` (strapdown navigation and the Kalman filter on the
        /// references) or `batch` (a hand-held record, fixture.kind = "handheld": imu_tk's two
        /// costs by Levenberg–Marquardt, with a Gauss–Newton 1σ; writes imu_tk's .calib files
        /// too).
        #[arg(long, value_enum, default_value_t = EstimateMethod::Filter)]
        method: EstimateMethod,
        /// Output directory for estimate.json.
        #[arg(long, default_value = "slewcal-out")]
        out: PathBuf,
        /// Print estimate.json to stdout instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Apply a calibration (the calibration.json `estimate` writes) to recorded IMU data:
    /// per triad u = M (ũ − b − N(u)). Reads any IMU file `estimate` reads; writes the IMU CSV
    /// forms `simulate` writes (rates or increments; the output keeps the input's form and
    /// times).
    Compensate {
        /// The calibration file (calibration.json).
        #[arg(long, value_name = "FILE")]
        calibration: PathBuf,
        /// IMU file, in any of the formats `estimate --imu` reads (see --format).
        #[arg(long, value_name = "FILE")]
        imu: PathBuf,
        /// The compensated IMU CSV to write.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        #[command(flatten)]
        imu_args: crate::input::ImuFileArgs,
    },
    /// The noise of a record at rest: the overlapping Allan deviation of the six channels
    /// (τ from one sample to a ninth of the record, 10 points per decade, each with its 68.3 %
    /// interval from its EDF) and the IEEE Std 952 terms Q, N, B, K, R, by a weighted
    /// nonnegative least-squares fit of the whole curve (reported) and by slope lines. Writes
    /// allan.json, allan.csv, allan.svg/.png, noise.toml (a [noise] section) and imu.yaml
    /// (Kalibr's noise model). A record with a gap, a value that is not a number, a saturated
    /// channel or fewer than 100 samples is refused (exit 2).
    Allan {
        /// The IMU file recorded at rest, in any of the formats `estimate --imu` reads (see
        /// --format): slewcal's CSV of rates (time_s, gyro_*_rad_s, accel_*_m_s2) or increments
        /// (time_s, dtheta_*_rad, dv_*_m_s) streams; the others are read whole first.
        #[arg(required_unless_present = "imu", conflicts_with = "imu")]
        imu_file: Option<PathBuf>,
        /// The IMU file, as `estimate --imu` names it (the same as IMU_FILE).
        #[arg(long, value_name = "FILE")]
        imu: Option<PathBuf>,
        #[command(flatten)]
        imu_args: crate::input::ImuFileArgs,
        /// Output directory.
        #[arg(long, default_value = "slewcal-out")]
        out: PathBuf,
    },
    /// Monte Carlo of one calibration on the nonlinear system: each run draws a truth,
    /// simulates, estimates; compares the sample errors and mission misses with the covariance
    /// analysis. Writes montecarlo_<calibration>.json; exits 3 if the mean NEES is outside its
    /// χ² 99 % interval.
    Montecarlo {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// The calibration to run.
        #[arg(long)]
        calibration: String,
        /// For a designed slew: the mission it is designed for (default: the first listed).
        #[arg(long)]
        mission: Option<String>,
        /// Number of runs, at least 1.
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
        runs: u64,
        /// Seed; run k draws from the stream (seed, k), whatever the number of threads.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Passes of each run's estimate, as `estimate`'s.
        #[command(flatten)]
        passes: crate::input::PassArgs,
        /// Output directory for montecarlo_<calibration>.json.
        #[arg(long, default_value = "slewcal-out")]
        out: PathBuf,
        /// Print the JSON to stdout instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// Run one job (a study, a design, a Monte Carlo) at every point of a grid of scenario
    /// overrides, in parallel: the Cartesian grid of the --vary keys (the first slowest), or one
    /// point per row of --points. Every key is checked against its declared range before
    /// anything runs. Writes sweep.csv (one row per point: its overrides, then per calibration
    /// and mission index_m2, sigma_dr_m, sigma_cr_m, cep_m, and per state the final 1σ; kept up
    /// to date while the sweep runs, so --resume can go on from it), figures/, report.html and,
    /// last, sweep.json. A failed point is recorded with its error and the others go on; exits
    /// 3 if any point failed.
    Sweep {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// A varied key and its values: KEY=V1,V2,… (TOML values) or KEY=LO:HI:N[:log] (N values
        /// from LO to HI, evenly spaced, or evenly in log10). Repeat it for a grid.
        #[arg(
            long = "vary",
            value_name = "KEY=VALUES",
            required_unless_present = "points"
        )]
        vary: Vec<String>,
        /// One point per row instead: a CSV whose header names the keys (section.key).
        #[arg(long, value_name = "FILE", conflicts_with = "vary")]
        points: Option<PathBuf>,
        /// The job run at each point.
        #[arg(long, default_value = "study", value_parser = ["study", "design", "montecarlo"])]
        what: String,
        /// The Monte Carlo's calibration (default: the scenario's first).
        #[arg(long)]
        calibration: Option<String>,
        /// The mission a designed slew is designed for (default: the first listed).
        #[arg(long)]
        mission: Option<String>,
        /// Monte Carlo runs per point.
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
        runs: u64,
        /// Monte Carlo seed; run k of every point draws from the stream (seed, k).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Passes of each Monte Carlo run's estimate.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=100))]
        passes: u64,
        /// Output directory for sweep.csv, sweep.json, figures/ and report.html.
        #[arg(long, default_value = "slewcal-out")]
        out: PathBuf,
        /// Go on with an interrupted sweep of the same scenario, job and points: skip the
        /// points whose results are in DIR/sweep.csv.
        #[arg(long)]
        resume: bool,
        /// Print sweep.json to stdout instead of the table.
        #[arg(long)]
        json: bool,
    },
}

/// How `estimate` fits the record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EstimateMethod {
    /// Strapdown navigation and the closed-loop Kalman filter on the references.
    Filter,
    /// imu_tk's two costs on a hand-held record, by Levenberg–Marquardt.
    Batch,
}
