//! strandhead-folder owns the output folder: its typed layout ([`layout`]: every file a
//! folder can hold, the hair groups, `folder.json` with versions and sizes), the one writer
//! ([`write`]: staged beside the destination and renamed into place only when complete, so an
//! error or Ctrl-C leaves the old folder or nothing), and the one reader ([`read`]) that
//! every command uses (`generate`, `hair`, `head`, `edit`, `transfer`, `simulate`, `render`,
//! `eval`, `batch`). It knows file names, formats and which data goes where; it must not know
//! about the command line, terminals, or how the head and hair were made.
//!
//! # Adding a file format
//! Write a type implementing [`write::OutputFile`] (its name, the stage it belongs to, when it
//! is wanted, and how it writes itself from [`write::Contents`]), and add one line to
//! [`write::standard_files`]. Every command that writes hair then writes the new file, the
//! write stage runs it in parallel with the others, and `folder.json` lists it with its size.
//! A reader for it, if any, goes into [`read`].
//!
//! # Adding a hair group
//! Hair groups (the scalp today; eyebrows, eyelashes and facial hair next) are
//! [`layout::GroupKind`] values. Add the variant (with its file stem), and hand a
//! [`write::HairGroup`] of that kind to [`write::Contents::groups`]: the per-group writers
//! (`<stem>_guides.data`, `<stem>.data`, `<stem>.ply`, a prim in `hair.usda`) and the density
//! in `report.json` / `folder.json` follow from the group list.

pub mod batch;
pub mod head_files;
pub mod layout;
pub mod read;
pub mod scene;
pub mod staging;
pub mod write;

pub use layout::{FileEntry, GroupKind, GroupSummary, Manifest, FORMAT_VERSION};
pub use read::{read_head_spec, ReadFolder};
pub use staging::{partial_dir, Staging};
pub use write::{standard_files, write_folder, Contents, HairGroup, OutputFile, Stage, WriteOptions};
