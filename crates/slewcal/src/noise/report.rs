//! The Allan analysis of a record and what it writes: `allan.json` ([`AllanReport`], schema in
//! `docs/schemas/allan.schema.json`), `allan.csv` ([`allan_csv`]), the `[noise]` snippet
//! ([`noise_toml`]) and Kalibr's `imu.yaml` ([`kalibr_yaml`]). The numbers come from
//! [`super::adev`] and [`super::terms`]; this module only arranges them. No equations but the
//! unit conversions named below.

use super::adev::{
    allan_variance, averaging_factors, confidence_interval, second_difference_sums, sum_units,
    CONFIDENCE,
};
use super::record::{RestRecord, CHANNELS};
use super::terms::{channel_terms, ChannelTerms};
use crate::progress::{Cancelled, ControlFlow};
use crate::scenario::sections::NoiseSection;
use crate::sim::recorded::ImuFormat;
use serde::{Deserialize, Serialize};

/// The analysis's JSON file.
pub const ALLAN_JSON: &str = "allan.json";
/// The curves as CSV.
pub const ALLAN_CSV: &str = "allan.csv";
/// The `[noise]` snippet.
pub const NOISE_TOML: &str = "noise.toml";
/// Kalibr's noise file.
pub const ALLAN_KALIBR_YAML: &str = "imu.yaml";

/// Which reading is reported, and why (the module doc of [`super::terms`]).
pub const REPORTED: &str = "fit: each term's value is that of the weighted nonnegative \
    least-squares fit of the whole curve (terms.*.value, with its 1σ); the slope-line reading \
    (terms.*.line) is biased high wherever another term adds to the curve (the flat minimum \
    beside the white noise and the random walk, τ = 1 s beside quantization or a bias bump), \
    and is kept as the IEEE Std 952 reading and an upper bound";

/// The units of one channel's curve and terms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct TermUnits {
    /// σ and the bias instability B.
    pub adev: String,
    pub quantization: String,
    pub white: String,
    pub rate_random_walk: String,
    pub rate_ramp: String,
}

impl TermUnits {
    fn of(channel: usize) -> TermUnits {
        let (u, q) = if channel < 3 {
            ("rad/s", "rad")
        } else {
            ("m/s²", "m/s")
        };
        TermUnits {
            adev: u.into(),
            quantization: q.into(),
            white: format!("{q}/√s"),
            rate_random_walk: format!("{u}/√s"),
            rate_ramp: format!("{u}/s"),
        }
    }
}

/// One channel's curve and terms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ChannelAllan {
    /// `gyro_x` … `accel_z`.
    pub channel: String,
    pub units: TermUnits,
    /// The overlapping Allan deviation at each τ.
    pub adev: Vec<f64>,
    /// Its confidence interval (probability [`AllanReport::confidence`]).
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub terms: ChannelTerms,
}

/// The Allan curves and terms of a record.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanAnalysis {
    pub tau_s: Vec<f64>,
    pub averaging_factors: Vec<usize>,
    pub channels: Vec<ChannelAllan>,
}

/// Progress units of [`allan_analysis`] of `record`: one per [`super::adev::UNIT_POINTS`]
/// phase points of each channel.
pub fn analysis_units(record: &RestRecord) -> u64 {
    sum_units(record.phase_points(), 6)
}

