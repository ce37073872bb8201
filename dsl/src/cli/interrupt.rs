//! Ctrl-C during `brace solve`, as Ipopt users expect: the first asks the solver to stop
//! at the end of its current iteration (the iteration callback returns `false`, every
//! backend's user-stop path, [`brace_solvers::Status::UserStop`], written as
//! `interrupted`); the iterate and summary are then written as for any other ending. A
//! second Ctrl-C ends the process at once (exit 130, the shell's code for SIGINT); output
//! files stay whole because each is written to a temporary file and renamed.

use std::sync::atomic::{AtomicUsize, Ordering};

/// Ctrl-C presses since [`install`].
static PRESSES: AtomicUsize = AtomicUsize::new(0);

/// Only async-signal-safe calls here: an atomic, write(2) and _exit(2).
extern "C" fn on_sigint(_signal: libc::c_int) {
    if PRESSES.fetch_add(1, Ordering::SeqCst) > 0 {
        // SAFETY: _exit is async-signal-safe and ends the process without unwinding.
        unsafe { libc::_exit(130) };
    }
    let note = b"\nbrace: stopping at the end of this iteration (Ctrl-C again to quit at once)\n";
    // SAFETY: write to stderr from a static buffer is async-signal-safe; a failed note is
    // not worth handling.
    unsafe { libc::write(2, note.as_ptr().cast(), note.len()) };
}

/// The handler while the solve runs; dropping it restores the previous one.
pub struct Guard {
    previous: libc::sighandler_t,
}

/// Installs the handler (and forgets earlier presses).
pub fn install() -> Guard {
    PRESSES.store(0, Ordering::SeqCst);
    let handler = on_sigint as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only does async-signal-safe work.
    let previous = unsafe { libc::signal(libc::SIGINT, handler) };
    Guard { previous }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if self.previous != libc::SIG_ERR {
            // SAFETY: restores whatever was installed before `install`.
            unsafe { libc::signal(libc::SIGINT, self.previous) };
        }
    }
}

/// Whether Ctrl-C was pressed since [`install`].
pub fn requested() -> bool {
    PRESSES.load(Ordering::SeqCst) > 0
}
