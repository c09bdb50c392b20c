//! One module per subcommand.

pub mod bench;
pub mod calibrate;
pub mod decode;
pub mod export;
pub mod fuse;
pub mod joint;
pub mod plot;
pub mod progress;
pub mod recover;
pub mod replay;
pub mod reproduce;
pub mod run;
pub mod simulate;
pub mod studio;
