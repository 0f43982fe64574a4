//! Growing guide strands on the scalp: the layout stage of the groom model and the entry
//! points ([`grow_guides`], [`grow_groom`]); the operators live in [`crate::groom`].
//!
//! **Centrelines**: per strand, integrate a direction field from the root. The field is the
//! root's zone's combing direction ([`Flow`]) plus gravity (after `gravity_after` metres)
//! plus a smooth per-strand noise; the strand turns toward it over `bend` metres
//! (stiffness). Each step is pushed out of the head SDF to a stand-off that grows with the
//! distance the strand has travelled over the scalp (strands rooted higher lie on top of the
//! ones they pass, which is what gives hair its volume), and out of the face volume unless a
//! fringe was asked for. Growth stops at the strand's length, at the hem's cut plane (or the
//! fringe's cut line), or at the afro's ball.
//!
//! **Clean-up** after the operators: a final push out of the head ([`HEAD_CLEARANCE`]) and
//! of the face volume ([`FACE_CLEARANCE`]), arc-length resampling to exactly P points, and
//! flyaways combed back into their neighbours ([`FLYAWAY_MARGIN`]).

use crate::groom::layout::{layout_density, zone_of, ZoneFrame};
use crate::groom::{op_impl, GroomContext, GroomState};
use crate::roots::{sample_roots, Root, ROOT_STANDOFF};
use crate::style::{Cut, Flow, StyleParams};
use crate::surface::{HeadLandmarks, HeadSurface};
use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use strandhead_geom::strands::resample_polyline_into;
use strandhead_geom::StrandSet;
use strandhead_spec::groom::{groom_of, FringeKind, Groom};
use strandhead_spec::hair_words::{HairSpec, Parting};

/// Clearance kept from the head surface by every point after the root (metres): above the
/// pipeline's 1 mm collision margin (`geometry.collision_margin_m`) with room for the
/// smoothing between pushes, so the library groom starts with L_colli = 0 and the optimiser
/// has no reason to bend it. Roots sit at [`ROOT_STANDOFF`], the same distance.
pub const HEAD_CLEARANCE: f32 = 0.0015;
/// Clearance kept from the face volume (metres): above the pipeline's 2 mm face margin.
pub const FACE_CLEARANCE: f32 = 0.0025;
/// Centreline growth keeps this far from the face volume, so the final push rarely acts.
const FACE_GROWTH_CLEARANCE: f32 = 0.004;
/// Stand-off of the centreline's hair layer before it thickens (metres): above
/// [`HEAD_CLEARANCE`], so the final push only catches the curls' inner turns.
const LAYER_BASE: f32 = 0.0019;
/// Afro: the shallowest a strand reaches into the ball, as a fraction of its thickness.
const ENV_DEPTH_MIN: f32 = 0.7;
/// Centreline samples per strand used for clumping and curling.
const FINE: usize = 400;

/// How many guides, how many points each, which seed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrowOptions {
    /// Number of guide strands (the paper's N_s = 3000).
    pub guides: usize,
    /// Points per strand (the paper's N_p = 100).
    pub points: usize,
    pub seed: u64,
}

impl Default for GrowOptions {
    fn default() -> Self {
        GrowOptions { guides: 3000, points: 100, seed: 0 }
    }
}

/// Guide strands and where they grow from.
#[derive(Clone, Debug)]
pub struct Guides {
    /// One strand per root, `points` points each, root first.
    pub strands: StrandSet,
    pub roots: Vec<Root>,
    /// Clump index of every strand.
    pub clump: Vec<u32>,
    pub params: StyleParams,
}

/// Why hair could not be grown.
#[derive(Debug, thiserror::Error)]
pub enum HairError {
    #[error("{0} guide strands requested; use 1..=200000")]
    GuideCount(usize),
    #[error("{0} points per strand requested; use 3..=1000")]
    PointCount(usize),
    #[error("{0} dense strands requested; use 1..=2000000")]
    DenseCount(usize),
    #[error("the head has no scalp triangles to grow hair on")]
    NoScalp,
}

/// Where things are on this head, for laying out the styles.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Layout {
    /// Approximate skull centre and radius.
    pub c: Vec3,
    pub r: f32,
    pub lm: HeadLandmarks,
    /// x of the parting line, if any.
    pub part_x: Option<f32>,
    /// The zones' frame (same centre and radius).
    pub frame: ZoneFrame,
}

impl Layout {
    pub(crate) fn new(head: &dyn HeadSurface, parting: Parting) -> Layout {
        let frame = ZoneFrame::new(head);
        let (c, r, lm) = (frame.c, frame.r, frame.lm);
        let part_x = match parting {
            Parting::Left => Some(c.x + 0.4 * r),
            Parting::Right => Some(c.x - 0.4 * r),
            Parting::Centre => Some(c.x),
            Parting::None => None,
        };
        Layout { c, r, lm, part_x, frame }
    }
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A smooth scalar field in about −1..1 over space: a few seeded plane waves.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SmoothNoise {
    waves: [(Vec3, f32); 4],
}

impl SmoothNoise {
    pub(crate) fn new(seed: u64, wavelength: f32) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let waves = std::array::from_fn(|_| {
            let d = Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
                .normalize_or(Vec3::X);
            let f = std::f32::consts::TAU / (wavelength * rng.gen_range(0.7..1.4));
            (d * f, rng.gen_range(0.0..std::f32::consts::TAU))
        });
        SmoothNoise { waves }
    }
    pub(crate) fn at(&self, p: Vec3) -> f32 {
        self.waves.iter().map(|(k, ph)| (k.dot(p) + ph).sin()).sum::<f32>() * 0.5
    }
}

