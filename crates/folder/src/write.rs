//! The one folder writer: [`Contents`] (everything a command has to write), the
//! [`OutputFile`] registry ([`standard_files`]) and [`write_folder`], which stages the folder,
//! runs the files of each [`Stage`] in parallel, writes the command's extra files,
//! `report.json` (with the stage timings and the density of every hair group) and
//! `folder.json`, and renames the finished folder into place.

use crate::layout::{self, FileEntry, GroupKind, GroupSummary, Manifest, FORMAT_VERSION, MANIFEST};
use crate::staging::Staging;
use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use strandhead_geom::StrandSet;
use strandhead_head::Head;
use strandhead_io::{ColorSpace, Groom, StrandColors, UsdCurves, UsdMesh, UsdOptions, VertexColors};
use strandhead_pipeline::config::OutputConfig;
use strandhead_pipeline::{Config, Generated, Progress, Report, StrandColour};
use strandhead_render::image::{save_gif, Image};
use strandhead_render::preview;
use strandhead_spec::{Decision, Spec};

/// One hair group to write.
pub struct HairGroup<'a> {
    pub kind: GroupKind,
    /// The guide strands (simulation, editing and the codec work on these).
    pub guides: &'a StrandSet,
    /// The dense strands, at full density.
    pub dense: &'a StrandSet,
    /// Each dense strand's root on the scalp UV chart, if known.
    pub root_uv: Option<Vec<[f32; 2]>>,
    /// Each dense strand's linear-RGB root and tip colour (empty: no colours).
    pub colours: &'a [StrandColour],
    /// The area the group grows from (m²), for its density.
    pub area_m2: f32,
}

impl HairGroup<'_> {
    /// The group as `report.json` and `folder.json` describe it.
    pub fn summary(&self) -> GroupSummary {
        let area_cm2 = self.area_m2 as f64 * 1e4;
        let dense = self.dense.num_strands();
        GroupSummary {
            group: self.kind.name().to_string(),
            guides: self.guides.num_strands(),
            dense,
            area_cm2,
            dense_per_cm2: if area_cm2 > 0.0 { dense as f64 / area_cm2 } else { 0.0 },
        }
    }

    /// The dense strands with their mean colours (linear) and root UVs.
    fn dense_groom(&self) -> Groom {
        let mut g = Groom::new(self.dense.clone());
        if self.colours.len() == self.dense.num_strands() && !self.colours.is_empty() {
            g.colors =
                Some(StrandColors { rgb: self.colours.iter().map(|c| c.mean()).collect(), space: ColorSpace::Linear });
        }
        g.root_uv = self.root_uv.clone();
        g
    }
}

/// Everything a command writes into a folder. Fields a command does not have stay `None` /
/// empty, and the files made from them are skipped.
#[derive(Default)]
pub struct Contents<'a> {
    /// The command writing the folder (recorded in `folder.json`).
    pub written_by: &'a str,
    pub prompt: &'a str,
    pub head: Option<&'a Head>,
    /// The prompt's decisions and ignored words (head.json).
    pub decisions: &'a [Decision],
    pub ignored: &'a [String],
    pub spec: Option<&'a Spec>,
    pub config: Option<&'a Config>,
    pub groups: Vec<HairGroup<'a>>,
    pub nst: Option<&'a strandhead_codec::Nst>,
    /// Command-specific files (name, bytes): edits.json, metrics.json, …
    pub extra: Vec<(String, Vec<u8>)>,
}

/// An empty strand set, for groups without dense strands.
pub fn no_strands() -> &'static StrandSet {
    static EMPTY: std::sync::OnceLock<StrandSet> = std::sync::OnceLock::new();
    EMPTY.get_or_init(StrandSet::new)
}

