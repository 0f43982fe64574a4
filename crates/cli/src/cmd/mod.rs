//! One module per subcommand.
pub mod assets;
pub mod bench;
pub mod convert;
pub mod fit;
pub mod hair;
pub mod head;
pub mod prism;
pub mod render;
pub mod styles;
pub mod train_codec;
