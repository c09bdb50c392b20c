//! What drawing a figure returns: plotters' errors, boxed (its backends' error types differ).

/// A drawing's result.
pub type DrawResult<T> = std::result::Result<T, Box<dyn std::error::Error + Send + Sync>>;