impl<'a> Contents<'a> {
    /// The contents of a finished pipeline run (generate, and edit / transfer, which build a
    /// [`Generated`] of their own): head, spec, config, NST and the scalp group.
    pub fn generated(g: &'a Generated, config: &'a Config, written_by: &'a str) -> Self {
        let scalp = HairGroup {
            kind: GroupKind::Scalp,
            guides: &g.guides.strands,
            dense: g.dense.as_ref().map_or(no_strands(), |d| &d.strands),
            root_uv: g.dense.as_ref().map(|d| d.roots.iter().map(|r| r.uv.to_array()).collect()),
            colours: &g.colours,
            area_m2: g.head.scalp.area,
        };
        Contents {
            written_by,
            prompt: &g.spec.prompt,
            head: Some(&g.head),
            decisions: &g.spec.decisions,
            ignored: &g.spec.ignored,
            spec: Some(&g.spec),
            config: Some(config),
            groups: vec![scalp],
            nst: g.nst.as_ref(),
            extra: Vec::new(),
        }
    }

    /// The scalp group, if any.
    pub fn scalp(&self) -> Option<&HairGroup<'_>> {
        self.groups.iter().find(|g| g.kind == GroupKind::Scalp)
    }
}

/// When a file is written: the stages are timed separately (`report.json`'s `timings_s`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Data files.
    Write,
    /// preview.png.
    Preview,
    /// turntable.gif.
    Turntable,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Write => "write",
            Stage::Preview => "preview",
            Stage::Turntable => "turntable",
        }
    }
}

/// How the writer runs.
#[derive(Clone, Debug)]
pub struct WriteOptions {
    pub output: OutputConfig,
    /// Write preview.png.
    pub preview: bool,
    /// Write turntable.gif.
    pub turntable: bool,
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self { output: OutputConfig::default(), preview: true, turntable: true }
    }
}

/// One file (or a few files written together) of the folder. See the crate docs for how
/// to add one.
pub trait OutputFile: Sync {
    /// A label for errors and the manifest (the main file's name).
    fn name(&self) -> &'static str;
    fn stage(&self) -> Stage;
    /// Whether this folder gets the file (e.g. only when there is hair).
    fn wanted(&self, c: &Contents<'_>, o: &WriteOptions) -> bool;
    /// Writes the file(s) into `dir` (each with `strandhead_io::write_atomic` or a writer
    /// built on it).
    fn write(&self, c: &Contents<'_>, o: &WriteOptions, dir: &Path) -> Result<()>;
}

/// The files every command's folder can hold, in the order they are listed.
pub fn standard_files() -> Vec<Box<dyn OutputFile>> {
    vec![
        Box::new(HeadFiles),
        Box::new(SpecJson),
        Box::new(ConfigToml),
        Box::new(NstFile),
        Box::new(GroupData),
        Box::new(GroupPly),
        Box::new(HairUsda),
        Box::new(PreviewPng),
        Box::new(TurntableGif),
    ]
}

fn write_bytes(dir: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    strandhead_io::write_atomic(&dir.join(name), bytes).with_context(|| format!("writing {name}"))
}

struct HeadFiles;
impl OutputFile for HeadFiles {
    fn name(&self) -> &'static str {
        "head.obj"
    }
    fn stage(&self) -> Stage {
        Stage::Write
    }
    fn wanted(&self, c: &Contents<'_>, _: &WriteOptions) -> bool {
        c.head.is_some()
    }
    fn write(&self, c: &Contents<'_>, _: &WriteOptions, dir: &Path) -> Result<()> {
        let head = c.head.context("no head")?;
        crate::head_files::write_head_files(dir, c.prompt, head, c.decisions, c.ignored)
    }
}

struct SpecJson;
impl OutputFile for SpecJson {
    fn name(&self) -> &'static str {
        "spec.json"
    }
    fn stage(&self) -> Stage {
        Stage::Write
    }
    fn wanted(&self, c: &Contents<'_>, _: &WriteOptions) -> bool {
        c.spec.is_some()
    }
    fn write(&self, c: &Contents<'_>, _: &WriteOptions, dir: &Path) -> Result<()> {
        write_bytes(dir, "spec.json", (serde_json::to_string_pretty(&c.spec)? + "\n").as_bytes())
    }
}

