//! Cooperative cancellation of long loops.
//!
//! A search over a large grid or a planning step with many candidates can run for seconds.
//! Such loops take a [`Cancel`] and ask it every so often (through [`Every`], at a bounded
//! rate) whether to stop; when it says so they return [`Error::Interrupted`]. The Python
//! bindings hand in one that checks for Ctrl-C, so that a long call can be interrupted.
//!
//! ```
//! use trinav_core::cancel::{Cancel, Every, Never};
//! use trinav_core::Error;
//!
//! let mut ticks = Every::new(&Never, 1000);
//! for _ in 0..10_000 {
//!     ticks.tick().unwrap(); // never cancelled
//! }
//! let stop = || true;
//! let mut ticks = Every::new(&stop, 1);
//! assert_eq!(ticks.tick(), Err(Error::Interrupted));
//! ```

use crate::error::{Error, Result};

/// Asked by long loops whether to stop; `true` ends them with [`Error::Interrupted`].
pub trait Cancel: Sync {
    /// Whether the caller wants the running loop to end now.
    fn cancelled(&self) -> bool;
}

/// Never cancels: for callers with nothing to interrupt.
#[derive(Debug, Clone, Copy, Default)]
pub struct Never;

impl Cancel for Never {
    #[inline]
    fn cancelled(&self) -> bool {
        false
    }
}

impl<F: Fn() -> bool + Sync> Cancel for F {
    #[inline]
    fn cancelled(&self) -> bool {
        self()
    }
}

/// Asks a [`Cancel`] once every `period` ticks, so that a check that costs a lock or a
/// system call stays a negligible share of the loop.
pub struct Every<'a> {
    cancel: &'a dyn Cancel,
    period: u32,
    count: u32,
}

impl<'a> Every<'a> {
    /// Checks `cancel` on every `period`-th call of [`Every::tick`] (`period` 0 counts as 1).
    pub fn new(cancel: &'a dyn Cancel, period: u32) -> Self {
        Self {
            cancel,
            period: period.max(1),
            count: 0,
        }
    }

    /// Counts one unit of work.
    ///
    /// # Errors
    /// [`Error::Interrupted`] when this is a checking tick and the caller cancelled.
    #[inline]
    pub fn tick(&mut self) -> Result<()> {
        self.count += 1;
        if self.count < self.period {
            return Ok(());
        }
        self.count = 0;
        if self.cancel.cancelled() {
            Err(Error::Interrupted)
        } else {
            Ok(())
        }
    }
}
