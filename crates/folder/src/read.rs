//! The one folder reader: the head rebuilt from head.json's attributes (deterministic), the
//! spec, config, seed and report, the strands of each hair group, and the manifest. Every
//! error names the file and what is wrong with it.

use crate::layout::{GroupKind, Manifest, MANIFEST};
use anyhow::{anyhow, bail, Context, Result};
use std::path::{Path, PathBuf};
use strandhead_geom::StrandSet;
use strandhead_head::{Assets, Head};
use strandhead_pipeline::metrics::{measure_guides, BoxBounds, Metrics};
use strandhead_pipeline::Config;
use strandhead_spec::head_words::HeadSpec;
use strandhead_spec::Spec;

fn check_dir(dir: &Path) -> Result<()> {
    if !dir.is_dir() {
        bail!("{}: not a folder", dir.display());
    }
    Ok(())
}

/// A JSON file of the folder, parsed.
pub fn read_json(dir: &Path, name: &str) -> Result<serde_json::Value> {
    let p = dir.join(name);
    let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not JSON", p.display()))
}

/// The head attributes of a folder (head.json's `attributes`).
pub fn read_head_spec(dir: &Path) -> Result<HeadSpec> {
    check_dir(dir)?;
    let p = dir.join("head.json");
    let v = read_json(dir, "head.json")?;
    let attrs = v.get("attributes").cloned().ok_or_else(|| anyhow!("{}: no \"attributes\"", p.display()))?;
    serde_json::from_value(attrs).with_context(|| format!("{}: \"attributes\" is not a head spec", p.display()))
}

/// The head of a folder, rebuilt from head.json (the build is deterministic).
pub fn read_head(dir: &Path, assets: &Assets) -> Result<Head> {
    let spec = read_head_spec(dir)?;
    Head::build(&spec, assets).with_context(|| format!("rebuilding the head from {}", dir.join("head.json").display()))
}

/// A group's guide strands (required, finite).
pub fn read_guides(dir: &Path, kind: GroupKind) -> Result<StrandSet> {
    let p = dir.join(kind.guides_file());
    let s = strandhead_io::read_strands(&p).with_context(|| format!("reading {}", p.display()))?;
    s.check_finite().with_context(|| format!("{}", p.display()))?;
    Ok(s)
}

/// A group's dense strands (empty when the folder has none).
pub fn read_dense(dir: &Path, kind: GroupKind) -> Result<StrandSet> {
    let p = dir.join(kind.dense_file());
    if !p.is_file() {
        return Ok(StrandSet::new());
    }
    strandhead_io::read_strands(&p).with_context(|| format!("reading {}", p.display()))
}

/// folder.json, if the folder has one (folders of older versions do not).
pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>> {
    let p = dir.join(MANIFEST);
    if !p.is_file() {
        return Ok(None);
    }
    let m: Manifest = serde_json::from_value(read_json(dir, MANIFEST)?)
        .with_context(|| format!("{}: not a strandhead folder manifest", p.display()))?;
    if m.format_version > crate::FORMAT_VERSION {
        bail!(
            "{}: folder format {} is newer than this strandhead understands ({}); update strandhead",
            p.display(),
            m.format_version,
            crate::FORMAT_VERSION
        );
    }
    Ok(Some(m))
}

/// A folder written by generate / edit / transfer / hair, read back.
pub struct ReadFolder {
    pub dir: PathBuf,
    pub spec: Spec,
    pub head: Head,
    /// The scalp guides.
    pub guides: StrandSet,
    /// How many dense scalp strands the folder holds.
    pub dense_count: usize,
    /// config.toml (the defaults when absent).
    pub config: Config,
    /// report.json's seed (0 when absent).
    pub seed: u64,
    pub manifest: Option<Manifest>,
}

impl ReadFolder {
    pub fn read(dir: &Path, assets: &Assets) -> Result<Self> {
        check_dir(dir)?;
        let spec: Spec = serde_json::from_value(read_json(dir, "spec.json")?)
            .with_context(|| format!("{}: not a strandhead spec", dir.join("spec.json").display()))?;
        let head = read_head(dir, assets)?;
        let guides = read_guides(dir, GroupKind::Scalp)?;
        let manifest = read_manifest(dir)?;
        // The manifest knows the count; older folders are counted from the file.
        let counted = manifest.as_ref().and_then(|m| m.groups.iter().find(|g| g.group == GroupKind::Scalp.name()));
        let dense_count = match counted {
            Some(g) => g.dense,
            None => read_dense(dir, GroupKind::Scalp)?.num_strands(),
        };
        let cp = dir.join("config.toml");
        let config = match std::fs::read_to_string(&cp) {
            Ok(t) => Config::from_toml(&t, &cp.display().to_string())?,
            Err(_) => Config::default(),
        };
        let seed = read_json(dir, "report.json").ok().and_then(|v| v.get("seed").and_then(|s| s.as_u64())).unwrap_or(0);
        Ok(Self { dir: dir.to_path_buf(), spec, head, guides, dense_count, config, seed, manifest })
    }
}

/// The metrics of a folder recomputed from its files alone (head from head.json, hair spec
/// from spec.json, guides from hair_guides.data, L_bbox's box from report.json).
pub fn evaluate(dir: &Path, assets: &Assets) -> Result<Metrics> {
    check_dir(dir)?;
    let spec: Spec =
        serde_json::from_value(read_json(dir, "spec.json")?).context("spec.json: not a strandhead spec")?;
    let bbox: Option<BoxBounds> = match read_json(dir, "report.json") {
        Ok(r) => r.get("bbox").cloned().and_then(|b| serde_json::from_value(b).ok()),
        Err(_) => None,
    };
    let guides = read_guides(dir, GroupKind::Scalp)?;
    let head = read_head(dir, assets)?;
    Ok(measure_guides(&head, &guides, &spec.hair, bbox.as_ref()))
}

/// The metrics report.json claims, if it has them.
pub fn claimed_metrics(dir: &Path) -> Option<Metrics> {
    read_json(dir, "report.json")
        .ok()
        .and_then(|r| r.get("metrics").cloned())
        .and_then(|v| serde_json::from_value(v).ok())
}
