//! One module per subcommand.
pub mod assets;
pub mod batch;
pub mod bench;
pub mod convert;
pub mod edit;
pub mod eval;
pub mod fit;
pub mod generate;
pub mod guidance;
pub mod hair;
pub mod head;
pub mod prism;
pub mod render;
pub mod simulate;
pub mod styles;
pub mod train_codec;
pub mod transfer;
