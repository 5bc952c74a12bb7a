//! Noise identification of an IMU record at rest: the overlapping Allan deviation of its six
//! channels and the IEEE Std 952-1997 / 1293-1998 noise terms read from it (what
//! `slewcal allan` and `slewcal.allan` compute). It owns:
//!
//! * [`record`]: the record as the analysis keeps it (each channel's phase, the cumulative sum
//!   of its readings, built while the file streams in) and the checks that refuse a record
//!   with a gap, a value that is not a number, a saturated channel or too few samples;
//!   [`record::read_rest_record`] is the one function that reads a record file for it;
//! * [`adev`]: the overlapping Allan variance (IEEE Std 1139-2008; NIST SP 1065 eq. 11), its
//!   τ grid, the equivalent degrees of freedom of each point (Howe, Allan & Barnes 1981, as in
//!   NIST SP 1065 §5.2.2) and its χ² confidence interval;
//! * [`terms`]: quantization Q, white noise N, bias instability B (as a first-order
//!   Gauss–Markov process, IEEE Std 952 Annex C), rate random walk K and rate ramp R, each read on
//!   its slope line and from a weighted nonnegative least-squares fit of the whole curve (the
//!   one reported; why is in its doc);
//! * [`report`]: `allan.json` ([`report::AllanReport`]), `allan.csv`, the `[noise]` snippet
//!   and Kalibr's `imu.yaml`.
//!
//! Physics and I/O are apart: `adev` and `terms` compute on numbers; `record` turns rows into
//! phases; the library never prints and writes no file (the CLI does).

pub mod adev;
pub mod record;
pub mod report;
pub mod terms;

pub use record::{read_rest_file, read_rest_record, RestRecord, RestRecordBuilder};
pub use report::{allan_analysis, analysis_units, AllanAnalysis, AllanReport};
