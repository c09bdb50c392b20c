//! Printing to stdout without panicking when the reader has gone.

/// `println!` that returns the write's error instead of panicking: a reader that has gone
/// (`tier2 simulate --motion list | head -1`) must not make the binary panic; `main` ends
/// quietly on a broken pipe.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

/// `print!` as [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($arg)*)
    }};
}

pub(crate) use out;
pub(crate) use outln;
