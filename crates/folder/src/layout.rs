//! The typed layout of an output folder: the hair groups, what each file holds, and
//! `folder.json`, the manifest every writer leaves (format and tool versions, the groups with
//! their strand counts and density, and every file with its size).

use serde::{Deserialize, Serialize};

/// Version of the folder layout (bumped when a file changes meaning or a reader would
/// misread an older folder).
pub const FORMAT_VERSION: u32 = 2;

/// The manifest's file name.
pub const MANIFEST: &str = "folder.json";

/// One group of hair with its own files (scalp hair today; the face groups come with the
/// face-hair crate).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GroupKind {
    /// Hair on the scalp: `hair_guides.data`, `hair.data`, `hair.ply`, the `Hair` prim.
    Scalp,
    Eyebrows,
    Eyelashes,
    FacialHair,
}

impl GroupKind {
    /// Every group, in the order files and prims are written.
    pub const ALL: [GroupKind; 4] =
        [GroupKind::Scalp, GroupKind::Eyebrows, GroupKind::Eyelashes, GroupKind::FacialHair];

    /// The stem of the group's files: `<stem>.data`, `<stem>_guides.data`, `<stem>.ply`.
    pub fn file_stem(self) -> &'static str {
        match self {
            GroupKind::Scalp => "hair",
            GroupKind::Eyebrows => "eyebrows",
            GroupKind::Eyelashes => "eyelashes",
            GroupKind::FacialHair => "facial_hair",
        }
    }

    /// The group's name in JSON (`report.json`, `folder.json`).
    pub fn name(self) -> &'static str {
        match self {
            GroupKind::Scalp => "scalp",
            GroupKind::Eyebrows => "eyebrows",
            GroupKind::Eyelashes => "eyelashes",
            GroupKind::FacialHair => "facial_hair",
        }
    }

    /// The group's `BasisCurves` prim in `hair.usda`.
    pub fn prim_name(self) -> &'static str {
        match self {
            GroupKind::Scalp => "Hair",
            GroupKind::Eyebrows => "Eyebrows",
            GroupKind::Eyelashes => "Eyelashes",
            GroupKind::FacialHair => "FacialHair",
        }
    }

    pub fn guides_file(self) -> String {
        format!("{}_guides.data", self.file_stem())
    }

    pub fn dense_file(self) -> String {
        format!("{}.data", self.file_stem())
    }

    pub fn ply_file(self) -> String {
        format!("{}.ply", self.file_stem())
    }
}

/// A hair group as `folder.json` and `report.json` describe it (the pipeline's report type,
/// so both files carry the same fields).
pub use strandhead_pipeline::HairGroupReport as GroupSummary;

/// One file of a folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileEntry {
    /// Path relative to the folder (`/`-separated).
    pub name: String,
    pub bytes: u64,
    /// What it holds, in words.
    pub holds: String,
}

/// `folder.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format_version: u32,
    /// The strandhead version that wrote the folder.
    pub tool_version: String,
    /// The command that wrote it (`generate`, `edit`, …).
    pub written_by: String,
    pub prompt: String,
    pub groups: Vec<GroupSummary>,
    /// Every file, sorted by name (the manifest itself is not listed).
    pub files: Vec<FileEntry>,
}

/// What a file of the standard layout holds (for the manifest and docs/FORMATS.md);
/// `None` for a name this layout does not know (a command's extra file).
pub fn describe(name: &str) -> Option<String> {
    let fixed = match name {
        "spec.json" => "the parsed prompt: head and hair attributes, decisions, ignored words",
        "head.obj" => "head + eyes mesh (metres, sRGB vertex colours, one group per region)",
        "scalp.obj" => "the scalp mesh with its UV chart as texture coordinates",
        "head.json" => "head attributes, decisions, target weights, scalp area, landmarks",
        "config.toml" => "the effective pipeline configuration",
        "nst.safetensors" => "the fitted neural scalp texture",
        "hair.usda" => "USD stage: head mesh, guide curves, a display subset of the dense hair per group",
        "preview.png" => "front, left, back and right views",
        "turntable.gif" => "a turn around the head",
        "report.json" => "metrics, acceptance, losses, density per hair group, timings, version",
        "metrics.json" => "hair metrics of the procedural groom (strandhead hair)",
        "index.jsonl" => "batch: one line per finished prompt",
        _ => "",
    };
    if !fixed.is_empty() {
        return Some(fixed.to_string());
    }
    GroupKind::ALL.iter().find_map(|g| {
        if name == g.guides_file() {
            Some(format!("{} guide strands (USC-HairSalon .data, float32 points)", g.name()))
        } else if name == g.dense_file() {
            Some(format!("{} dense strands at full density (.data)", g.name()))
        } else if name == g.ply_file() {
            Some(format!("{} dense strands, binary PLY with per-strand colour and root UV", g.name()))
        } else {
            None
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_files_are_distinct_and_described() {
        let mut names = std::collections::HashSet::new();
        for g in GroupKind::ALL {
            for f in [g.guides_file(), g.dense_file(), g.ply_file()] {
                assert!(describe(&f).is_some(), "{f}");
                assert!(names.insert(f.clone()), "{f} twice");
            }
        }
        assert_eq!(GroupKind::Scalp.dense_file(), "hair.data");
        assert_eq!(GroupKind::Scalp.guides_file(), "hair_guides.data");
        assert!(describe("edits.json").is_none());
    }
}
