use super::*;
use crate::model::instrument::{term, ErrorTerm, PSINS_TERMS};
use crate::sim::sensor::erroneous;

/// A model of the named terms, each state with a prior 1σ of 1e-3.
pub(crate) fn model_of(names: &[&str]) -> ErrorModel {
    ErrorModel::new(
        NavPrior::THESIS,
        names
            .iter()
            .map(|n| {
                let t: Box<dyn ErrorTerm> = term(n).unwrap();
                let d = t.dim();
                (t, vec![1e-3; d])
            })
            .collect(),
    )
    .unwrap()
}

/// Large, known errors on every instrument state (a direct construction, no estimation).
fn errors(model: &ErrorModel, size: f64) -> DVector<f64> {
    let mut theta = DVector::from_fn(model.layout().dim(), |i, _| {
        size * (0.37 + 1.3 * i as f64).sin()
    });
    theta.rows_mut(0, NAV_DIM).fill(0.0);
    theta
}

fn inputs() -> Vec<SensorInput> {
    vec![
        SensorInput::new(Vector3::new(1.6, -0.3, 0.8), Vector3::new(-67.0, 1.5, -9.8)),
        SensorInput::new(
            Vector3::new(0.0, 0.0, 7.3e-5),
            Vector3::new(0.0, 0.0, -9.81),
        ),
        SensorInput {
            omega_ip_p: Vector3::new(-0.5, 1.1, 0.2),
            f_p: Vector3::new(3.0, -9.0, 4.0),
            omega_dot_ip_p: Vector3::new(0.3, -0.2, 0.9),
        },
    ]
}

fn file_of(model: &ErrorModel, theta: &DVector<f64>) -> CalibrationFile {
    let file = CalibrationFile::new(
        model,
        theta,
        &model.prior_covariance(),
        "six_position",
        PlatformFrame::Platform,
        // The default site (42.36° N, 71.09° W, 0 m) in the default Earth.
        Some(crate::model::earth::SiteGravity::of(
            &crate::model::earth::Earth::default(),
            &crate::model::earth::Geodetic::from_degrees(42.36, -71.09, 0.0),
        )),
    )
    .unwrap();
    // What a reader gets back from the file's text.
    let text = serde_json::to_string_pretty(&file).unwrap();
    let back = parse_calibration_json(&text).unwrap();
    assert_eq!(back, file);
    back
}

/// For the thesis's affine model, `M (ũ − b)` of the simulator's erroneous reading
/// (`sensor::erroneous`, `ũ = u + b + E u`) is the true input to rounding, with errors of
/// 1e-3 on every state.
#[test]
fn xval_affine_compensation_recovers_the_true_input() {
    let model = ErrorModel::thesis();
    let theta = errors(&model, 1e-3);
    let comp = file_of(&model, &theta).compensator().unwrap();
    assert!(!comp.reads_angular_acceleration());
    for u in inputs() {
        let raw = erroneous(&model, &u, &theta);
        let got = comp.apply(&raw);
        assert!(
            (got.omega_ip_p - u.omega_ip_p).norm() < 1e-15 * (1.0 + u.omega_ip_p.norm()) * 4.0,
            "{} vs {}",
            got.omega_ip_p,
            u.omega_ip_p
        );
        assert!(
            (got.f_p - u.f_p).norm() < 4e-15 * (1.0 + u.f_p.norm()),
            "{} vs {}",
            got.f_p,
            u.f_p
        );
        // The raw reading was wrong by far more.
        assert!((raw.f_p - u.f_p).norm() > 1e-3);
    }
}

