//! Batch folders: one output folder per prompt of a prompts file (`DIR/NNNNN-slug`, NNNNN =
//! the prompt's 0-based index among the non-empty, non-`#` lines), split into shards across
//! machines (`I/N` given, or read from Slurm job-array or Kubernetes Indexed-Job variables),
//! an index per shard (`DIR/index/shard-I-of-N.jsonl`, one JSON line per finished prompt,
//! appended and flushed as each prompt ends, so a killed shard knows what it finished) and
//! the merged `DIR/index.jsonl` with the prompts that are missing or failed.
//!
//! The runner that turns a prompt into a folder is the caller's ([`run_shard`] takes it as a
//! closure), so this module knows the layout and the bookkeeping, not the pipeline.

use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One prompt of a prompts file.
#[derive(Clone, Debug, PartialEq)]
pub struct Prompt {
    /// 0-based among the prompt lines (what shards split on).
    pub index: usize,
    pub text: String,
}

/// The prompts of a prompts file: one per line; empty lines and lines starting with `#`
/// are skipped.
pub fn read_prompts(path: &Path) -> Result<Vec<Prompt>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let prompts: Vec<Prompt> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .enumerate()
        .map(|(index, t)| Prompt { index, text: t.to_string() })
        .collect();
    if prompts.is_empty() {
        bail!("{}: no prompts (one per line; # starts a comment line)", path.display());
    }
    Ok(prompts)
}

/// A folder name from a prompt: lower-case ASCII words joined by '-', at most 48 bytes.
pub fn slug(prompt: &str) -> String {
    let mut s = String::new();
    for w in prompt.split(|c: char| !c.is_ascii_alphanumeric()).filter(|w| !w.is_empty()) {
        if s.len() + w.len() + 1 > 48 {
            break;
        }
        if !s.is_empty() {
            s.push('-');
        }
        s.push_str(&w.to_ascii_lowercase());
    }
    if s.is_empty() {
        "prompt".into()
    } else {
        s
    }
}

/// The folder of a prompt, relative to the batch folder.
pub fn prompt_folder(p: &Prompt) -> String {
    format!("{:05}-{}", p.index, slug(&p.text))
}

/// Shard `index` of `count`: the prompts with `prompt.index % count == index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub fn new(index: usize, count: usize) -> Result<Self> {
        if count == 0 || index >= count {
            bail!("shard {index}/{count}: need a count ≥ 1 and 0 ≤ index < count");
        }
        Ok(Self { index, count })
    }

    pub fn holds(&self, p: &Prompt) -> bool {
        p.index % self.count == self.index
    }

    /// `shard-I-of-N.jsonl`.
    pub fn index_file(&self) -> String {
        format!("shard-{}-of-{}.jsonl", self.index, self.count)
    }

    /// Parses `I/N`, or `auto` (the scheduler's variables, read through `var`; `count` is
    /// the count given on the command line, which Kubernetes needs).
    pub fn parse(s: &str, count: Option<usize>, var: &dyn Fn(&str) -> Option<String>) -> Result<Self> {
        if s.trim() == "auto" {
            return Self::from_scheduler(count, var);
        }
        let (i, n) = s.split_once('/').with_context(|| format!("--shard {s:?}: expected I/N (e.g. 0/4) or auto"))?;
        let i: usize = i.trim().parse().with_context(|| format!("--shard {s:?}: I is not a number"))?;
        let n: usize = n.trim().parse().with_context(|| format!("--shard {s:?}: N is not a number"))?;
        Self::new(i, n).with_context(|| format!("--shard {s}"))
    }

    /// The shard of this task of a Slurm job array (`SLURM_ARRAY_TASK_ID` − `_MIN`, divided
    /// by `_STEP` when the array has one, of `SLURM_ARRAY_TASK_COUNT`), or of a Kubernetes
    /// Indexed Job (`JOB_COMPLETION_INDEX`, of `count` or `STRANDHEAD_SHARDS`, which the
    /// manifest sets to the job's `completions`).
    pub fn from_scheduler(count: Option<usize>, var: &dyn Fn(&str) -> Option<String>) -> Result<Self> {
        let num = |name: &str| -> Result<Option<usize>> {
            match var(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse::<usize>()
                    .map(Some)
                    .map_err(|_| anyhow!("--shard auto: {name}={v:?} is not a whole number")),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let n = num("SLURM_ARRAY_TASK_COUNT")?
                .ok_or_else(|| anyhow!("--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not"))?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            if id < min || (id - min) % step != 0 {
                bail!("--shard auto: SLURM_ARRAY_TASK_ID={id} is not on the array {min}:{step}");
            }
            let n = count.unwrap_or(n);
            return Self::new((id - min) / step, n).context("--shard auto (Slurm)");
        }
        if let Some(i) = num("JOB_COMPLETION_INDEX")? {
            let n = match count {
                Some(n) => n,
                None => num("STRANDHEAD_SHARDS")?.ok_or_else(|| {
                    anyhow!("--shard auto: JOB_COMPLETION_INDEX is set; give the shard count with --shards N or STRANDHEAD_SHARDS (the Job's completions)")
                })?,
            };
            return Self::new(i, n).context("--shard auto (Kubernetes)");
        }
        bail!("--shard auto: found neither SLURM_ARRAY_TASK_ID (Slurm job array) nor JOB_COMPLETION_INDEX (Kubernetes Indexed Job); give --shard I/N")
    }
}

