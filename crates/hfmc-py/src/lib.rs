use pyo3::prelude::*; #[pymodule] fn _hfmc(_m: &Bound<'_, PyModule>) -> PyResult<()> { Ok(()) }
