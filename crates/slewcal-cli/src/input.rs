//! What the binary reads from the paths it is given: the scenario file (or the embedded
//! default), through the library's `Scenario::from_file`; and recorded IMU data (with fixes,
//! for `estimate`), through the library's `load_recorded` and `read_imu_file`, with the
//! options every command that reads an IMU log shares ([`ImuFileArgs`]: the format, a bag's
//! topic and stamp, the time zero, raw counts, imu_tk's gyro file, and [`ImuGapArgs`]).

use crate::error::{bad_arg, CliError};
use slewcal::scenario::{Scenario, SensorSection};
use slewcal::sim::files::{load_recorded, RecordedFile, RecordedFileError};
use slewcal::sim::imu_file::{
    format_names, read_imu_file, ImuFileError, ImuFileOptions, StampSource,
};
use slewcal::sim::recorded::{
    CountsScale, ImuReadOptions, ImuReadReport, ImuRecord, RecordedData, TimeZero,
};
use std::path::{Path, PathBuf};

/// Which stamp of a bag's message is the sample's time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum StampArg {
    /// The message header's stamp (when the IMU sampled).
    #[default]
    Header,
    /// The recorder's log time (MCAP log_time, a ROS 1 record's time).
    Log,
}

/// Where t = 0 of the IMU samples lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum TimeZeroArg {
    /// The file's stamps as they are (ns stamps divided by 1e9: Unix time for a bag).
    #[default]
    Stamp,
    /// t = 0 at the first IMU sample (the stamps less the first's, exact to the ns).
    First,
}

/// How an IMU log is read: one declaration for every command that reads one (`estimate`,
/// `compensate`, `allan`; flattened with `#[command(flatten)]`). [`ImuFileArgs::read`] reads a path
/// with them.
#[derive(Debug, Clone, clap::Args)]
pub struct ImuFileArgs {
    /// The IMU file's format: slewcal_csv, euroc (EuRoC / TUM-VI / Kalibr CSV), mcap_ros2 (ROS 2
    /// bag in MCAP), rosbag1 (ROS 1 bag), imu_tk (two ASCII files of raw counts); detected by
    /// content when omitted.
    #[arg(long, value_name = "FORMAT", value_parser = clap::builder::PossibleValuesParser::new(format_names()))]
    pub format: Option<String>,
    /// A bag's topic of IMU messages; by default the bag's only topic of sensor_msgs Imu.
    #[arg(long, value_name = "TOPIC")]
    pub topic: Option<String>,
    /// A bag's sample time: the message header's stamp, or the recorder's log time.
    #[arg(long, value_enum, default_value_t = StampArg::Header)]
    pub stamp: StampArg,
    /// Where t = 0 of the IMU samples lies: at the stamps' zero (Unix time in a bag), or at
    /// the first sample; --time-offset-s then shifts from there.
    #[arg(long = "time-zero", value_enum, default_value_t = TimeZeroArg::Stamp)]
    pub time_zero: TimeZeroArg,
    /// The IMU file holds raw counts: reading = scale × (count − offset), with
    /// SPEC = gyro_scale_rad_s=S,gyro_offset_counts=O,accel_scale_m_s2=S,accel_offset_counts=O
    /// (any of them; the others from the scenario's [sensor] keys). Without it, the scenario's
    /// sensor.counts = true does the same.
    #[arg(long, value_name = "SPEC")]
    pub counts: Option<String>,
    /// imu_tk's gyro file; --imu is then imu_tk's accelerometer file (the same time stamps,
    /// line by line).
    #[arg(long = "imu-gyro", value_name = "FILE")]
    pub imu_gyro: Option<PathBuf>,
    #[command(flatten)]
    pub gaps: ImuGapArgs,
}

impl ImuFileArgs {
    /// The library's options, with raw counts from `--counts` or from `sensor` (the scenario's
    /// `[sensor]` keys; `SensorSection::default()` for a command without a scenario).
    pub fn options(&self, sensor: &SensorSection) -> Result<ImuFileOptions, CliError> {
        let counts = match &self.counts {
            Some(spec) => Some(counts_spec(spec, sensor)?),
            None if sensor.counts => Some(
                sensor
                    .counts_scale()
                    .map_err(|e| bad_arg(&format!("sensor.{}", e.name), &e.value, &e.allowed))?,
            ),
            None => None,
        };
        Ok(ImuFileOptions {
            format: self.format.clone(),
            topic: self.topic.clone(),
            stamp: match self.stamp {
                StampArg::Header => StampSource::Header,
                StampArg::Log => StampSource::Log,
            },
            time_zero: match self.time_zero {
                TimeZeroArg::Stamp => TimeZero::Stamp,
                TimeZeroArg::First => TimeZero::FirstSample,
            },
            counts,
            gyro_file: self.imu_gyro.clone(),
            read: self.gaps.options()?,
        })
    }