/// One line of an index: a prompt that finished (or failed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IndexLine {
    pub index: usize,
    pub prompt: String,
    /// The prompt's folder, relative to the batch folder.
    pub folder: String,
    /// `ok` or `failed`.
    pub status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    pub shard: String,
    /// Style, colour, length, … of the parsed prompt.
    #[serde(default)]
    pub spec: serde_json::Value,
    #[serde(default)]
    pub metrics: serde_json::Value,
    #[serde(default)]
    pub hair_groups: serde_json::Value,
    #[serde(default)]
    pub timings_s: BTreeMap<String, f64>,
    pub seconds: f64,
    pub version: String,
}

impl IndexLine {
    pub fn ok(&self) -> bool {
        self.status == "ok"
    }
}

/// Reads a JSON-lines index; lines cut short by a kill mid-write (not valid JSON) are
/// skipped and counted.
pub fn read_index(path: &Path) -> Result<(Vec<IndexLine>, usize)> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), 0)),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let mut lines = Vec::new();
    let mut torn = 0;
    for l in text.lines().filter(|l| !l.trim().is_empty()) {
        match serde_json::from_str::<IndexLine>(l) {
            Ok(v) => lines.push(v),
            Err(_) => torn += 1,
        }
    }
    Ok((lines, torn))
}

/// Appends one line to an index and flushes it to disk.
pub fn append_index(path: &Path, line: &IndexLine) -> Result<()> {
    let mut text = serde_json::to_string(line)?;
    text.push('\n');
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    // A torn line from a killed run must not swallow this one.
    if f.metadata()?.len() > 0 && !ends_with_newline(path)? {
        f.write_all(b"\n")?;
    }
    f.write_all(text.as_bytes()).and_then(|_| f.sync_data()).with_context(|| format!("appending to {}", path.display()))
}

fn ends_with_newline(path: &Path) -> Result<bool> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path)?;
    f.seek(SeekFrom::End(-1))?;
    let mut b = [0u8; 1];
    f.read_exact(&mut b)?;
    Ok(b[0] == b'\n')
}

/// The spec in a few fields, for an index line: hair style, length, curliness, colour,
/// fringe, and the head attributes as parsed.
pub fn spec_summary(spec: &strandhead_spec::Spec) -> serde_json::Value {
    let h = &spec.hair;
    serde_json::json!({
        "style": h.style.name(),
        "length_m": h.length_m,
        "c_target": h.c_target,
        "colour": h.color.name,
        "fringe": h.fringe,
        "head": spec.head,
    })
}