pub(crate) fn strand_rng(seed: u64, i: usize, salt: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(
        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (i as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93) ^ salt,
    )
}

/// Grows guide strands for `spec` on `head`: its groom composition (the spec's own, or its
/// style's library preset) through the stages of [`crate::groom`].
pub fn grow_guides(head: &dyn HeadSurface, spec: &HairSpec, opt: &GrowOptions) -> Result<Guides, HairError> {
    grow_groom(head, spec, &groom_of(spec), opt)
}

/// Grows the composition `groom` (with `spec` for what the composition does not hold:
/// length class, curliness, volume and frizz as the metrics read them).
pub fn grow_groom(
    head: &dyn HeadSurface,
    spec: &HairSpec,
    groom: &Groom,
    opt: &GrowOptions,
) -> Result<Guides, HairError> {
    if opt.guides == 0 || opt.guides > 200_000 {
        return Err(HairError::GuideCount(opt.guides));
    }
    if opt.points < 3 || opt.points > 1000 {
        return Err(HairError::PointCount(opt.points));
    }
    let params = StyleParams::from_groom(spec, groom);
    if spec.is_bald() {
        return Ok(Guides { strands: StrandSet::new(), roots: Vec::new(), clump: Vec::new(), params });
    }
    if head.scalp_mesh().faces.is_empty() {
        return Err(HairError::NoScalp);
    }
    let lay = Layout::new(
        head,
        if params.flow == Flow::Side && params.parting == Parting::None { Parting::Left } else { params.parting },
    );
    let state = grow_layout(head, &params, &lay, opt)?;
    let grower = Grower::new(head, &params, lay, opt.seed);
    let ctx = GroomContext {
        head,
        params: &params,
        groom,
        frame: lay.frame,
        seed: opt.seed,
        points: opt.points,
        grower: &grower,
    };
    let mut state = state;
    for op in &groom.ops {
        op_impl(op).apply(&mut state, &ctx)?;
    }
    let mut strands_pts = crate::groom::finish(&state, &ctx);
    if params.lies_on_head() {
        comb_flyaways(&grower, &mut strands_pts, &state.roots);
    }
    let mut strands = StrandSet::with_capacity(strands_pts.len(), strands_pts.len() * opt.points);
    for s in &strands_pts {
        strands.push_strand(s);
    }
    Ok(Guides { strands, roots: state.roots, clump: state.clump, params })
}

/// The layout stage: roots (hairline field × zone densities), their zones, clumps and
/// target lengths, and the centrelines grown along the zones' flows (each smoothed and
/// pushed out of the head, [`FINE`] points).
fn grow_layout(
    head: &dyn HeadSurface,
    params: &StyleParams,
    lay: &Layout,
    opt: &GrowOptions,
) -> Result<GroomState, HairError> {
    let density = |p: Vec3, hairline: f32| root_density(params, lay, p, hairline);
    let roots = sample_roots(head, opt.guides, &density, opt.seed);
    let n = roots.len();
    if n == 0 {
        return Err(HairError::NoScalp);
    }
    // Per-root target lengths: a vertical length profile times the zones' lengths, normalised
    // to mean 1, times the groom's length.
    let length_noise = SmoothNoise::new(opt.seed ^ 0x1e57, 0.08);
    let profile: Vec<f32> = roots
        .iter()
        .map(|rt| {
            let t = smoothstep(lay.c.y - 0.2 * lay.r, lay.c.y + 0.85 * lay.r, rt.position.y);
            let vertical = params.side_length + (1.0 - params.side_length) * t;
            vertical * lay.frame.blend(rt.position, &params.zones, |z| z.length.max(0.0))
        })
        .collect();
    let mean_profile = (profile.iter().sum::<f32>() / n as f32).max(1e-6);

    // Clumps: a random subset of the (blue-noise) roots are clump centres; a clump's id is
    // its centre's index.
    let n_clumps = (n / params.clump_size.max(1)).max(1);
    let centre_pts: Vec<[f32; 3]> = roots[..n_clumps].iter().map(|r| r.position.to_array()).collect();
    let tree = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&centre_pts);
    let clump: Vec<u32> =
        roots.iter().map(|r| tree.nearest_one::<kiddo::SquaredEuclidean>(&r.position.to_array()).item as u32).collect();
    let lengths: Vec<f32> = profile
        .iter()
        .zip(&roots)
        .enumerate()
        .map(|(i, (f, rt))| {
            let mut rng = strand_rng(opt.seed, i, 0x1e);
            let mut jitter = 1.0 + 0.06 * length_noise.at(rt.position) + rng.gen_range(-0.04..0.04);
            if params.clump_length_spread > 0.0 {
                // Whole clumps longer or shorter than their neighbours (spikes of their own height).
                let mut crng = strand_rng(opt.seed, clump[i] as usize, 0x1f);
                jitter *= 1.0 + crng.gen_range(-params.clump_length_spread..params.clump_length_spread);
            }
            params.length_m * f / mean_profile * jitter
        })
        .collect();

    let grower = Grower::new(head, params, *lay, opt.seed);
    let centrelines: Vec<Vec<Vec3>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let line = grower.centreline(&roots[i], lengths[i], i, clump[i] as usize);
            let mut fine = Vec::with_capacity(FINE);
            resample_polyline_into(&line, FINE, &mut fine);
            grower.smooth(&mut fine, &roots[i]);
            fine
        })
        .collect();
    let mut strands = StrandSet::with_capacity(n, n * FINE);
    for s in &centrelines {
        strands.push_strand(s);
    }
    // Hair that ends at its own length keeps it through the curl; a hem (plane, ball)
    // decides where the rest ends.
    let fixed_length = params.cut == Cut::Length && params.envelope.is_none();
    Ok(GroomState {
        strands,
        zone: roots.iter().map(|r| zone_of(&lay.frame, r.position)).collect(),
        roots,
        clump,
        clump_centre: (0..n_clumps as u32).collect(),
        target_len: lengths.iter().map(|&l| fixed_length.then_some(l)).collect(),
        strand_channels: Vec::new(),
        point_channels: Vec::new(),
    })
}