    /// The IMU samples of `path` read with these options (see [`ImuFileArgs::options`]), and
    /// what reading found; a file that cannot be used is exit 2 naming it and the line or
    /// message.
    pub fn read(
        &self,
        path: &Path,
        sensor: &SensorSection,
    ) -> Result<(ImuRecord, ImuReadReport), CliError> {
        let options = self.options(sensor)?;
        read_imu_file(path, &options).map_err(|e| imu_file_error(e, &options.read))
    }
}

/// `--counts SPEC`: `key=value` pairs, the keys `sensor`'s, the others from `sensor`.
fn counts_spec(spec: &str, sensor: &SensorSection) -> Result<CountsScale, CliError> {
    const KEYS: &str =
        "gyro_scale_rad_s, gyro_offset_counts, accel_scale_m_s2, accel_offset_counts";
    let mut s = sensor.clone();
    for pair in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let bad = || {
            bad_arg(
                "--counts",
                spec,
                &format!(
                    "key=value pairs separated by commas, the keys {KEYS}, each value a number"
                ),
            )
        };
        let (key, value) = pair.split_once('=').ok_or_else(bad)?;
        let value: f64 = value.trim().parse().map_err(|_| bad())?;
        match key.trim() {
            "gyro_scale_rad_s" => s.gyro_scale_rad_s = value,
            "gyro_offset_counts" => s.gyro_offset_counts = value,
            "accel_scale_m_s2" => s.accel_scale_m_s2 = value,
            "accel_offset_counts" => s.accel_offset_counts = value,
            _ => return Err(bad()),
        }
    }
    s.counts_scale()
        .map_err(|e| bad_arg("--counts", spec, &e.allowed))
}

/// An IMU log's error in the terms of the command line: the option it needs or refuses named
/// by its flag, a gap saying how to bridge it.
pub fn imu_file_error(e: ImuFileError, options: &ImuReadOptions) -> CliError {
    match e {
        ImuFileError::Data { path, source } if source.is_gap() && options.max_gap_s() == 0.0 => {
            CliError::DataFileHint {
                path,
                source,
                hint: "--max-gap-s SECONDS accepts gaps up to SECONDS".into(),
            }
        }
        e @ ImuFileError::Log { .. } if e.is_gap() && options.max_gap_s() == 0.0 => {
            CliError::ImuFile {
                error: e,
                hint: "; --max-gap-s SECONDS accepts gaps up to SECONDS".into(),
            }
        }
        e => imu_file_option_error(e),
    }
}

/// An IMU log's error in the terms of the command line, without a hint on gaps (for a
/// command that bridges none): an option it needs or refuses named by its flag.
pub fn imu_file_option_error(e: ImuFileError) -> CliError {
    let flag = |option: &str| match option {
        "format" => "--format",
        "topic" => "--topic",
        "stamp" => "--stamp",
        "counts" => "--counts SPEC (or sensor.counts = true in the scenario)",
        "gyro_file" => "--imu-gyro",
        "max_gap_s" => "--max-gap-s",
        _ => "",
    };
    match e {
        ImuFileError::Read { path, source } => CliError::ReadData { path, source },
        ImuFileError::Data { path, source } => CliError::DataFile { path, source },
        ImuFileError::Option {
            path,
            option,
            message,
        } => CliError::ImuFile {
            hint: format!(" ({})", flag(option)),
            error: ImuFileError::Option {
                path,
                option,
                message,
            },
        },
        e => CliError::ImuFile {
            error: e,
            hint: String::new(),
        },
    }
}

