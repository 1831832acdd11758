//! `m4diffuser._core`: the Rust environments seen from Python.

use pyo3::prelude::*;

/// Names of the scenes the package ships.
#[pyfunction]
fn scenes() -> Vec<&'static str> {
    m4d_env::SceneId::ALL.iter().map(|s| s.name()).collect()
}

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(scenes, m)?)?;
    Ok(())
}
