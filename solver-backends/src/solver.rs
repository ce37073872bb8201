//! The interface every backend implements, so callers can pick one by name.

use crate::nlp::Nlp;
use crate::solution::{IterationCallback, Solution, SolveError};

pub trait Solver {
    /// The backend's name as the CLI spells it (`ipm`, `ipopt`, `nlopt`).
    fn name(&self) -> &'static str;
    /// Set an option from text (`--option KEY=VALUE`); unknown keys and bad values are
    /// errors, never ignored.
    fn set_option(&mut self, key: &str, value: &str) -> Result<(), SolveError>;
    /// Every option key `set_option` accepts, when the backend has a fixed list (Ipopt's
    /// are checked by the library when the solve starts).
    fn option_names(&self) -> Option<&'static [&'static str]> {
        None
    }
    /// Solve `nlp` from its initial point. `callback` sees every iteration and may stop it.
    fn solve(
        &mut self,
        nlp: &mut dyn Nlp,
        callback: Option<&mut IterationCallback<'_>>,
    ) -> Result<Solution, SolveError>;
}