/// How an estimate passes over its record: one declaration for `estimate` and `montecarlo`.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct PassArgs {
    /// Passes over the record: each compensates with the previous pass's estimate and
    /// estimates what is left (for errors too large for one linearization).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=100))]
    pub passes: u64,
    /// What the passes after the first do with the prior N(0, P₀): `once` counts it once (the
    /// Bayesian estimate, which keeps the prior's pull on weakly observed errors); `each`
    /// restarts every pass from P₀ about the last estimate, as PSINS's sysclbt does, so the
    /// passes converge to the data's own fit (on a noise-free record, to the true errors).
    #[arg(long, value_enum, default_value_t = PassPriorArg::Once)]
    pub pass_prior: PassPriorArg,
}

/// `--pass-prior`'s values ([`slewcal::sim::estimate::PassPrior`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PassPriorArg {
    Once,
    Each,
}

impl PassArgs {
    /// The passes (the flag's range makes the count exact).
    pub fn count(&self) -> usize {
        self.passes as usize
    }

    /// The library's pass prior.
    pub fn prior(&self) -> slewcal::sim::estimate::PassPrior {
        match self.pass_prior {
            PassPriorArg::Once => slewcal::sim::estimate::PassPrior::Once,
            PassPriorArg::Each => slewcal::sim::estimate::PassPrior::Each,
        }
    }
}

/// How an IMU file's gaps are read: one declaration for every command that reads one.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct ImuGapArgs {
    /// Accept gaps in the IMU samples (intervals longer than 1.5 median intervals, e.g.
    /// dropped samples) up to this length in seconds; `estimate` integrates across them and
    /// prints the number bridged (and writes it to estimate.json). 0: every gap is an error
    /// (`allan` takes only 0: the Allan deviation needs evenly spaced samples).
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    pub max_gap_s: f64,
}

impl ImuGapArgs {
    /// The reader's options, or the flag's error (exit 2).
    pub fn options(&self) -> Result<ImuReadOptions, CliError> {
        ImuReadOptions::bridging(self.max_gap_s).map_err(|e| {
            bad_arg(
                "--max-gap-s",
                &e.value,
                &format!(
                    "0 ≤ seconds ≤ {} (0: no gap is bridged)",
                    ImuReadOptions::MAX_GAP_LIMIT_S
                ),
            )
        })
    }
}

/// The recorded-data set of an IMU file and, if given, a fixes file ([`load_recorded`]),
/// with the library's errors in the terms of the command line (a gap says how to bridge it).
pub fn load_data(
    imu: &Path,
    fixes: Option<&Path>,
    options: &ImuFileOptions,
) -> Result<(RecordedData, ImuReadReport), CliError> {
    load_recorded(imu, fixes, options).map_err(|e| data_file_error(e, &options.read))
}

/// A data file's error in the terms of the command line.
pub fn data_file_error(e: RecordedFileError, options: &ImuReadOptions) -> CliError {
    match e {
        RecordedFileError::Imu(e) => imu_file_error(e, options),
        RecordedFileError::Read { path, source, .. } => CliError::ReadData { path, source },
        RecordedFileError::Data {
            path,
            file: RecordedFile::Imu,
            source,
        } if source.is_gap() && options.max_gap_s() == 0.0 => CliError::DataFileHint {
            path,
            source,
            hint: "--max-gap-s SECONDS accepts gaps up to SECONDS".into(),
        },
        RecordedFileError::Data { path, source, .. } => CliError::DataFile { path, source },
    }
}

/// The scenario from a file, or the embedded default; with a label saying which.
pub fn load_scenario(path: Option<&Path>) -> Result<(Scenario, String), CliError> {
    match path {
        None => Ok((Scenario::default(), "embedded default".to_string())),
        Some(p) => Ok((
            Scenario::from_file(p).map_err(CliError::ScenarioFile)?,
            p.display().to_string(),
        )),
    }
}

/// The `[noise]` section measured by `slewcal allan` (its allan.json), for `estimate --noise`;
/// a file that cannot be read or is not an allan.json is exit 2, naming it.
pub fn load_measured_noise(
    path: &Path,
) -> Result<slewcal::scenario::sections::NoiseSection, CliError> {
    let text = std::fs::read_to_string(path).map_err(|source| CliError::ReadData {
        path: path.to_path_buf(),
        source,
    })?;
    let report: slewcal::noise::AllanReport = serde_json::from_str(&text).map_err(|e| {
        bad_arg(
            "--noise",
            &path.display().to_string(),
            &format!("the allan.json `slewcal allan` writes ({e})"),
        )
    })?;
    Ok(report.noise_section())
}