/// The overlapping Allan deviation of the six channels of `record` on the τ grid, with each
/// point's interval and each channel's terms ([`super::terms`]). The channels run in parallel;
/// `on_unit` is told per [`analysis_units`] unit, and a `Break` stops the analysis.
pub fn allan_analysis(
    record: &RestRecord,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<AllanAnalysis, Cancelled> {
    use rayon::prelude::*;
    let n = record.phase_points();
    let ms = averaging_factors(n);
    let tau_s: Vec<f64> = ms.iter().map(|m| *m as f64 * record.tau0_s).collect();
    let sums: Vec<Vec<f64>> = record
        .phase
        .par_iter()
        .map(|x| second_difference_sums(x, &ms, on_unit))
        .collect::<Result<_, _>>()?;
    let channels = sums
        .into_par_iter()
        .enumerate()
        .map(|(c, s)| {
            let adev: Vec<f64> = s
                .iter()
                .zip(&ms)
                .map(|(s, m)| allan_variance(*s, *m, n, record.tau0_s, record.phase_scale()).sqrt())
                .collect();
            let (terms, ci) = channel_terms(&tau_s, &ms, n, &adev, |s, e| {
                confidence_interval(s, e, CONFIDENCE)
            });
            ChannelAllan {
                channel: CHANNELS[c].into(),
                units: TermUnits::of(c),
                lower: ci.iter().map(|c| c[0]).collect(),
                upper: ci.iter().map(|c| c[1]).collect(),
                adev,
                terms,
            }
        })
        .collect();
    Ok(AllanAnalysis {
        tau_s,
        averaging_factors: ms,
        channels,
    })
}

/// Kalibr's IMU noise model: continuous-time white-noise densities and bias random walks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct KalibrNoise {
    /// The accelerometers' N (m/s²/√Hz = m/s/√s).
    pub accelerometer_noise_density: f64,
    /// The accelerometers' K (m/s³/√Hz = m/s²/√s).
    pub accelerometer_random_walk: f64,
    /// The gyros' N (rad/s/√Hz = rad/√s).
    pub gyroscope_noise_density: f64,
    /// The gyros' K (rad/s²/√Hz = rad/s/√s).
    pub gyroscope_random_walk: f64,
    /// 1/τ₀ (Hz).
    pub update_rate: f64,
}

/// `allan.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct AllanReport {
    pub slewcal_version: String,
    /// The record analysed.
    pub imu_file: String,
    pub format: ImuFormat,
    pub samples: usize,
    /// τ₀, the mean sample interval (s).
    pub sample_interval_s: f64,
    pub duration_s: f64,
    /// The probability of each confidence interval.
    pub confidence: f64,
    /// Which reading the terms' values are, and why.
    pub reported: String,
    /// The τ grid (s): 10 points per decade from τ₀ to a ninth of the record.
    pub tau_s: Vec<f64>,
    pub averaging_factors: Vec<usize>,
    pub channels: Vec<ChannelAllan>,
    /// The `[noise]` section the terms give ([`AllanReport::noise_section`]).
    pub noise: NoiseSection,
    /// Kalibr's noise model ([`ALLAN_KALIBR_YAML`]).
    pub kalibr: KalibrNoise,
}

/// The largest of a triad's three values of `f`, and the channel it comes from.
fn largest(
    channels: &[ChannelAllan],
    triad: usize,
    f: impl Fn(&ChannelTerms) -> f64,
) -> (f64, usize) {
    (3 * triad..3 * triad + 3)
        .map(|c| (f(&channels[c].terms), c))
        .fold((0.0, 3 * triad), |a, b| if b.0 > a.0 { b } else { a })
}

impl AllanReport {
    pub fn new(imu_file: &str, record: &RestRecord, analysis: AllanAnalysis) -> AllanReport {
        let noise = noise_section(&analysis.channels);
        let ch = &analysis.channels;
        let kalibr = KalibrNoise {
            accelerometer_noise_density: largest(ch, 1, |t| t.white.value).0,
            accelerometer_random_walk: largest(ch, 1, |t| t.rate_random_walk.value).0,
            gyroscope_noise_density: largest(ch, 0, |t| t.white.value).0,
            gyroscope_random_walk: largest(ch, 0, |t| t.rate_random_walk.value).0,
            update_rate: 1.0 / record.tau0_s,
        };
        AllanReport {
            slewcal_version: env!("CARGO_PKG_VERSION").into(),
            imu_file: imu_file.into(),
            format: record.format,
            samples: record.samples,
            sample_interval_s: record.tau0_s,
            duration_s: record.duration_s(),
            confidence: CONFIDENCE,
            reported: REPORTED.into(),
            tau_s: analysis.tau_s,
            averaging_factors: analysis.averaging_factors,
            channels: analysis.channels,
            noise,
            kalibr,
        }
    }

    /// The `[noise]` section of the measured terms (what `estimate --noise` uses).
    pub fn noise_section(&self) -> NoiseSection {
        self.noise.clone()
    }
}

