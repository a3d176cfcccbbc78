//! Long core calls run without the GIL and stay interruptible: [`detach`] hands the work a
//! [`Cancel`] that briefly re-attaches to the interpreter to check for signals (Ctrl-C), and
//! turns the core's [`Error::Interrupted`] back into the signal's own exception.

use crate::errors::to_py;
use pyo3::prelude::*;
use std::sync::Mutex;
use trinav_core::cancel::Cancel;
use trinav_core::{Error, Result};

/// Runs `work` with the GIL released. `work` receives a [`Cancel`] that reports `true` once
/// a signal handler raised (KeyboardInterrupt for Ctrl-C); that exception is then returned.
/// Core errors map to `trinav.errors` as everywhere else.
pub fn detach<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&dyn Cancel) -> Result<T> + Send,
{
    let pending: Mutex<Option<PyErr>> = Mutex::new(None);
    let check = || -> bool {
        Python::attach(|py| match py.check_signals() {
            Ok(()) => false,
            Err(e) => {
                *pending.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                true
            }
        })
    };
    let out = py.detach(|| work(&check));
    match out {
        Ok(v) => Ok(v),
        Err(Error::Interrupted) => {
            let err = pending.into_inner().unwrap_or_else(|p| p.into_inner());
            Err(err.unwrap_or_else(|| to_py(Error::Interrupted)))
        }
        Err(e) => Err(to_py(e)),
    }
}
