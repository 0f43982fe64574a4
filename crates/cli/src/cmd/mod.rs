//! One module per subcommand.
pub mod assets;
pub mod bench;
pub mod convert;
pub mod hair;
pub mod head;
pub mod prism;
pub mod styles;