/// What a runner reports for one prompt that finished.
pub struct Finished {
    pub spec: serde_json::Value,
    pub metrics: serde_json::Value,
    pub hair_groups: serde_json::Value,
    pub timings_s: BTreeMap<String, f64>,
}

/// How a shard went.
#[derive(Debug, Default, PartialEq)]
pub struct ShardSummary {
    pub done_before: usize,
    pub ran: usize,
    pub failed: usize,
}

/// Runs the prompts of `shard` into `out`: skips prompts the shard's index lists as
/// finished whose folder is still there (unless `redo`), runs the others with `run`
/// (prompt, folder path) and appends a line for each as it ends. `stop` is checked before
/// each prompt (Ctrl-C); a runner error is recorded as a failed prompt and the shard goes on.
pub fn run_shard(
    prompts: &[Prompt],
    shard: Shard,
    out: &Path,
    redo: bool,
    stop: &dyn Fn() -> bool,
    run: &mut dyn FnMut(&Prompt, &Path) -> Result<Finished>,
) -> Result<ShardSummary> {
    let index_dir = out.join("index");
    std::fs::create_dir_all(&index_dir).with_context(|| format!("creating {}", index_dir.display()))?;
    let index_path = index_dir.join(shard.index_file());
    let (done, _) = read_index(&index_path)?;
    let finished: std::collections::HashSet<usize> =
        done.iter().filter(|l| l.ok() && out.join(&l.folder).join("report.json").is_file()).map(|l| l.index).collect();
    let mut summary = ShardSummary::default();
    for p in prompts.iter().filter(|p| shard.holds(p)) {
        if !redo && finished.contains(&p.index) {
            summary.done_before += 1;
            continue;
        }
        if stop() {
            bail!("interrupted after {} prompts of shard {}/{}", summary.ran, shard.index, shard.count);
        }
        let folder = prompt_folder(p);
        let t = std::time::Instant::now();
        let result = run(p, &out.join(&folder));
        let mut line = IndexLine {
            index: p.index,
            prompt: p.text.clone(),
            folder,
            status: "ok".into(),
            error: None,
            shard: format!("{}/{}", shard.index, shard.count),
            spec: serde_json::Value::Null,
            metrics: serde_json::Value::Null,
            hair_groups: serde_json::Value::Null,
            timings_s: BTreeMap::new(),
            seconds: 0.0,
            version: env!("CARGO_PKG_VERSION").to_string(),
        };
        match result {
            Ok(f) => {
                line.spec = f.spec;
                line.metrics = f.metrics;
                line.hair_groups = f.hair_groups;
                line.timings_s = f.timings_s;
            }
            Err(e) => {
                if stop() {
                    return Err(e.context(format!("prompt {} interrupted", p.index)));
                }
                summary.failed += 1;
                line.status = "failed".into();
                line.error = Some(format!("{e:#}"));
            }
        }
        line.seconds = t.elapsed().as_secs_f64();
        append_index(&index_path, &line)?;
        summary.ran += 1;
    }
    Ok(summary)
}

/// What `batch --merge` found.
#[derive(Debug, PartialEq)]
pub struct Merged {
    /// Prompts with a finished folder.
    pub ok: usize,
    /// Prompts whose last attempt failed (index, error).
    pub failed: Vec<(usize, String)>,
    /// Prompts no shard has reported.
    pub missing: Vec<usize>,
    /// The merged index.
    pub path: PathBuf,
}