/// A guide standing out from the head more than this beyond the median of its neighbours
/// is a flyaway (metres).
pub const FLYAWAY_MARGIN: f32 = 0.005;

/// Combs out flyaways: a strand that stands out from the head (its largest SDF value)
/// more than [`FLYAWAY_MARGIN`] beyond the median of its Delaunay neighbours in scalp UV is
/// what the eye catches as a tuft poking out of the hair (a curl that looped up, a quiff
/// strand that stood on end); it takes the mean root-relative shape of its neighbours that
/// are not flyaways themselves, then is pushed out of the head again; rounds repeat (up to twelve) while combing one
/// reveals another.
fn comb_flyaways(grower: &Grower, strands: &mut [Vec<Vec3>], roots: &[Root]) {
    let uv: Vec<_> = roots.iter().map(|r| r.uv).collect();
    let positions: Vec<Vec3> = roots.iter().map(|r| r.position).collect();
    let pairs = crate::metrics::local_pairs(&positions, &crate::metrics::delaunay_pairs(&uv));
    let mut nbrs: Vec<Vec<usize>> = vec![Vec::new(); strands.len()];
    for &(a, b) in &pairs {
        nbrs[a].push(b);
        nbrs[b].push(a);
    }
    for _ in 0..12 {
        let standoff: Vec<f32> =
            strands.par_iter().map(|s| s.iter().map(|p| grower.head.head_sdf(*p).0).fold(0.0f32, f32::max)).collect();
        let stray = crate::metrics::stray_strands(&standoff, &pairs, FLYAWAY_MARGIN);
        if stray.is_empty() {
            break;
        }
        let mut is_stray = vec![false; strands.len()];
        for &i in &stray {
            is_stray[i] = true;
        }
        let combed: Vec<(usize, Vec<Vec3>)> = stray
            .par_iter()
            .filter_map(|&i| {
                let mut good: Vec<usize> = nbrs[i].iter().copied().filter(|&k| !is_stray[k]).collect();
                if good.is_empty() {
                    good.clone_from(&nbrs[i]);
                }
                if good.is_empty() {
                    return None;
                }
                let w = 1.0 / good.len() as f32;
                let mut line: Vec<Vec3> = (0..strands[i].len())
                    .map(|j| roots[i].position + good.iter().map(|&k| strands[k][j] - strands[k][0]).sum::<Vec3>() * w)
                    .collect();
                grower.clean(&mut line, &roots[i]);
                Some((i, line))
            })
            .collect();
        for (i, line) in combed {
            strands[i] = line;
        }
    }
}

/// Root density (0..1) of a style at `p`: a soft hairline (sparser over the last 8 mm)
/// and, for a mohawk, nothing outside the strip.
pub(crate) fn root_density(params: &StyleParams, lay: &Layout, p: Vec3, hairline: f32) -> f32 {
    let mut w = 0.3 + 0.7 * smoothstep(0.0, 0.008, hairline);
    w *= layout_density(&lay.frame, &params.hairline, &params.zones, p, hairline);
    if let Some(hw) = params.strip_half_width {
        w *= 1.0 - smoothstep(hw, hw + 0.004, (p.x - lay.c.x).abs());
    }
    w
}

