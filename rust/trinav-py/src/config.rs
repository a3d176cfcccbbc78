//! What the planner bindings share: a planner is built from a mapping of the core's field
//! names to numbers (its `FIELDS`), plus `weights`, `tau_v` and `tau_omega` and the extras
//! of each planner, and reports its configuration as such a mapping. The messages name the
//! planner (`what`: "DWA", "MPPI").

use crate::errors::{invalid, to_py};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use trinav_core::UnicycleModel;

/// The names every planner mapping holds beside its fields.
const COMMON: [&str; 3] = ["weights", "tau_v", "tau_omega"];

/// A planner's mapping of values, its names checked.
pub struct Named<'a, 'py> {
    what: &'static str,
    values: &'a Bound<'py, PyDict>,
}

impl<'a, 'py> Named<'a, 'py> {
    /// `values`, refusing any name that is not in `fields`, the common names or `extra`.
    pub fn new(
        what: &'static str,
        values: &'a Bound<'py, PyDict>,
        fields: &[&str],
        extra: &[&str],
    ) -> PyResult<Self> {
        for key in values.keys() {
            let k: String = key.extract()?;
            let k = k.as_str();
            if !(fields.contains(&k) || COMMON.contains(&k) || extra.contains(&k)) {
                return Err(invalid(format!("unknown {what} value {k:?}")));
            }
        }
        Ok(Self { what, values })
    }

    /// The entry `name`, if there is one.
    pub fn get(&self, name: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.values.get_item(name)
    }

    /// `values[name]` as a float, naming the missing or bad entry.
    pub fn number(&self, name: &str) -> PyResult<f64> {
        let what = self.what;
        let item = self
            .get(name)?
            .ok_or_else(|| invalid(format!("{what} values lack {name:?}")))?;
        item.extract::<f64>()
            .map_err(|_| invalid(format!("{what} value {name} must be a number, got {item}")))
    }

    /// The lookup the core's `from_named` reads the fields through.
    pub fn lookup(&self) -> impl FnMut(&str) -> trinav_core::Result<f64> + '_ {
        |name| {
            self.number(name).map_err(|_| {
                trinav_core::Error::InvalidInput(format!(
                    "{} value {name} missing or not a number",
                    self.what
                ))
            })
        }
    }

    /// The `N` critic weights.
    pub fn weights<const N: usize>(&self) -> PyResult<[f64; N]> {
        let what = self.what;
        self.get("weights")?
            .ok_or_else(|| invalid(format!("{what} values lack \"weights\"")))?
            .extract()
            .map_err(|_| invalid(format!("{what} weights must be {N} numbers")))
    }

    /// The kinematic model of `tau_v` and `tau_omega` (s).
    pub fn model(&self) -> PyResult<UnicycleModel> {
        UnicycleModel::new(self.number("tau_v")?, self.number("tau_omega")?).map_err(to_py)
    }
}

/// A planner's configuration as a mapping: every name of `fields` with its `value`, the
/// `weights`, and the lags of `model` when given (the defaults have none).
pub fn report<'py>(
    py: Python<'py>,
    fields: &[&str],
    value: impl Fn(&str) -> Option<f64>,
    weights: &[f64],
    model: Option<&UnicycleModel>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for &name in fields {
        d.set_item(name, value(name))?;
    }
    d.set_item("weights", weights.to_vec())?;
    if let Some(m) = model {
        d.set_item("tau_v", m.tau_v())?;
        d.set_item("tau_omega", m.tau_omega())?;
    }
    Ok(d)
}