/// M and b written out by hand for scale factor, bias and misalignment:
/// `ũ = u + b + (diag(s) + [m×]) u`, so `M = (I + diag(s) + [m×])⁻¹`, `b = b`; and to first
/// order `σ(M_ii) = σ(s_i)`, `σ(b) = σ(bias)` (the prior's, here).
#[test]
fn xval_m_and_b_by_hand() {
    let model = model_of(&["accel_scale_factor", "accel_bias", "accel_misalignment"]);
    let (s, b, m) = (
        Vector3::new(2e-3, -1e-3, 5e-4),
        Vector3::new(0.1, -0.2, 0.05),
        Vector3::new(1e-3, -2e-3, 3e-3),
    );
    let mut theta = DVector::zeros(model.layout().dim());
    theta.fixed_rows_mut::<3>(9).copy_from(&s);
    theta.fixed_rows_mut::<3>(12).copy_from(&b);
    theta.fixed_rows_mut::<3>(15).copy_from(&m);
    let file = file_of(&model, &theta);
    let skew = Matrix3::new(0.0, -m.z, m.y, m.z, 0.0, -m.x, -m.y, m.x, 0.0);
    let expected = (Matrix3::identity() + Matrix3::from_diagonal(&s) + skew)
        .try_inverse()
        .unwrap();
    let a = &file.accelerometer;
    for i in 0..3 {
        assert_eq!(a.bias[i], b[i]);
        assert!(
            (a.bias_sigma[i] - 1e-3).abs() < 1e-12,
            "{}",
            a.bias_sigma[i]
        );
        assert!(
            (a.matrix_sigma[i][i] - 1e-3).abs() < 1e-5,
            "{}",
            a.matrix_sigma[i][i]
        );
        for j in 0..3 {
            assert!((a.matrix[i][j] - expected[(i, j)]).abs() < 1e-15);
        }
    }
    // The gyro triad has no term: the identity, exactly, and no uncertainty.
    let g = &file.gyroscope;
    assert_eq!(g.matrix, rows(&Matrix3::identity()));
    assert_eq!((g.bias, g.bias_sigma), ([0.0; 3], [0.0; 3]));
    assert_eq!(file.covariance.states.len(), 9);
    assert_eq!(file.covariance.matrix[4][4], 1e-6);
    assert!(file.nonlinear_terms.is_empty());
}

/// The rate table's model, with K2, the size effect, the time offset and a gyro
/// g-sensitivity: the file lists them as nonlinear terms; M (ũ − b) alone leaves M N(u)
/// (first order: the nonlinear part is not in M and b), and the full compensation with N
/// recovers the true input to rounding (errors of 1e-4 on every state: K2 f² = 0.45 m/s² at
/// 67 m/s²).
#[test]
fn xval_nonlinear_terms_are_compensated_by_fixed_point() {
    let names: Vec<&str> = PSINS_TERMS
        .iter()
        .copied()
        .chain(["gyro_g_sensitivity"])
        .collect();
    let model = model_of(&names);
    let theta = errors(&model, 1e-4);
    let file = file_of(&model, &theta);
    let blocks: Vec<&str> = file
        .nonlinear_terms
        .iter()
        .map(|t| t.block.as_str())
        .collect();
    assert_eq!(
        blocks,
        [
            "accel_quadratic",
            "accel_lever_arm",
            "gyro_accel_time_offset",
            "gyro_g_sensitivity"
        ]
    );
    let comp = file.compensator().unwrap();
    assert!(comp.reads_angular_acceleration());
    let affine_only = CalibrationFile {
        nonlinear_terms: Vec::new(),
        ..file.clone()
    }
    .compensator()
    .unwrap();
    for u in inputs() {
        let raw = erroneous(&model, &u, &theta);
        let got = comp.apply(&raw);
        let scale = 1.0 + u.f_p.norm();
        assert!(
            (got.f_p - u.f_p).norm() < 1e-12 * scale,
            "{}",
            got.f_p - u.f_p
        );
        assert!((got.omega_ip_p - u.omega_ip_p).norm() < 1e-12 * scale);
        // Without N: off by M N(u), the nonlinear reading error to first order.
        let n_a: Vector3<f64> = model
            .terms()
            .iter()
            .enumerate()
            .filter(|(_, b)| b.term.triad() == Triad::Accel && !b.term.is_affine_in_input())
            .map(|(k, _)| model.term_reading_error(k, &u, &theta))
            .sum();
        let lin = affine_only.apply(&raw);
        let off = lin.f_p - u.f_p;
        assert!(n_a.norm() > 1e-6, "{n_a}");
        assert!((off - n_a).norm() < 1e-3 * n_a.norm(), "{off} vs {n_a}");
    }
}