struct ConfigToml;
impl OutputFile for ConfigToml {
    fn name(&self) -> &'static str {
        "config.toml"
    }
    fn stage(&self) -> Stage {
        Stage::Write
    }
    fn wanted(&self, c: &Contents<'_>, _: &WriteOptions) -> bool {
        c.config.is_some()
    }
    fn write(&self, c: &Contents<'_>, _: &WriteOptions, dir: &Path) -> Result<()> {
        write_bytes(dir, "config.toml", c.config.context("no config")?.to_toml().as_bytes())
    }
}

struct NstFile;
impl OutputFile for NstFile {
    fn name(&self) -> &'static str {
        "nst.safetensors"
    }
    fn stage(&self) -> Stage {
        Stage::Write
    }
    fn wanted(&self, c: &Contents<'_>, _: &WriteOptions) -> bool {
        c.nst.is_some()
    }
    fn write(&self, c: &Contents<'_>, _: &WriteOptions, dir: &Path) -> Result<()> {
        c.nst.context("no nst")?.save(&dir.join("nst.safetensors")).context("writing nst.safetensors")
    }
}

/// `<stem>_guides.data` and `<stem>.data` of every group (the scalp's even when it is bald,
/// so readers always find them).
struct GroupData;
impl OutputFile for GroupData {
    fn name(&self) -> &'static str {
        "hair.data"
    }
    fn stage(&self) -> Stage {
        Stage::Write
    }
    fn wanted(&self, c: &Contents<'_>, _: &WriteOptions) -> bool {
        !c.groups.is_empty()
    }
    fn write(&self, c: &Contents<'_>, _: &WriteOptions, dir: &Path) -> Result<()> {
        c.groups.par_iter().try_for_each(|g| -> Result<()> {
            let (gf, df) = (g.kind.guides_file(), g.kind.dense_file());
            strandhead_io::write_strands(dir.join(&gf), g.guides).with_context(|| format!("writing {gf}"))?;
            strandhead_io::write_strands(dir.join(&df), g.dense).with_context(|| format!("writing {df}"))
        })
    }
}

/// `<stem>.ply`: the dense strands of every group with colours and root UVs (binary).
struct GroupPly;
impl OutputFile for GroupPly {
    fn name(&self) -> &'static str {
        "hair.ply"
    }
    fn stage(&self) -> Stage {
        Stage::Write
    }
    fn wanted(&self, c: &Contents<'_>, _: &WriteOptions) -> bool {
        !c.groups.is_empty()
    }
    fn write(&self, c: &Contents<'_>, _: &WriteOptions, dir: &Path) -> Result<()> {
        c.groups.par_iter().try_for_each(|g| -> Result<()> {
            let f = g.kind.ply_file();
            strandhead_io::write_groom(dir.join(&f), &g.dense_groom()).with_context(|| format!("writing {f}"))
        })
    }
}

/// Most dense strands `hair.usda` shows per group (ASCII USD of every dense strand would be
/// hundreds of megabytes; the binary files carry them all).
pub const USD_DISPLAY_STRANDS: usize = 5000;

