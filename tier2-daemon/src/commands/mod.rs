//! One module per subcommand.

pub mod bench;
pub mod decode;
pub mod fuse;
pub mod replay;
pub mod run;
pub mod simulate;