/// The `[noise]` keys from the fitted terms: per triad the largest of its three axes (a triad
/// shares one value), the bias's correlation time that of the axis of the largest B, the
/// quantization's LSB `√12 Q`. The rate ramp has no key (the simulator has none).
pub fn noise_section(channels: &[ChannelAllan]) -> NoiseSection {
    let (gb, gc) = largest(channels, 0, |t| t.bias_instability.value);
    let (ab, ac) = largest(channels, 1, |t| t.bias_instability.value);
    let tc = |c: usize, b: f64| {
        if b > 0.0 {
            channels[c].terms.correlation_time_s
        } else {
            NoiseSection::default().gyro_bias_correlation_time_s
        }
    };
    NoiseSection {
        vrw_m_s_sqrt_s: largest(channels, 1, |t| t.white.value).0,
        arw_rad_sqrt_s: largest(channels, 0, |t| t.white.value).0,
        gyro_bias_instability_rad_s: gb,
        gyro_bias_correlation_time_s: tc(gc, gb),
        accel_bias_instability_m_s2: ab,
        accel_bias_correlation_time_s: tc(ac, ab),
        gyro_rate_random_walk_rad_s_sqrt_s: largest(channels, 0, |t| t.rate_random_walk.value).0,
        accel_random_walk_m_s2_sqrt_s: largest(channels, 1, |t| t.rate_random_walk.value).0,
        gyro_quantization_rad: 12f64.sqrt() * largest(channels, 0, |t| t.quantization.value).0,
        accel_quantization_m_s: 12f64.sqrt() * largest(channels, 1, |t| t.quantization.value).0,
    }
}

/// `allan.csv`: τ, then per channel σ and its interval, with round-trip precision.
pub fn allan_csv(report: &AllanReport) -> String {
    let mut out = String::from("tau_s");
    for c in &report.channels {
        let u = c
            .units
            .adev
            .replace("m/s²", "m_s2")
            .replace("rad/s", "rad_s");
        for what in ["adev", "lower", "upper"] {
            out.push_str(&format!(",{}_{what}_{u}", c.channel));
        }
    }
    out.push('\n');
    for (k, tau) in report.tau_s.iter().enumerate() {
        out.push_str(&format!("{tau:?}"));
        for c in &report.channels {
            out.push_str(&format!(
                ",{:?},{:?},{:?}",
                c.adev[k], c.lower[k], c.upper[k]
            ));
        }
        out.push('\n');
    }
    out
}

/// The `[noise]` snippet of `report`, commented, for a scenario file.
pub fn noise_toml(report: &AllanReport) -> String {
    #[derive(Serialize)]
    struct Wrapper<'a> {
        noise: &'a NoiseSection,
    }
    format!(
        "# [noise] measured by slewcal allan {} from {} ({} samples at {} Hz, {:.0} s):\n\
         # each key the largest of its triad's three axes; quantization keys are LSBs (√12 Q).\n\
         # Paste it into a scenario for `study`, or pass the allan.json to `estimate --noise`.\n{}",
        report.slewcal_version,
        report.imu_file,
        report.samples,
        crate::sim::recorded::short_number(1.0 / report.sample_interval_s),
        report.duration_s,
        toml::to_string(&Wrapper {
            noise: &report.noise
        })
        .expect("the noise section serializes")
    )
}

/// Kalibr's `imu.yaml` of the measured noise (flat `key: value`, as Kalibr reads it).
pub fn kalibr_yaml(report: &AllanReport, rostopic: &str) -> String {
    let k = &report.kalibr;
    format!(
        "# Kalibr IMU noise model, measured by slewcal allan {} from {}\n\
         # each value the largest of its triad's three axes (the fitted N and K)\n\
         accelerometer_noise_density: {:e}  # m/s^2/sqrt(Hz)\n\
         accelerometer_random_walk: {:e}  # m/s^3/sqrt(Hz)\n\
         gyroscope_noise_density: {:e}  # rad/s/sqrt(Hz)\n\
         gyroscope_random_walk: {:e}  # rad/s^2/sqrt(Hz)\n\
         rostopic: {rostopic}\n\
         update_rate: {:?}  # Hz\n",
        report.slewcal_version,
        report.imu_file,
        k.accelerometer_noise_density,
        k.accelerometer_random_walk,
        k.gyroscope_noise_density,
        k.gyroscope_random_walk,
        k.update_rate,
    )
}