/// Pushes every point after the root out of the head (clearance ramping from the root's
/// own SDF value to [`HEAD_CLEARANCE`] over the first millimetres, so a root the grid puts a
/// little low does not kink short hair) and, when `avoid_face`, out of the face volume,
/// sideways. Pushes are interleaved with light smoothing of the pushed points'
/// neighbourhoods (up to [`SMOOTH_REACH`] points either side), so a strand bends smoothly
/// where a few points dipped instead of keeping spikes, and keeps its curl everywhere else;
/// the last pass only pushes, so the clearance holds. A pass that moves no point ends the
/// work. Points farther from the head's bounding box than the clearance are clear without
/// asking the SDF (it is at least that distance there): hanging hair, mostly.
pub(crate) fn push_out(
    head: &dyn HeadSurface,
    pts: &mut [Vec3],
    normal: Vec3,
    avoid_face: bool,
    centre_x: f32,
    (blo, bhi): (Vec3, Vec3),
) {
    let n = pts.len();
    if n < 2 {
        return;
    }
    // Outside `head_bounds` (the head's box, computed once by the caller) by more than the
    // clearance no point needs pushing. The face volume reaches forward of the head but lies
    // within its x and y extent.
    let slack = 0.002;
    let far_from_head = |p: Vec3, want: f32| {
        let d = (blo - p).max(p - bhi).max(Vec3::ZERO);
        d.length() > want + slack
    };
    let far_from_face = |p: Vec3| {
        let d = (blo - p).max(p - bhi).max(Vec3::ZERO);
        d.x.max(d.y) > FACE_CLEARANCE + slack
    };
    let v0 = head.head_sdf(pts[0]).0.min(HEAD_CLEARANCE);
    let mut arc = vec![0.0f32; n];
    for j in 1..n {
        arc[j] = arc[j - 1] + pts[j].distance(pts[j - 1]);
    }
    // Short hair has its points a fraction of a millimetre apart, where a push of the same
    // size is a kink: give it more push/smooth rounds.
    let passes = if arc[n - 1] < 0.03 { 7 } else { 3 };
    let mut hit = vec![false; n];
    for pass in 0..passes {
        hit.fill(false);
        let mut moved = false;
        for j in 1..n {
            let ramp = smoothstep(0.0, 0.004, arc[j]);
            let want = v0 * (1.0 - ramp) + HEAD_CLEARANCE * ramp;
            let mut p = pts[j];
            let mut clear = far_from_head(p, want);
            if clear && (!avoid_face || far_from_face(p)) {
                continue;
            }
            for _ in 0..if clear { 0 } else { 6 } {
                let (v, g) = head.head_sdf(p);
                if v >= want {
                    clear = true;
                    break;
                }
                p += g.normalize_or(normal) * (want - v);
            }
            if avoid_face {
                let moved = out_of_face(head, p, FACE_CLEARANCE, centre_x);
                // Re-query the head only when the face push moved the point or the loop above
                // ran out of rounds; otherwise the answer is the one just computed (a quarter of
                // the SDF queries of dense growth).
                if moved != p || !clear {
                    p = moved;
                    let (v, g) = head.head_sdf(p);
                    if v < want {
                        p += g.normalize_or(normal) * (want - v);
                    }
                }
            }
            if p != pts[j] {
                hit[j] = true;
                moved = true;
            }
            pts[j] = p;
        }
        if !moved {
            break;
        }
        if pass + 1 < passes && n > 2 {
            let prev = pts.to_vec();
            let mut last_hit: Option<usize> = None;
            let mut next_hit = (0..n).find(|&k| hit[k]);
            for j in 1..n - 1 {
                if hit[j] {
                    last_hit = Some(j);
                }
                if next_hit.is_some_and(|k| k < j) {
                    next_hit = (j..n).find(|&k| hit[k]);
                }
                let near =
                    last_hit.is_some_and(|k| j - k <= SMOOTH_REACH) || next_hit.is_some_and(|k| k - j <= SMOOTH_REACH);
                if near {
                    pts[j] = prev[j] * 0.5 + (prev[j - 1] + prev[j + 1]) * 0.25;
                }
            }
        }
    }
}

/// How many points either side of a pushed point [`push_out`] smooths.
const SMOOTH_REACH: usize = 3;

/// Moves `p` out of the face volume to `clearance`, sideways rather than forward (the
/// nearest way out of the volume's front is toward the face, which is no way out).
fn out_of_face(head: &dyn HeadSurface, mut p: Vec3, clearance: f32, centre_x: f32) -> Vec3 {
    for _ in 0..4 {
        let (fv, fg) = head.face_sdf(p);
        if fv >= clearance {
            break;
        }
        let mut dir = fg.normalize_or(Vec3::Y);
        if dir.z > 0.5 || dir.y > 0.5 {
            let side = if p.x >= centre_x { 1.0 } else { -1.0 };
            dir = Vec3::new(side, 0.15, 0.0).normalize();
        }
        p += dir * (clearance - fv + 0.0005);
    }
    p
}

/// The state a growing strand needs.
pub(crate) struct Grower<'a> {
    head: &'a dyn HeadSurface,
    p: &'a StyleParams,
    lay: Layout,
    seed: u64,
    /// Ponytail / bun tie point (on the head, lifted) and its outward normal.
    tie: (Vec3, Vec3),
    /// Direction-noise amplitude: the style's, reduced for straight hair whose
    /// curvature budget (C_target) leaves little room for wiggle.
    noise: f32,
    /// Rounded volume: ellipsoid centre, semi-axes and thickness outside the skull (afro).
    envelope: Option<(Vec3, Vec3, f32)>,
    /// Varies the envelope and the hem per place, so outlines are not ruled.
    outline_noise: SmoothNoise,
    /// The head's bounding box (for [`push_out`]).
    bounds: (Vec3, Vec3),
}