/// `hair.usda`: the head mesh and, per group, a display subset of the dense strands (drawn
/// wider so that it covers the scalp as the full density does) and the guides.
struct HairUsda;
impl OutputFile for HairUsda {
    fn name(&self) -> &'static str {
        "hair.usda"
    }
    fn stage(&self) -> Stage {
        Stage::Write
    }
    fn wanted(&self, c: &Contents<'_>, _: &WriteOptions) -> bool {
        !c.groups.is_empty()
    }
    fn write(&self, c: &Contents<'_>, _: &WriteOptions, dir: &Path) -> Result<()> {
        let opts = UsdOptions::default();
        let mut grooms: Vec<(String, Groom)> = Vec::new();
        for g in &c.groups {
            let full = g.dense_groom();
            let n = full.strands.num_strands();
            let step = n.div_ceil(USD_DISPLAY_STRANDS).max(1);
            let mut shown = full.filter(|i| i % step == 0);
            // Same coverage with fewer strands: widths grow by the thinning factor.
            let width = opts.default_width * step as f32;
            shown.widths = Some(vec![width; shown.strands.num_strands()]);
            grooms.push((g.kind.prim_name().to_string(), shown));
            grooms.push((format!("{}Guides", g.kind.prim_name()), Groom::new(g.guides.clone())));
        }
        let curves: Vec<UsdCurves<'_>> = grooms.iter().map(|(n, g)| UsdCurves { name: n, groom: g }).collect();
        let skin;
        let head_mesh = match c.head {
            Some(h) => {
                skin = vec![h.skin_srgb; h.mesh.positions.len()];
                Some(UsdMesh {
                    name: "Head",
                    mesh: &h.mesh,
                    normals: Some(&h.normals),
                    colors: Some(VertexColors { rgb: &skin, space: ColorSpace::Srgb }),
                })
            }
            None => None,
        };
        let bytes = strandhead_io::usda::encode_stage(head_mesh.as_ref(), &curves, &opts, "hair.usda")?;
        write_bytes(dir, "hair.usda", &bytes)
    }
}

/// The head and an evenly spread subset of at most `max` dense strands of every group, with
/// their root→tip colours.
pub fn preview_scene(c: &Contents<'_>, max: usize) -> Result<(strandhead_render::Scene, glam::Vec3, f32)> {
    let head = c.head.context("a preview needs the head")?;
    let mut strands = StrandSet::new();
    let (mut roots, mut tips) = (Vec::new(), Vec::new());
    for g in &c.groups {
        let (sub, keep) = preview::stride_subset(g.dense, max);
        for i in 0..sub.num_strands() {
            strands.push_strand(sub.strand(i));
        }
        let colour = |i: usize| g.colours.get(i).copied().unwrap_or(StrandColour { root: [0.05; 3], tip: [0.05; 3] });
        roots.extend(keep.iter().map(|&i| colour(i).root));
        tips.extend(keep.iter().map(|&i| colour(i).tip));
    }
    Ok(preview::hair_scene(&head.mesh, head.skin_srgb, &strands, &roots, &tips)?)
}

struct PreviewPng;
impl OutputFile for PreviewPng {
    fn name(&self) -> &'static str {
        "preview.png"
    }
    fn stage(&self) -> Stage {
        Stage::Preview
    }
    fn wanted(&self, c: &Contents<'_>, o: &WriteOptions) -> bool {
        o.preview && c.head.is_some() && !c.groups.is_empty()
    }
    fn write(&self, c: &Contents<'_>, o: &WriteOptions, dir: &Path) -> Result<()> {
        let (scene, ctr, r) = preview_scene(c, o.output.preview_strands)?;
        let imgs = preview::shaded_views(&scene, ctr, r, &preview::FOUR_VIEWS, o.output.preview_size)?;
        Image::grid(&imgs, 4)?.save_png(&dir.join("preview.png")).context("writing preview.png")
    }
}

struct TurntableGif;
impl OutputFile for TurntableGif {
    fn name(&self) -> &'static str {
        "turntable.gif"
    }
    fn stage(&self) -> Stage {
        Stage::Turntable
    }
    fn wanted(&self, c: &Contents<'_>, o: &WriteOptions) -> bool {
        o.turntable && o.output.turntable_frames > 0 && c.head.is_some() && !c.groups.is_empty()
    }
    fn write(&self, c: &Contents<'_>, o: &WriteOptions, dir: &Path) -> Result<()> {
        let (scene, ctr, r) = preview_scene(c, o.output.turntable_strands)?;
        let n = o.output.turntable_frames;
        let imgs = preview::shaded_views(&scene, ctr, r, &preview::turntable_views(n), o.output.turntable_size)?;
        save_gif(&imgs, (200 / n.max(1)).clamp(4, 50) as u16, &dir.join("turntable.gif"))
            .context("writing turntable.gif")
    }
}