/// Increments are compensated as their interval's mean rate: for constant inputs the affine
/// compensation of `Δũ = ((I + A) u + c) Δt` is `u Δt` exactly; the first row (which holds
/// no interval, here given values a reader ignores) is left as it is.
#[test]
fn increments_are_compensated_per_interval() {
    let model = ErrorModel::thesis();
    let theta = errors(&model, 1e-3);
    let comp = file_of(&model, &theta).compensator().unwrap();
    let u = inputs()[0];
    let raw = erroneous(&model, &u, &theta);
    let times: Vec<f64> = vec![0.0, 0.01, 0.02, 0.035];
    let dts = [0.0, 0.01, 0.01, 0.015];
    let mut imu = ImuRecord {
        format: ImuFormat::Increments,
        times_s: times,
        gyro: dts.iter().map(|h| raw.omega_ip_p * *h).collect(),
        accel: dts.iter().map(|h| raw.f_p * *h).collect(),
    };
    let (g0, a0) = (Vector3::new(0.3, -0.2, 0.1), Vector3::new(-0.5, 0.4, 9.0));
    (imu.gyro[0], imu.accel[0]) = (g0, a0);
    let out = compensate_record(&comp, &imu);
    assert_eq!((out.gyro[0], out.accel[0]), (g0, a0));
    for (k, h) in dts.iter().enumerate().skip(1) {
        assert!((out.gyro[k] - u.omega_ip_p * *h).norm() < 1e-16);
        assert!((out.accel[k] - u.f_p * *h).norm() < 1e-13);
    }
}

/// A file that cannot be used names the field, and the line and column where JSON tells.
#[test]
fn bad_files_name_the_field() {
    let model = model_of(&["accel_bias", "accel_quadratic"]);
    let file = file_of(&model, &errors(&model, 1e-4));
    let text = serde_json::to_string_pretty(&file).unwrap();
    // An unknown field: its line and path.
    let bad = text.replacen("\"unit\": \"rad/s\"", "\"units\": \"rad/s\"", 1);
    match parse_calibration_json(&bad).unwrap_err() {
        CalibrationFileError::At(e) => {
            assert_eq!(e.column_name.as_deref(), Some("gyroscope.units"), "{e}");
            assert!(e.line > 1 && e.column > 1, "{e}");
        }
        e => panic!("{e}"),
    }
    // A matrix entry that is not a number.
    let bad = text.replacen("\"bias\": [", "\"bias\": [\"x\",", 1);
    let e = parse_calibration_json(&bad).unwrap_err().to_string();
    assert!(e.contains("gyroscope.bias"), "{e}");
    let bad = text.replacen(CALIBRATION_FORMAT, "other/2", 1);
    let e = parse_calibration_json(&bad).unwrap_err().to_string();
    assert!(
        e.contains("`format`") && e.contains(CALIBRATION_FORMAT),
        "{e}"
    );
    // An unknown or misshapen nonlinear term.
    let mut f = file.clone();
    f.nonlinear_terms[0].block = "accel_cubic".into();
    let e = f.compensator().unwrap_err().to_string();
    assert!(
        e.contains("nonlinear_terms[0].block") && e.contains("allowed: accel_quadratic"),
        "{e}"
    );
    let mut f = file.clone();
    f.nonlinear_terms[0].value.pop();
    let e = f.compensator().unwrap_err().to_string();
    assert!(
        e.contains("nonlinear_terms[0].value") && e.contains("exactly 3"),
        "{e}"
    );
    // A term on the wrong triad, and a term listed twice (ErrorModel's own refusal).
    let mut f = file.clone();
    f.nonlinear_terms[0].triad = "gyroscope".into();
    let e = f.compensator().unwrap_err().to_string();
    assert!(
        e.contains("nonlinear_terms[0].triad") && e.contains("allowed: `accelerometer`"),
        "{e}"
    );
    let mut f = file.clone();
    f.nonlinear_terms.push(f.nonlinear_terms[0].clone());
    let e = f.compensator().unwrap_err().to_string();
    assert!(
        e.contains("`nonlinear_terms`") && e.contains("`accel_quadratic` twice"),
        "{e}"
    );
}

