//! `stewart._core`: thin Python bindings of `stewart-core`. They convert arrays and errors and
//! loop over batches with the Python lock released; every formula lives in the core.

// `!(x > limit)` is how these checks refuse NaN along with out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod arrays;
mod batch;
mod cia402;
mod controller;
mod errors;
mod estimation;
mod mechanism;
mod orientation;
mod platform;
mod simulation;
mod workspace;

use pyo3::prelude::*;

/// The compiled core of `stewart`.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    orientation::register(m)?;
    m.add_class::<platform::Platform>()?;
    simulation::register(m)?;
    estimation::register(m)?;
    batch::register(m)?;
    controller::register(m)?;
    mechanism::register(m)?;
    cia402::register(m)?;
    workspace::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
