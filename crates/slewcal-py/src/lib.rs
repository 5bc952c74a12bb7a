//! `import slewcal`: the Python layer over the slewcal library (issue 14). It owns no physics:
//! every function converts its arguments, calls the library with the GIL released, and
//! converts the result (dicts from the same serde types the CLI writes as JSON, numpy arrays
//! where the data are arrays).
//!
//! - [`convert`]: Python ⇄ TOML/JSON/numpy conversions, the error constructors, row checks;
//! - [`progress`]: the progress callback and Ctrl-C while a library call runs;
//! - [`scenario`]: the `Scenario` class;
//! - [`study`]: the `Study` class, `run_study`, `mission`, `design`;
//! - [`recorded`]: `observe`, `simulate`, `estimate`, `montecarlo`;
//! - [`noise`]: the function `allan`;
//! - [`imu_file`]: `read_imu` (IMU logs in every format the library reads);
//! - [`sweep`]: a sweep's plan and result, and the tasks an executor's workers run (one
//!   point, one block of Monte Carlo runs) with the report gathered from their results;
//! - this file: the module's registration.

mod convert;
mod imu_file;
mod noise;
mod progress;
mod recorded;
mod scenario;
mod study;
mod sweep;

use pyo3::prelude::*;
use recorded::{estimate, montecarlo, observe, simulate};
use scenario::Scenario;
use study::{design, mission, run_study, Study};

/// The Rust extension; `python/slewcal/__init__.py` re-exports it.
#[pymodule]
fn _slewcal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Study>()?;
    m.add_function(wrap_pyfunction!(run_study, m)?)?;
    m.add_function(wrap_pyfunction!(mission, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(observe, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(estimate, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo, m)?)?;
    m.add_function(wrap_pyfunction!(noise::allan, m)?)?;
    m.add_function(wrap_pyfunction!(imu_file::read_imu, m)?)?;
    m.add_class::<sweep::SweepPlan>()?;
    m.add_class::<sweep::SweepResult>()?;
    m.add_function(wrap_pyfunction!(sweep::run_point_task, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::parse_scenario_task, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::montecarlo_block_task, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::montecarlo_report, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::montecarlo_prepare, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