/// A value out of range in a written (multi-line) file is refused naming the field, the line
/// and column where its value starts, and the allowed range: the line found independently as
/// the only line holding the value's distinctive literal.
#[test]
fn values_out_of_range_name_their_line() {
    let model = model_of(&["gyro_bias", "accel_bias", "accel_quadratic"]);
    let file = file_of(&model, &errors(&model, 1e-4));
    // `text` with `literal` on exactly one line: that line (1-based) and the literal's column.
    let place = |text: &str, literal: &str| -> (usize, usize) {
        let hits: Vec<(usize, usize)> = text
            .lines()
            .enumerate()
            .filter_map(|(i, l)| l.find(literal).map(|c| (i + 1, c + 1)))
            .collect();
        assert_eq!(hits.len(), 1, "{literal} on {} lines", hits.len());
        hits[0]
    };
    let located = |e: CalibrationFileError| match e {
        CalibrationFileError::At(e) => e,
        e => panic!("not located: {e}"),
    };
    // A negative 1σ of a state (after parsing: serde accepts any number).
    let mut f = file.clone();
    f.states[4].sigma = -1234.5;
    let text = serde_json::to_string_pretty(&f).unwrap();
    let e = located(read_calibration_json(&text).unwrap_err());
    assert_eq!((e.line, e.column), place(&text, "-1234.5"), "{e}");
    assert_eq!(e.column_name.as_deref(), Some("states[4].sigma"));
    let shown = e.to_string();
    assert!(
        shown.contains(&format!("line {}", e.line)) && shown.contains("allowed: ≥ 0"),
        "{shown}"
    );
    // A negative entry of the gyro triad's matrix_sigma (a 3 × 3 array of arrays).
    let mut f = file.clone();
    f.gyroscope.matrix_sigma[2][1] = -0.0625;
    let text = serde_json::to_string_pretty(&f).unwrap();
    let e = located(read_calibration_json(&text).unwrap_err());
    assert_eq!((e.line, e.column), place(&text, "-0.0625"));
    assert_eq!(
        e.column_name.as_deref(),
        Some("gyroscope.matrix_sigma[2][1]")
    );
    // A covariance row one entry short: the row's line, and the size allowed.
    let mut f = file.clone();
    let n = f.covariance.states.len();
    f.covariance.matrix[2].pop();
    f.covariance.matrix[2][0] = 7654.25;
    let text = serde_json::to_string_pretty(&f).unwrap();
    let e = located(read_calibration_json(&text).unwrap_err());
    // The row's `[` is on the line before its first entry.
    assert_eq!(e.line + 1, place(&text, "7654.25").0, "{e}");
    assert_eq!(e.column_name.as_deref(), Some("covariance.matrix[2]"));
    assert!(
        e.message.contains(&format!("allowed: exactly {n}")),
        "{}",
        e.message
    );
    // A nonlinear term with a value too few (the compensator's check), and an unknown block.
    let mut f = file.clone();
    f.nonlinear_terms[0].value = vec![0.5, 2468.75];
    let text = serde_json::to_string_pretty(&f).unwrap();
    let e = located(read_calibration_json(&text).unwrap_err());
    assert_eq!(e.line + 1, place(&text, "0.5,").0, "{e}");
    assert_eq!(e.column_name.as_deref(), Some("nonlinear_terms[0].value"));
    assert!(e.message.contains("exactly 3"), "{}", e.message);
    let mut f = file.clone();
    f.nonlinear_terms[0].block = "accel_cubic".into();
    let text = serde_json::to_string_pretty(&f).unwrap();
    let e = located(read_calibration_json(&text).unwrap_err());
    assert_eq!((e.line, e.column), place(&text, "\"accel_cubic\""));
    // The format, on one line of its own.
    let text =
        serde_json::to_string_pretty(&file)
            .unwrap()
            .replacen(CALIBRATION_FORMAT, "other/2", 1);
    let e = located(read_calibration_json(&text).unwrap_err());
    assert_eq!((e.line, e.column), place(&text, "\"other/2\""));
    // A file built in memory has no text: its error names the field only.
    let mut f = file.clone();
    f.states[0].sigma = -1.0;
    match f.check().unwrap_err() {
        CalibrationFileError::Field { field, .. } => {
            assert_eq!(field.to_string(), "states[0].sigma")
        }
        e => panic!("{e}"),
    }
}

