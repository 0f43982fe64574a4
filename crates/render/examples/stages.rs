//! Times each stage of the normal pass on the benchmark scene (head + 3000 prism strands at
//! 512²): `cargo run --release -p strandhead-render --example stages [--features real-head]`.
//! With `real-head` the head is the default MakeHuman head when the assets are available
//! (else, and without the feature, the ellipsoid stand-in).

use std::time::Instant;
use strandhead_geom::prism::{self, PrismConfig, Radius};
use strandhead_render::camera::{HeadCameraSampler, HeadNormalization};
use strandhead_render::{antialias, diff, interpolate, rasterize, shapes, RasterOptions, Topology};

/// Process CPU time (user + system) in ms, from /proc (Linux; 0 elsewhere). Under a loaded
/// machine this is a steadier measure of work than wall time.
fn cpu_ms() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) * 10.0
}

fn time<T>(name: &str, runs: usize, mut f: impl FnMut() -> T) -> T {
    let mut v = f();
    let mut t = Vec::new();
    let c0 = cpu_ms();
    for _ in 0..runs {
        let s = Instant::now();
        v = f();
        t.push(s.elapsed().as_secs_f64() * 1e3);
    }
    let cpu = (cpu_ms() - c0) / runs as f64;
    t.sort_by(f64::total_cmp);
    println!("{name:>14}: wall {:8.2} ms (median of {runs}), cpu {cpu:8.1} ms (mean)", t[runs / 2]);
    v
}

/// The default head built from the MakeHuman assets when they can be found (or fetched),
/// else the ellipsoid stand-in; with the ellipsoid the synthetic groom is rooted on (the
/// upper cranium's box for the real head).
#[cfg(feature = "real-head")]
fn bench_head() -> (strandhead_geom::TriMesh, glam::Vec3, glam::Vec3) {
    use strandhead_head::{Assets, Head};
    let real = Assets::locate_or_fetch(None)
        .map_err(|e| e.to_string())
        .and_then(|a| Head::build(&strandhead_spec::head_words::HeadSpec::default(), &a).map_err(|e| e.to_string()));
    match real {
        Ok(head) => {
            let (c, r) = shapes::cranium_ellipsoid(&head.mesh).unwrap();
            println!("head: MakeHuman default head, {} triangles", head.mesh.faces.len());
            (head.mesh, c, r)
        }
        Err(e) => {
            println!("head: ellipsoid stand-in (no MakeHuman head: {e})");
            let head = shapes::standin_head();
            let (c, r) = shapes::cranium_ellipsoid(&head).unwrap();
            (head, c, r)
        }
    }
}

/// Without the `real-head` feature: the ellipsoid stand-in and its ellipsoid.
#[cfg(not(feature = "real-head"))]
fn bench_head() -> (strandhead_geom::TriMesh, glam::Vec3, glam::Vec3) {
    println!("head: ellipsoid stand-in (build with --features real-head for the MakeHuman head)");
    let head = shapes::standin_head();
    let (c, r) = shapes::cranium_ellipsoid(&head).unwrap();
    (head, c, r)
}

fn main() {
    let (head, c, r) = bench_head();
    let groom = shapes::groom_on_ellipsoid(c, r, 3000, 100, 1);
    let mesh = prism::prismatize(&groom, Radius::Uniform(0.0019), &PrismConfig { sides: 4, center: c }).unwrap();
    let mut positions = head.positions.clone();
    let mut normals = head.vertex_normals();
    let mut faces = head.faces.clone();
    let base = positions.len() as u32;
    positions.extend_from_slice(mesh.positions());
    normals.extend_from_slice(mesh.normals());
    faces.extend(mesh.faces().iter().map(|f| f.map(|i| i + base)));
    let norm = HeadNormalization::of_mesh(&head).unwrap();
    let cam = norm.camera_to_world(&HeadCameraSampler::default().view_at(20.0, 5.0, 4.0, 42.0).camera);
    let topo = Topology::new(&faces);
    let runs = 9;
    let clip = time("project", runs, || cam.project(&positions));
    time("rasterize_nocull", runs, || rasterize(&clip, &faces, 512, 512, RasterOptions::default()).unwrap());
    let opts = RasterOptions { cull: strandhead_render::Cull::Back };
    let ras = time("rasterize", runs, || rasterize(&clip, &faces, 512, 512, opts).unwrap());
    let n3: Vec<f32> = normals.iter().flat_map(|n| n.to_array()).collect();
    let img = time("interpolate", runs, || interpolate::interpolate(&n3, 3, &faces, &ras).unwrap());
    time("antialias", runs, || antialias::antialias(&img, 3, &ras, &clip, &faces, &topo).unwrap());
    let f = time("frame", runs, || diff::Frame::new(&cam, &positions, &faces, 512, 512, opts).unwrap());
    let m = time("normal_map", runs, || diff::normal_map(&f, &normals, &faces, &topo).unwrap());
    let g: Vec<f32> = m.image.iter().map(|v| v - 0.5).collect();
    time("backward", runs, || diff::normal_map_backward(&f, &normals, &faces, &m, &g).unwrap());
}
