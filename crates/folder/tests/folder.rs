//! Folders written and read back through strandhead-folder on the real head assets: what
//! the writer lists is what is on disk, the reader gets back what was written, the metrics
//! recomputed from the files match report.json, the same inputs give the same bytes, and a
//! failing writer leaves the previous folder untouched.

use std::path::Path;
use std::sync::atomic::AtomicBool;
use strandhead_folder::layout::MANIFEST;
use strandhead_folder::read::{evaluate, read_dense, read_manifest};
use strandhead_folder::write::{standard_files, write_folder_with};
use strandhead_folder::{Contents, GroupKind, OutputFile, ReadFolder, Stage, WriteOptions};
use strandhead_pipeline::{Config, Generated, Regroom, Silent};

const PROMPT: &str = "A woman with long wavy chestnut brown hair";

fn assets() -> strandhead_head::Assets {
    strandhead_head::Assets::locate_or_fetch(None).expect("head assets (run `strandhead assets fetch` once)")
}

/// A small groom on the real head, as edit / transfer would make it.
fn small_run(assets: &strandhead_head::Assets, config: &Config) -> Generated {
    let spec = strandhead_spec::parse_prompt(PROMPT).unwrap();
    let head = strandhead_head::Head::build(&spec.head, assets).unwrap();
    let opts = strandhead_hair::GrowOptions { guides: 300, points: 100, seed: 1 };
    let guides = strandhead_hair::grow_guides(&head, &spec.hair, &opts).unwrap();
    let before = strandhead_pipeline::metrics::measure_guides(&head, &guides.strands, &spec.hair, None);
    let groom = strandhead_edit::Groom::new(&head, guides.strands, spec.hair.color.clone());
    strandhead_pipeline::regroom(Regroom {
        spec,
        head,
        groom: &groom,
        dense_count: 3000,
        config,
        seed: 5,
        metrics_before: before,
        projected_points: 0,
        made_by: "test",
    })
    .unwrap()
}

fn small_output() -> WriteOptions {
    let mut o = WriteOptions::default();
    o.output.preview_size = 48;
    o.output.turntable_frames = 2;
    o.output.turntable_size = 32;
    o
}

fn write(g: &mut Generated, config: &Config, out: &Path) -> strandhead_folder::Manifest {
    let mut report = g.report.clone();
    let c = Contents::generated(g, config, "test");
    let m = strandhead_folder::write_folder(
        out,
        &c,
        Some(&mut report),
        &small_output(),
        &mut Silent,
        &AtomicBool::new(false),
    )
    .unwrap();
    g.report = report;
    m
}

#[test]
fn a_written_folder_reads_back_and_lists_its_files() {
    let assets = assets();
    let config = Config::default();
    let mut g = small_run(&assets, &config);
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("avatar");
    let m = write(&mut g, &config, &out);

    // The manifest lists exactly the files on disk, with their sizes.
    let mut on_disk: Vec<(String, u64)> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_name() != MANIFEST)
        .map(|e| (e.file_name().to_string_lossy().to_string(), e.metadata().unwrap().len()))
        .collect();
    on_disk.sort();
    let listed: Vec<(String, u64)> = m.files.iter().map(|f| (f.name.clone(), f.bytes)).collect();
    assert_eq!(listed, on_disk);
    for name in [
        "head.obj",
        "scalp.obj",
        "head.json",
        "spec.json",
        "config.toml",
        "hair_guides.data",
        "hair.data",
        "hair.ply",
        "hair.usda",
        "preview.png",
        "turntable.gif",
        "report.json",
    ] {
        assert!(listed.iter().any(|(n, _)| n == name), "{name} missing: {listed:?}");
    }
    assert!(m.files.iter().filter(|f| f.name != "report.json").all(|f| !f.holds.is_empty()), "{:?}", m.files);
    assert_eq!(read_manifest(&out).unwrap().unwrap(), m);

    // Density in report.json and folder.json: dense strands over the measured scalp area.
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let groups = report["hair_groups"].as_array().unwrap();
    assert_eq!(groups.len(), 1);
    let scalp = &groups[0];
    assert_eq!(scalp["group"], "scalp");
    assert_eq!(scalp["dense"], 3000);
    let area_cm2 = g.head.scalp.area as f64 * 1e4;
    assert!((scalp["dense_per_cm2"].as_f64().unwrap() - 3000.0 / area_cm2).abs() < 1e-9);
    assert!(report["timings_s"]["write"].as_f64().unwrap() > 0.0);

    // The reader gets back what was written.
    let f = ReadFolder::read(&out, &assets).unwrap();
    assert_eq!(f.spec, g.spec);
    assert_eq!(f.guides, g.guides.strands);
    assert_eq!(f.dense_count, 3000);
    assert_eq!(f.seed, 5);
    assert_eq!(read_dense(&out, GroupKind::Scalp).unwrap(), g.dense.as_ref().unwrap().strands);
    assert_eq!(evaluate(&out, &assets).unwrap(), g.report.metrics);

    // hair.usda: the head, a display subset and the guides; the binary PLY holds every strand.
    let usda = std::fs::read_to_string(out.join("hair.usda")).unwrap();
    for prim in ["def Mesh \"Head\"", "def BasisCurves \"Hair\"", "def BasisCurves \"HairGuides\""] {
        assert!(usda.contains(prim), "{prim}");
    }
    let ply = strandhead_io::read_groom(out.join("hair.ply")).unwrap();
    assert_eq!(ply.strands.num_strands(), 3000);
    assert_eq!(ply.colors.as_ref().unwrap().rgb.len(), 3000);
}

#[test]
fn same_inputs_give_the_same_bytes_and_a_failed_write_keeps_the_old_folder() {
    let assets = assets();
    let config = Config::default();
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    let mut g = small_run(&assets, &config);
    write(&mut g, &config, &a);
    let mut g2 = small_run(&assets, &config);
    write(&mut g2, &config, &b);
    for name in ["hair.data", "hair_guides.data", "hair.ply", "hair.usda", "head.obj", "preview.png", "turntable.gif"] {
        assert!(std::fs::read(a.join(name)).unwrap() == std::fs::read(b.join(name)).unwrap(), "{name} differs");
    }

    struct Failing;
    impl OutputFile for Failing {
        fn name(&self) -> &'static str {
            "broken.bin"
        }
        fn stage(&self) -> Stage {
            Stage::Write
        }
        fn wanted(&self, _: &Contents<'_>, _: &WriteOptions) -> bool {
            true
        }
        fn write(&self, _: &Contents<'_>, _: &WriteOptions, _: &Path) -> anyhow::Result<()> {
            anyhow::bail!("disk full")
        }
    }
    let mut files = standard_files();
    files.push(Box::new(Failing));
    let before = std::fs::read(a.join("hair.data")).unwrap();
    let c = Contents::generated(&g, &config, "test");
    let e = write_folder_with(&files, &a, &c, None, &small_output(), &mut Silent, &AtomicBool::new(false)).unwrap_err();
    assert!(format!("{e:#}").contains("broken.bin") && format!("{e:#}").contains("disk full"), "{e:#}");
    assert_eq!(std::fs::read(a.join("hair.data")).unwrap(), before);
    let leftovers: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(leftovers.len(), 2, "staging folder left behind: {leftovers:?}");
    // A cancelled write leaves nothing either.
    let e = strandhead_folder::write_folder(
        &d.path().join("c"),
        &c,
        None,
        &small_output(),
        &mut Silent,
        &AtomicBool::new(true),
    )
    .unwrap_err();
    assert!(e.to_string().contains("interrupted"), "{e}");
    assert!(!d.path().join("c").exists());
}