/// The committed schema is the one the types generate (regenerate with
/// `SLEWCAL_BLESS=1 cargo test -p slewcal --lib calibration_file`), and a written file has
/// every field the schema requires.
#[test]
fn regress_committed_schema_is_the_generated_one() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs/schemas/calibration.schema.json");
    let generated = calibration_schema();
    let text = format!("{}\n", serde_json::to_string_pretty(&generated).unwrap());
    if std::env::var_os("SLEWCAL_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &text).unwrap();
    }
    let committed = std::fs::read_to_string(&path).expect("docs/schemas/calibration.schema.json");
    assert_eq!(
        committed, text,
        "the schema drifted from the types: regenerate it"
    );
    let model = ErrorModel::thesis();
    let file = file_of(&model, &errors(&model, 1e-4));
    let value = serde_json::to_value(&file).unwrap();
    for key in generated["required"].as_array().unwrap() {
        assert!(value.get(key.as_str().unwrap()).is_some(), "{key}");
    }
}

/// The lever-arm (size-effect) path: a rates record simulated with the model's erroneous
/// readings along a smooth motion (ω̇ up to 2.6 rad/s², lever arms of 5–8 cm: the size effect
/// reads up to 0.44 m/s²) is compensated back to the true specific force at every sample,
/// ends included, with ω̇ from the estimator's interpolation (`Readings`): measured 1.1e-10
/// m/s² at worst, asserted < 1e-8. A central difference of the samples would make the size
/// effect wrong by 3.4e-5 m/s² inside and 5.7e-4 m/s² at the ends (measured once with a
/// temporary print). Without N the size effect is left in full. Only a gyro bias on the
/// gyros, so the raw ω̇ is the true one.
#[test]
fn xval_lever_arm_is_compensated_along_a_run() {
    let model = model_of(&[
        "gyro_bias",
        "accel_scale_factor",
        "accel_bias",
        "accel_misalignment",
        "accel_lever_arm",
    ]);
    let mut theta = errors(&model, 1e-3);
    let lever = model
        .terms()
        .iter()
        .find(|b| b.term.block_name() == "accel_lever_arm")
        .unwrap()
        .range
        .clone();
    for (k, i) in lever.enumerate() {
        theta[i] = 0.05 + 0.006 * k as f64;
    }
    let tau = std::f64::consts::TAU;
    let truth = |t: f64| SensorInput {
        omega_ip_p: Vector3::new(
            0.8 * (tau * 0.5 * t).sin(),
            0.5 * (tau * 0.3 * t).cos(),
            1.2 + 0.4 * (tau * 0.2 * t).sin(),
        ),
        f_p: Vector3::new(2.0 * t.sin(), -1.0 + (0.7 * t).cos(), -9.8),
        omega_dot_ip_p: Vector3::new(
            0.8 * tau * 0.5 * (tau * 0.5 * t).cos(),
            -0.5 * tau * 0.3 * (tau * 0.3 * t).sin(),
            0.4 * tau * 0.2 * (tau * 0.2 * t).cos(),
        ),
    };
    let times: Vec<f64> = (0..301).map(|k| k as f64 * 0.01).collect();
    let raw: Vec<SensorInput> = times
        .iter()
        .map(|t| erroneous(&model, &truth(*t), &theta))
        .collect();
    let imu = ImuRecord {
        format: ImuFormat::Rates,
        times_s: times.clone(),
        gyro: raw.iter().map(|r| r.omega_ip_p).collect(),
        accel: raw.iter().map(|r| r.f_p).collect(),
    };
    let file = file_of(&model, &theta);
    let comp = file.compensator().unwrap();
    assert!(comp.reads_angular_acceleration());
    let out = compensate_record(&comp, &imu);
    let affine_only = CalibrationFile {
        nonlinear_terms: Vec::new(),
        ..file
    }
    .compensator()
    .unwrap();
    let left = compensate_record(&affine_only, &imu);
    let (mut worst, mut size) = (0.0_f64, 0.0_f64);
    for (k, t) in times.iter().enumerate() {
        let u = truth(*t);
        worst = worst.max((out.accel[k] - u.f_p).norm());
        assert!((out.gyro[k] - u.omega_ip_p).norm() < 1e-15 * (1.0 + u.omega_ip_p.norm()));
        size = size.max((left.accel[k] - u.f_p).norm());
    }
    assert!(worst < 1e-8, "{worst}");
    assert!(size > 0.1, "{size}");
}
