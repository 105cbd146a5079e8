//! Standard output for every command: a reader that stops early (`convpipe … | head -1`)
//! closes the pipe, and a write then fails with EPIPE, which `print!` would turn into a
//! panic. Here that write, and every later one, is dropped and the command finishes as
//! it would have (its files written, its exit code unchanged); other write errors are
//! dropped too, as a report on stdout is never the product.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once stdout's reader is gone: later writes are not attempted.
static CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes `args` to stdout (the [`out!`] and [`outln!`] macros), quietly dropping it once
/// the reader has closed the pipe.
pub fn write(args: std::fmt::Arguments<'_>) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.flush())
        && e.kind() == std::io::ErrorKind::BrokenPipe
    {
        CLOSED.store(true, Ordering::Relaxed);
    }
}

/// `print!` that never panics on a closed stdout ([`write`]).
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::stdout::write(format_args!($($arg)*))
    };
}

/// `println!` that never panics on a closed stdout ([`write`]).
macro_rules! outln {
    () => {
        $crate::cli::stdout::write(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::cli::stdout::write(format_args!("{}\n", format_args!($($arg)*)))
    };
}