impl<'a> Grower<'a> {
    fn new(head: &'a dyn HeadSurface, p: &'a StyleParams, lay: Layout, seed: u64) -> Self {
        let dir = match p.flow {
            Flow::Bun => Vec3::new(0.0, 0.8, -0.6),
            _ => Vec3::new(0.0, 0.15, -1.0),
        }
        .normalize();
        // Walk from outside toward the skull centre to the surface.
        let mut q = lay.c + dir * lay.r * 2.0;
        for _ in 0..60 {
            let (v, g) = head.head_sdf(q);
            if v.abs() < 1e-4 {
                break;
            }
            q -= g.normalize_or(dir) * v;
        }
        let (_, g) = head.head_sdf(q);
        let n = g.normalize_or(dir);
        let noise = p.noise * (p.c_target / 0.05).clamp(0.3, 1.0);
        let envelope = p.envelope.map(|t| {
            // Strands reach ENV_DEPTH_MIN..1 of the thickness: the mean reach is the asked one.
            let t = t / (0.5 * (1.0 + ENV_DEPTH_MIN));
            let (lo, hi) =
                head.scalp_mesh().bounds().unwrap_or((lay.c - Vec3::splat(lay.r), lay.c + Vec3::splat(lay.r)));
            let half = 0.5 * (hi - lo);
            let centre = Vec3::new(lay.c.x, lay.c.y + 0.1 * lay.r, 0.5 * (lo.z + hi.z) - 0.05 * lay.r);
            let semi = Vec3::new(half.x + t, (lay.lm.crown.y - centre.y) + t, half.z + t);
            (centre, semi, t)
        });
        let outline_noise = SmoothNoise::new(seed ^ 0x0e7e, 0.09);
        Grower {
            head,
            p,
            lay,
            seed,
            tie: (q + n * 0.006, n),
            noise,
            envelope,
            outline_noise,
            bounds: head.head_bounds(),
        }
    }

    /// Stand-off from the head after travelling `s` metres.
    fn layer(&self, s: f32, volume: f32) -> f32 {
        let v = volume.max(0.0);
        ROOT_STANDOFF
            + clearance_at(s, LAYER_BASE - ROOT_STANDOFF)
            + (self.p.layer_rate * v * s).min(self.p.max_layer * v)
    }

    /// True when this root grows a fringe over the forehead.
    fn is_fringe(&self, root: &Root) -> bool {
        let q = root.position - self.lay.c;
        if !(self.p.fringe && q.z > 0.45 * self.lay.r && q.x.abs() < 0.75 * self.lay.r) {
            return false;
        }
        // A sparse (wispy) fringe: only a share of the front roots fall forward; the rest
        // are combed back with the top. The draw is keyed by the root's place, so guides
        // and dense strands agree.
        let share = self.p.fringe_shape.map_or(1.0, |f| f.density);
        share >= 1.0 || {
            let key = (root.uv.x.to_bits() as usize).wrapping_mul(31) ^ (root.uv.y.to_bits() as usize);
            strand_rng(self.seed, key, 0xf1e).gen::<f32>() < share
        }
    }

    /// The flow a root's hair is combed along: its zone's, else the layout's.
    fn flow_of(&self, root: &Root) -> Flow {
        let zone = zone_of(&self.lay.frame, root.position);
        self.p.zones.get(zone).flow.unwrap_or(self.p.flow)
    }

    /// The fringe's combing direction for a root `rq` from the skull centre.
    fn fringe_dir(&self, rq: Vec3) -> Vec3 {
        let r = self.lay.r;
        match self.p.fringe_shape.map(|f| f.kind) {
            Some(FringeKind::Curtain) => {
                // Parted in the centre, sweeping out to both sides.
                let side = if rq.x >= 0.0 { 1.0 } else { -1.0 };
                Vec3::new(side * (0.45 + 1.1 * rq.x.abs() / r), -0.8, 0.55)
            }
            Some(FringeKind::SideSwept) => {
                let side = if self.lay.part_x.is_some_and(|px| px < self.lay.c.x) { 1.0 } else { -1.0 };
                Vec3::new(side * 0.9 + rq.x * 0.3 / r, -0.65, 0.55)
            }
            _ => Vec3::new(rq.x * 0.6 / r, -0.9, 0.6),
        }
    }

    /// Height where a fringe strand rooted at `rq` (from the skull centre) is cut.
    fn fringe_cut_y(&self, rq: Vec3) -> f32 {
        let r = self.lay.r;
        let f = self.p.fringe_shape.unwrap_or_default();
        let eyes = self.lay.lm.eye_left.y;
        let x = (rq.x / (0.75 * r)).clamp(-1.0, 1.0);
        match f.kind {
            // Shortest at the part, to the cheekbones (3 cm lower) at the ends.
            FringeKind::Curtain => eyes + f.above_eyes_m + 0.012 - 0.045 * x.abs(),
            // Slanting down toward the side it is swept to.
            FringeKind::SideSwept => {
                let side = if self.lay.part_x.is_some_and(|px| px < self.lay.c.x) { 1.0 } else { -1.0 };
                eyes + f.above_eyes_m + 0.008 - 0.02 * (1.0 + side * x)
            }
            _ => eyes + f.above_eyes_m,
        }
    }