/// Writes the folder `out` from `c` with `files` (usually [`standard_files`]): stage by
/// stage, the files of a stage in parallel, then the extra files, `report.json` (when
/// `report` is given: its `timings_s` gain the stages and its `hair_groups` the density of
/// every group) and `folder.json`; the folder appears under `out` only when all is written.
pub fn write_folder(
    out: &Path,
    c: &Contents<'_>,
    report: Option<&mut Report>,
    o: &WriteOptions,
    progress: &mut dyn Progress,
    cancel: &AtomicBool,
) -> Result<Manifest> {
    write_folder_with(&standard_files(), out, c, report, o, progress, cancel)
}

/// [`write_folder`] with another list of files.
pub fn write_folder_with(
    files: &[Box<dyn OutputFile>],
    out: &Path,
    c: &Contents<'_>,
    mut report: Option<&mut Report>,
    o: &WriteOptions,
    progress: &mut dyn Progress,
    cancel: &AtomicBool,
) -> Result<Manifest> {
    let staging = Staging::new(out)?;
    let dir = staging.path();
    for stage in [Stage::Write, Stage::Preview, Stage::Turntable] {
        let todo: Vec<&dyn OutputFile> =
            files.iter().map(|f| f.as_ref()).filter(|f| f.stage() == stage && f.wanted(c, o)).collect();
        if todo.is_empty() {
            continue;
        }
        if cancel.load(Ordering::Relaxed) {
            bail!("interrupted; nothing was written to {}", out.display());
        }
        progress.start(stage.name(), 0);
        let t = Instant::now();
        todo.par_iter()
            .try_for_each(|f| f.write(c, o, dir).with_context(|| format!("{}: {}", out.display(), f.name())))?;
        let s = t.elapsed().as_secs_f64();
        progress.finish(stage.name(), s);
        if let Some(r) = report.as_deref_mut() {
            r.timings_s.insert(stage.name().to_string(), s);
        }
    }
    for (name, bytes) in &c.extra {
        write_bytes(dir, name, bytes)?;
    }
    let groups: Vec<GroupSummary> = c.groups.iter().map(HairGroup::summary).collect();
    if let Some(r) = report {
        r.hair_groups = groups.clone();
        write_bytes(dir, "report.json", (serde_json::to_string_pretty(r)? + "\n").as_bytes())?;
    }
    let manifest = write_manifest(dir, c.written_by, c.prompt, groups)?;
    if cancel.load(Ordering::Relaxed) {
        bail!("interrupted; nothing was written to {}", out.display());
    }
    staging.commit()?;
    Ok(manifest)
}

/// Writes `folder.json` into `dir` (a staging folder holding every other file), listing
/// the files there; commands with a layout of their own (simulate) call this last.
pub fn write_manifest(dir: &Path, written_by: &str, prompt: &str, groups: Vec<GroupSummary>) -> Result<Manifest> {
    let mut manifest = Manifest {
        format_version: FORMAT_VERSION,
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        written_by: written_by.to_string(),
        prompt: prompt.to_string(),
        groups,
        files: list_files(dir)?,
    };
    manifest.files.retain(|f| f.name != MANIFEST);
    write_bytes(dir, MANIFEST, (serde_json::to_string_pretty(&manifest)? + "\n").as_bytes())?;
    Ok(manifest)
}

/// Every file under `dir` (recursively), sorted by name, with its size and what it holds.
fn list_files(dir: &Path) -> Result<Vec<FileEntry>> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<FileEntry>) -> Result<()> {
        for e in std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))? {
            let e = e?;
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out)?;
            } else {
                let name = p.strip_prefix(root).unwrap_or(&p).to_string_lossy().replace('\\', "/");
                let holds = layout::describe(&name).unwrap_or_default();
                out.push(FileEntry { bytes: e.metadata()?.len(), name, holds });
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out)?;
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}
