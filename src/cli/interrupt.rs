//! Ctrl-C (SIGINT) for the commands that write a run's files (`simulate`, `sweep`): the
//! first one sets a flag that the solver checks between two steps, so the command stops
//! cleanly, removes what it staged and exits 130 with its folder as it was (a sweep's
//! table keeps its whole rows); a second Ctrl-C ends the process at once. Other commands
//! keep the default (the process ends at the signal).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// The flag set by the first Ctrl-C, installed on first use.
pub fn flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        // The conditional exit first: it sees the flag as the earlier signal left it,
        // so only a second Ctrl-C ends the process. A failure to install either leaves
        // the default (the process ends at the signal), which loses nothing committed.
        let _ = signal_hook::flag::register_conditional_shutdown(
            signal_hook::consts::SIGINT,
            130,
            Arc::clone(&flag),
        );
        let _ = signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&flag));
        flag
    })
    .clone()
}

/// Whether Ctrl-C was pressed (false when the handler was never installed).
pub fn requested(flag: &AtomicBool) -> bool {
    flag.load(Ordering::Relaxed)
}