    /// The combing direction at `p` for a strand from `root`, `s` metres along.
    fn field(&self, p: Vec3, root: &Root, s: f32, fringe: bool, flow: Flow) -> Vec3 {
        let (c, r) = (self.lay.c, self.lay.r);
        let q = p - c;
        let rq = root.position - c;
        let fall = smoothstep(c.y + 0.25 * r, c.y - 0.35 * r, p.y);
        let down = Vec3::NEG_Y + Vec3::new(q.x, 0.0, q.z).normalize_or_zero() * 0.05;
        if fringe {
            return self.fringe_dir(rq);
        }
        match flow {
            Flow::Whorl => {
                let whorl = c + Vec3::new(0.0, 0.55, -0.8) * r;
                let away = p - whorl;
                let radial = away.normalize_or(Vec3::NEG_Z);
                // Around the whorl the hair turns in a spiral: leaving the point in every
                // direction would bare the skin there; turning around it, each strand covers
                // its neighbours' roots.
                let axis = (whorl - c).normalize_or(Vec3::Y);
                let swirl = axis.cross(radial) * (2.5 * (-away.length() / (0.35 * r)).exp());
                let mut d = radial + swirl + Vec3::NEG_Y * 0.35;
                // Front: a small quiff lifted up and back, never into the face.
                let front = smoothstep(0.15 * r, 0.75 * r, rq.z);
                // Up *and back*: at the forehead the surface keeps the up part (a quiff), on
                // top of the head, where up is the scalp normal and would make the hair stand
                // on end, the back part is what is left after following the surface.
                let quiff = Vec3::new(rq.x.signum() * 0.25, 0.85, -0.6 + 0.3 * (1.0 - front));
                d = d.lerp(quiff, front * 0.85);
                d.lerp(down, fall * 0.6)
            }
            Flow::Parting | Flow::Back | Flow::Side | Flow::Forward => {
                let (top, back_comb) = match flow {
                    Flow::Back => (Vec3::new(rq.x * 0.25 / r, -0.25, -1.0), 1.0),
                    // Forward over the top toward the forehead (a Caesar, a bowl).
                    Flow::Forward => (Vec3::new(rq.x * 0.3 / r, -0.3, 1.0), 1.0),
                    Flow::Side => {
                        let px = self.lay.part_x.unwrap_or(c.x + 0.4 * r);
                        let side = if root.position.x > px { 1.0 } else { -1.0 };
                        (Vec3::new(side, -0.15, -0.35), 0.0)
                    }
                    _ => match self.lay.part_x {
                        Some(px) => {
                            let side = if root.position.x > px { 1.0 } else { -1.0 };
                            (Vec3::new(side, -0.35, -0.15), 0.0)
                        }
                        None => (Vec3::new(rq.x * 0.3 / r, -0.4, -0.8), 1.0),
                    },
                };
                // Hair rooted at the front hairline goes back and to the side first: down
                // from there is the face.
                let front = smoothstep(0.2 * r, 0.7 * r, rq.z) * (1.0 - back_comb);
                let side = if top.x >= 0.0 { 1.0 } else { -1.0 };
                let top = top.normalize().lerp(Vec3::new(side, 0.15, -0.7).normalize(), front);
                // Hair rooted at the back falls straight down the back.
                let back = smoothstep(-0.15 * r, -0.65 * r, rq.z) * (1.0 - back_comb);
                let back_dir = Vec3::new(rq.x * 0.3 / r, -1.0, -0.25);
                let d = top.normalize().lerp(back_dir.normalize(), back);
                d.lerp(down, fall)
            }
            Flow::Up => {
                let mut d = root.normal + Vec3::Y * 0.45 + Vec3::NEG_Z * 0.2;
                if let Some(hw) = self.p.strip_half_width {
                    // A fin, not a slab: hair from the strip's edges leans in toward the
                    // midline as it rises (the scalp normal there leans out), so from the
                    // front the crest narrows to about a third of the strip's width.
                    d = root.normal + Vec3::Y * 0.6 + Vec3::NEG_Z * 0.1;
                    d.x = d.x * 0.3 - 0.9 * (p.x - c.x) / hw;
                }
                d
            }
            Flow::Radial => {
                // Out of the ball's centre; the front lifts off the forehead instead of
                // growing over the face.
                let centre = self.envelope.map_or(c - Vec3::Y * 0.25 * r, |(e, _, _)| e);
                let front = smoothstep(0.3 * r, 0.8 * r, rq.z);
                (p - centre).normalize_or(root.normal) + Vec3::Y * (0.1 + 0.6 * front)
            }
            Flow::Ponytail | Flow::Bun => {
                let to_tie = self.tie.0 - p;
                to_tie.normalize_or(Vec3::NEG_Y) + Vec3::NEG_Y * 0.05 * s.min(0.0)
            }
        }
    }

