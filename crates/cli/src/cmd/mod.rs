//! One module per subcommand.
pub mod bench;
pub mod convert;
pub mod hair;
pub mod prism;
pub mod styles;