/// Combines every shard index under `out/index/` into `out/index.jsonl` (one line per
/// prompt, the last attempt wins, sorted by prompt index) and lists what is missing or failed.
pub fn merge(out: &Path, prompts: &[Prompt]) -> Result<Merged> {
    let index_dir = out.join("index");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&index_dir)
        .with_context(|| format!("{}: no shard indexes (run the shards first)", index_dir.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "jsonl"))
        .collect();
    files.sort();
    let mut last: BTreeMap<usize, IndexLine> = BTreeMap::new();
    for f in &files {
        for l in read_index(f)?.0 {
            // A success is never replaced by a later failure of a redundant run.
            let keep_old = last.get(&l.index).is_some_and(|o| o.ok() && !l.ok());
            if !keep_old {
                last.insert(l.index, l);
            }
        }
    }
    let mut text = String::new();
    for l in last.values() {
        text.push_str(&serde_json::to_string(l)?);
        text.push('\n');
    }
    let path = out.join("index.jsonl");
    strandhead_io::write_atomic(&path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    let failed = last.values().filter(|l| !l.ok()).map(|l| (l.index, l.error.clone().unwrap_or_default())).collect();
    let missing = prompts.iter().map(|p| p.index).filter(|i| !last.contains_key(i)).collect();
    Ok(Merged { ok: last.values().filter(|l| l.ok()).count(), failed, missing, path })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: BTreeMap<String, String> = pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        move |k: &str| m.get(k).cloned()
    }

    #[test]
    fn shard_auto_reads_slurm_and_kubernetes_variables() {
        let slurm =
            env(&[("SLURM_ARRAY_TASK_ID", "7"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_ARRAY_TASK_MIN", "5")]);
        assert_eq!(Shard::parse("auto", None, &slurm).unwrap(), Shard { index: 2, count: 4 });
        let stepped = env(&[
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "2"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ]);
        assert_eq!(Shard::parse("auto", None, &stepped).unwrap(), Shard { index: 2, count: 3 });
        let k8s = env(&[("JOB_COMPLETION_INDEX", "3"), ("STRANDHEAD_SHARDS", "8")]);
        assert_eq!(Shard::parse("auto", None, &k8s).unwrap(), Shard { index: 3, count: 8 });
        let k8s_flag = env(&[("JOB_COMPLETION_INDEX", "3")]);
        assert_eq!(Shard::parse("auto", Some(5), &k8s_flag).unwrap(), Shard { index: 3, count: 5 });
        for (vars, want) in [
            (env(&[]), "neither SLURM_ARRAY_TASK_ID"),
            (env(&[("JOB_COMPLETION_INDEX", "3")]), "--shards N"),
            (env(&[("JOB_COMPLETION_INDEX", "9"), ("STRANDHEAD_SHARDS", "8")]), "index < count"),
            (env(&[("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_COUNT", "2")]), "not a whole number"),
            (env(&[("SLURM_ARRAY_TASK_ID", "1")]), "SLURM_ARRAY_TASK_COUNT is not"),
        ] {
            let e = format!("{:#}", Shard::parse("auto", None, &vars).unwrap_err());
            assert!(e.contains(want), "{e}");
        }
        assert_eq!(Shard::parse("1/3", None, &env(&[])).unwrap(), Shard { index: 1, count: 3 });
        assert!(Shard::parse("3/3", None, &env(&[])).is_err() && Shard::parse("a/3", None, &env(&[])).is_err());
    }

    /// Every prompt is in exactly one shard, for every shard count up to more shards than
    /// prompts.
    #[test]
    fn shards_cover_every_prompt_exactly_once() {
        let prompts: Vec<Prompt> = (0..23).map(|i| Prompt { index: i, text: format!("p{i}") }).collect();
        for n in 1..=30 {
            let mut seen = vec![0; prompts.len()];
            for i in 0..n {
                let s = Shard::new(i, n).unwrap();
                for p in prompts.iter().filter(|p| s.holds(p)) {
                    seen[p.index] += 1;
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "n = {n}: {seen:?}");
        }
    }

    fn fake_run(p: &Prompt, dir: &Path) -> Result<Finished> {
        if p.text.contains("bad") {
            bail!("cannot parse {:?}", p.text);
        }
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join("report.json"), b"{}")?;
        Ok(Finished {
            spec: serde_json::json!({"style": p.text}),
            metrics: serde_json::json!({"cs_ori": 0.9}),
            hair_groups: serde_json::json!([]),
            timings_s: BTreeMap::from([("write".to_string(), 0.1)]),
        })
    }

    /// A shard killed after two prompts (stop() turns true) resumes with the rest, running no
    /// prompt twice; its index, read back as JSON lines, lists each prompt once; a torn last
    /// line (a kill mid-write) is skipped, and the merge reports the failed and missing ones.
    #[test]
    fn a_killed_shard_resumes_without_redoing_done_prompts() {
        let d = tempfile::tempdir().unwrap();
        let file = d.path().join("prompts.txt");
        std::fs::write(&file, "# comment\na\n\nbad one\nb\nc\nd\ne\nf\n").unwrap();
        let prompts = read_prompts(&file).unwrap();
        assert_eq!(prompts.len(), 7);
        let out = d.path().join("batch");
        let shard = Shard::new(0, 2).unwrap(); // prompts 0, 2, 4, 6
        let ran = std::cell::RefCell::new(Vec::new());
        let mut runner = |p: &Prompt, dir: &Path| {
            ran.borrow_mut().push(p.index);
            fake_run(p, dir)
        };
        let e = run_shard(&prompts, shard, &out, false, &|| ran.borrow().len() >= 2, &mut runner).unwrap_err();
        assert!(e.to_string().contains("interrupted"), "{e}");
        assert_eq!(*ran.borrow(), vec![0, 2]);
        // A kill in the middle of an append.
        let index = out.join("index").join(shard.index_file());
        std::fs::OpenOptions::new().append(true).open(&index).unwrap().write_all(b"{\"index\": 4, \"pro").unwrap();
        let s = run_shard(&prompts, shard, &out, false, &|| false, &mut runner).unwrap();
        assert_eq!(*ran.borrow(), vec![0, 2, 4, 6]);
        assert_eq!(s, ShardSummary { done_before: 2, ran: 2, failed: 0 });
        let (lines, torn) = read_index(&index).unwrap();
        assert_eq!(lines.iter().map(|l| l.index).collect::<Vec<_>>(), vec![0, 2, 4, 6]);
        assert_eq!(torn, 1, "the torn line is skipped, and the next append started a line of its own");
        // Every line is valid JSON with the fields a reader needs.
        for l in std::fs::read_to_string(&index).unwrap().lines() {
            if let Ok(v) = serde_json::from_str::<serde_json::Value>(l) {
                assert!(v["folder"].is_string() && v["metrics"].is_object() && v["version"].is_string(), "{l}");
            }
        }
        // The other shard has the failing prompt (index 1 = "bad one").
        let other = Shard::new(1, 2).unwrap();
        let s = run_shard(&prompts, other, &out, false, &|| false, &mut runner).unwrap();
        assert_eq!(s, ShardSummary { done_before: 0, ran: 3, failed: 1 });
        let m = merge(&out, &prompts).unwrap();
        assert_eq!((m.ok, m.missing.clone()), (6, vec![]));
        assert_eq!(m.failed.len(), 1);
        assert!(m.failed[0].1.contains("cannot parse"));
        let (merged, _) = read_index(&m.path).unwrap();
        assert_eq!(merged.iter().map(|l| l.index).collect::<Vec<_>>(), (0..7).collect::<Vec<_>>());
        // A prompt no shard has run is missing.
        std::fs::write(&file, "a\nbad one\nb\nc\nd\ne\nf\ng\n").unwrap();
        let more = read_prompts(&file).unwrap();
        assert_eq!(merge(&out, &more).unwrap().missing, vec![7]);
    }
}