    /// Integrates the centreline of one strand.
    fn centreline(&self, root: &Root, length: f32, index: usize, clump: usize) -> Vec<Vec3> {
        let mut rng = strand_rng(self.seed, index, 0x9e0);
        // Strands of a clump share most of their noise, so neighbours stay alike.
        let mut crng = strand_rng(self.seed, clump, 0x9e1);
        let fringe = self.is_fringe(root);
        let flow = self.flow_of(root);
        let zone = *self.p.zones.get(zone_of(&self.lay.frame, root.position));
        let plane = match (self.p.cut, fringe) {
            (_, true) => Some((self.fringe_cut_y(root.position - self.lay.c), 0.0)),
            (Cut::Plane { above_chin, back_rise }, _) => Some((self.lay.lm.chin.y + above_chin, back_rise)),
            _ => None,
        };
        let max_len = if plane.is_some() || self.envelope.is_some() { 1.2 } else { length };
        // Where this strand's hem and envelope fall: a smooth field (the outline waves) plus
        // a per-strand spread (the tips feather).
        let hem_shift = self.p.hem_jitter * (0.6 * self.outline_noise.at(root.position) + rng.gen_range(-0.7..0.7));
        let env_scale = 1.0 + 0.05 * self.outline_noise.at(root.position * 1.7) + rng.gen_range(-0.025..0.025);
        // Each strand reaches its own depth into the ball: coils wind the same number of
        // turns per strand (neighbours in step by point index, CS_ori), so at a given
        // distance out their phases differ and do not line up into rings. The outline is
        // the deepest strands'.
        let env_depth = if self.envelope.is_some() { rng.gen_range(ENV_DEPTH_MIN..1.0) } else { 1.0 };
        let h = (max_len / 160.0).clamp(0.0001, 0.003);
        // Per-strand noise: two slow sinusoids in random directions.
        let rv = |r: &mut ChaCha8Rng| Vec3::new(r.gen_range(-1.0..1.0), r.gen_range(-1.0..1.0), r.gen_range(-1.0..1.0));
        let n1 = rv(&mut crng) * 0.85 + rv(&mut rng) * 0.3;
        let n2 = rv(&mut crng) * 0.85 + rv(&mut rng) * 0.3;
        let (f1, f2) = (crng.gen_range(15.0..35.0), crng.gen_range(30.0..60.0));
        let (ph1, ph2) = (crng.gen_range(0.0..6.3), crng.gen_range(0.0..6.3));

        let mut pts = vec![root.position];
        let n0 = root.normal;
        let comb = {
            let f = self.field(root.position, root, 0.0, fringe, flow);
            (f - n0 * f.dot(n0)).normalize_or(n0.any_orthonormal_vector())
        };
        let lift = if fringe { 0.3 } else { (self.p.lift * zone.lift).min(1.5) };
        let mut d = (comb * lift.cos() + n0 * lift.sin()).normalize();
        let mut p = root.position;
        let mut s = 0.0f32;
        let gather = matches!(flow, Flow::Ponytail | Flow::Bun);
        let combed = matches!(
            flow,
            Flow::Whorl | Flow::Parting | Flow::Back | Flow::Side | Flow::Forward | Flow::Ponytail | Flow::Bun
        );
        // Ponytail / bun: after the tie the strand steers along a path (tail or ball).
        let mut tail: Option<(Vec3, f32, f32)> = None; // (arrival point, arc at arrival, tail length)
        let mut in_tail = false;
        let mut max_len = max_len;
        // A root the lift left below its stand-off starts its layer that much lower.
        let v_root = (self.head.head_sdf(root.position).0 - ROOT_STANDOFF).min(0.0);
        while s < max_len {
            let layer = self.layer(s, zone.volume) + v_root * (1.0 - smoothstep(0.0, 0.004, s));
            let mut t = match tail {
                Some((arrive, s0, _)) => self.tail_target(arrive, s - s0 + 3.0 * h, index) - p,
                None => self.field(p, root, s, fringe, flow),
            }
            .normalize_or(d);
            if !in_tail {
                // Front hair sets in later (it must clear the temples before it falls).
                let front = smoothstep(0.2, 0.7, (root.position.z - self.lay.c.z) / self.lay.r);
                let after = self.p.gravity_after.max(1e-4) * (1.0 + 3.0 * front);
                let g_w = self.p.gravity * smoothstep(0.0, after, s);
                t += Vec3::NEG_Y * g_w;
                t += (n1 * (s * f1 + ph1).sin() + n2 * (s * f2 + ph2).sin()) * self.noise;
            }
            let (v, g) = self.head.head_sdf(p);
            let g = g.normalize_or(n0);
            // Below the widest part of the skull, falling hair hangs free instead of
            // being combed around the jaw and neck.
            let hang = match flow {
                Flow::Parting | Flow::Back | Flow::Side | Flow::Forward => {
                    smoothstep(self.lay.c.y - 0.2 * self.lay.r, self.lay.c.y - 0.6 * self.lay.r, p.y)
                }
                _ => 0.0,
            };
            if combed && !in_tail && hang < 1.0 {
                let keep = 1.0 - hang;
                // Combed hair follows the head: the field acts along the surface, and hair
                // that has risen above its layer settles back onto it.
                t -= g * t.dot(g) * keep;
                let above = v - layer;
                if above > 0.0 {
                    t -= g * (above / 0.01).min(1.0) * 0.6 * keep;
                }
                let into = t.dot(g);
                if into < 0.0 && v < layer + 0.01 {
                    t -= g * into;
                }
            } else if v < layer + 0.01 {
                // Any hair: near the head, never aim into it.
                let into = t.dot(g);
                if into < 0.0 {
                    t -= g * into;
                }
            }
            if self.p.taper > 0.0 && hang > 0.0 && !in_tail {
                // Falling hair gathers toward an axis behind the neck.
                let axis = Vec3::new(self.lay.c.x, p.y, self.lay.c.z - 0.35 * self.lay.r);
                let off = Vec3::new(p.x - axis.x, 0.0, p.z - axis.z);
                t = t.normalize_or(d) - off / self.lay.r * (self.p.taper * hang);
            }
            let t = t.normalize_or(d);
            if in_tail {
                // The tail path is smooth already: follow it.
                d = t;
            } else {
                let rate = (h / self.p.bend.max(h)).min(1.0);
                d = (d + (t - d) * rate).normalize_or(t);
            }
            let mut next = p + d * h;
            let (v, g) = self.head.head_sdf(next);
            if v < layer {
                next += g.normalize_or(n0) * (layer - v);
            }
            if !fringe && !self.p.fringe {
                next = self.out_of_face(next, FACE_GROWTH_CLEARANCE);
            }
            let step = next.distance(p);
            d = (next - p).normalize_or(d);
            if let Some((y0, back_rise)) = plane {
                let q = next - self.lay.c;
                let side = (q.x / self.lay.r).clamp(-1.5, 1.5);
                let cut_y = y0
                    + back_rise * smoothstep(0.3 * self.lay.r, -0.8 * self.lay.r, q.z)
                    + self.p.hem_curve * side * side
                    + hem_shift;
                if next.y < cut_y && s > 0.01 {
                    break;
                }
            }
            if let Some((centre, semi, thick)) = self.envelope {
                let semi = semi - Vec3::splat(thick * (1.0 - env_depth));
                if ((next - centre) / semi).length() > env_scale && s > 0.01 {
                    break;
                }
            }
            p = next;
            s += step.max(1e-6);
            pts.push(p);
            if gather && tail.is_none() && p.distance(self.tie.0) < 0.02 {
                let remaining = match flow {
                    Flow::Ponytail => 0.28 + rng.gen_range(-0.03..0.03),
                    _ => 0.125 + rng.gen_range(-0.01..0.01),
                };
                tail = Some((p, s, remaining));
                in_tail = true;
                max_len = s + remaining;
            }
            if pts.len() > 4000 {
                break;
            }
        }
        if pts.len() < 2 {
            pts.push(root.position + root.normal * 0.001);
        }
        pts
    }

    /// Where a ponytail / bun strand that arrived at the tie at `arrive` should be `u`
    /// metres later: on the tail (keeping its place in the bundle) or wound on the bun.
    fn tail_target(&self, arrive: Vec3, u: f32, index: usize) -> Vec3 {
        let (tie, nt) = self.tie;
        let off = arrive - tie;
        let off = off - nt * off.dot(nt);
        let mut rng = strand_rng(self.seed, index, 0x7a1);
        match self.p.flow {
            Flow::Ponytail => {
                // Out of the head, then down; the bundle flares a little below the band.
                let axis = tie + nt * (0.035 * (1.0 - (-u / 0.025).exp())) + Vec3::NEG_Y * u;
                let squeeze = 0.35 + 0.9 * smoothstep(0.0, 0.15, u);
                axis + off * squeeze
            }
            _ => {
                let rho = rng.gen_range(0.034f32..0.044);
                let centre = tie + nt * 0.048;
                let e1 = off.normalize_or(nt.any_orthonormal_vector());
                let psi0 = rng.gen_range(-0.6f32..0.6);
                let th = u / rho;
                let e = rotate_about(e1, nt, psi0 + 0.35 * th);
                centre + (-nt * th.cos() + e * th.sin()) * rho
            }
        }
    }

    fn out_of_face(&self, p: Vec3, clearance: f32) -> Vec3 {
        out_of_face(self.head, p, clearance, self.lay.c.x)
    }

    /// Laplacian smoothing of a centreline (removes the small kinks the collision pushes
    /// leave), then a push back out of the head; root and tip stay.
    fn smooth(&self, pts: &mut [Vec3], root: &Root) {
        let n = pts.len();
        if n < 3 {
            return;
        }
        for _ in 0..6 {
            let prev = pts.to_vec();
            for j in 1..n - 1 {
                pts[j] = prev[j] * 0.5 + (prev[j - 1] + prev[j + 1]) * 0.25;
            }
        }
        push_out(self.head, pts, root.normal, false, self.lay.c.x, self.bounds);
    }

    /// Final pass: out of the head by [`HEAD_CLEARANCE`], out of the face volume (except
    /// for a fringe); the root stays where it is.
    pub(crate) fn clean(&self, pts: &mut [Vec3], root: &Root) {
        let fringe = self.is_fringe(root) || self.p.fringe;
        push_out(self.head, pts, root.normal, !fringe, self.lay.c.x, self.bounds);
        pts[0] = root.position;
    }
}

/// Clearance from the head wanted `s` metres from the root: it ramps up over the first
/// 4 mm, so short hair leaves the scalp at its own angle instead of being kinked up.
fn clearance_at(s: f32, full: f32) -> f32 {
    full * smoothstep(0.0, 0.004, s)
}

fn rotate_about(v: Vec3, axis: Vec3, angle: f32) -> Vec3 {
    let (s, c) = angle.sin_cos();
    v * c + axis.cross(v) * s + axis * axis.dot(v) * (1.0 - c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_noise_is_bounded_and_smooth() {
        let n = SmoothNoise::new(3, 0.1);
        let mut prev = n.at(Vec3::ZERO);
        for i in 1..1000 {
            let v = n.at(Vec3::new(i as f32 * 1e-4, 0.0, 0.0));
            assert!(v.abs() <= 2.0);
            assert!((v - prev).abs() < 0.02);
            prev = v;
        }
    }
}
