//! Braids: hair strands laid around a centreline in a cross-section pattern that moves
//! along it. One [`Section`] describes the pattern (a plait of N stems, a fishtail, a
//! two-strand twist, a loc, or a plain lock); [`follow`] places one hair strand, a
//! [`Member`] of one stem, along a centreline in the frame that follows it.
//!
//! A three-stem plait, in the centreline's frame (x across the braid's width, z through its
//! depth), puts stem i at x = a·sin θᵢ, z = b·sin 2θᵢ with θᵢ = θ(s) + 2πi/3: seen down the
//! braid each stem traces a figure eight, 120° apart, and every pair of stems swaps sides
//! twice per period, passing one in front of the other (the plait's over-and-under). Other
//! stem counts go round an ellipse 2π/N apart (a round braid: z = b·cos θᵢ, because with
//! sin 2θ two stems half a turn apart would meet at the centre). The phase θ(s) advances by
//! 2π per `wavelength`, scaled with the local radius (thinner braid, tighter stitches), and
//! stops advancing in the loose flare at the end, where the stems open out.
//!
//! Every member keeps its own place inside its stem (a point of the unit disc), so the
//! strands of one stem stay together and never cut across to another stem: dense
//! interpolation must blend only guides of the same stem (their [`Member::stem`]).

use glam::{Vec2, Vec3};

/// Cross-section patterns.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Pattern {
    /// A plait of `stems` stems (3 is the classic braid).
    Plait { stems: usize },
    /// Two sections that swap thin strands from their outer edges (herringbone).
    Fishtail,
    /// Two stems wound round each other half a turn apart (two-strand twist).
    Twist,
    /// One tight cylindrical clump with inner frizz (a loc); `frizz` is the frizz amplitude
    /// as a fraction of the radius.
    Loc { frizz: f32 },
    /// One bundle without structure (a ponytail's tail).
    Lock,
}

/// A cross-section pattern with its sizes (metres).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Section {
    pub pattern: Pattern,
    /// Every strand stays within this distance of the centreline (before the flare).
    pub radius: f32,
    /// Centreline length of one full period of the pattern at full radius.
    pub wavelength: f32,
    /// Radius at the end of the braid, as a fraction of `radius` (1 = no taper).
    pub taper: f32,
    /// Length of the loose end where the stems stop crossing and open out (0 = tied off).
    pub flare: f32,
    /// Radius at the very end of the flare, as a fraction of the radius where it starts.
    pub flare_opening: f32,
    /// Dutch braid: the stems cross under instead of over (the pattern's depth flips).
    pub under: bool,
    /// Phase at the start of the braid (radians).
    pub phase: f32,
    /// Plain locks only: ringlets in the tail (radius and pitch, metres; 0 = straight).
    /// Strands of one ringlet share its phase; ringlets differ (no bands across the tail).
    pub curl_radius: f32,
    pub curl_pitch: f32,
}

impl Section {
    /// A three-stem plait of `radius` with stitches of the usual proportions.
    pub fn plait(radius: f32) -> Section {
        Section {
            pattern: Pattern::Plait { stems: 3 },
            radius,
            wavelength: 3.6 * radius,
            taper: 0.7,
            flare: 0.0,
            flare_opening: 2.0,
            under: false,
            phase: 0.0,
            curl_radius: 0.0,
            curl_pitch: 0.0,
        }
    }

    /// The same section with another pattern and its usual wavelength.
    pub fn with_pattern(self, pattern: Pattern) -> Section {
        let wavelength = match pattern {
            Pattern::Plait { .. } => 3.6,
            Pattern::Fishtail => 2.2,
            Pattern::Twist => 5.0,
            Pattern::Loc { .. } | Pattern::Lock => 12.0,
        } * self.radius;
        Section { pattern, wavelength, ..self }
    }

    /// Number of stems (sub-strands) the members are divided among.
    pub fn stems(&self) -> usize {
        match self.pattern {
            Pattern::Plait { stems } => stems.max(1),
            Pattern::Fishtail => 8,
            Pattern::Twist => 2,
            Pattern::Loc { .. } | Pattern::Lock => 1,
        }
    }

    /// Where stem `i` sits at phase `theta` and the half-width of a stem, both in units of
    /// the local radius (so every point of the stem's disc lies within 1).
    pub fn stem_centre(&self, i: usize, theta: f32) -> (Vec2, f32) {
        use std::f32::consts::{PI, TAU};
        let n = self.stems();
        let th = theta + TAU * i as f32 / n as f32;
        let depth = if self.under { -1.0 } else { 1.0 };
        match self.pattern {
            // Figure eights: a = 0.66, b = 0.36, stems 0.3 wide. Where two stems cross they
            // are 2·b·sin(π/3) ≈ 0.62 apart in depth, more than two stem half-widths.
            Pattern::Plait { stems: 3 } => (Vec2::new(0.66 * th.sin(), depth * 0.36 * (2.0 * th).sin()), 0.3),
            Pattern::Plait { .. } => {
                // Neighbours on a circle 2π/N apart touch when the half-width is
                // a·sin(π/N); a + half-width = 1.
                let w = (PI / n as f32).sin();
                let a = 1.0 / (1.0 + w);
                (Vec2::new(a * th.sin(), depth * a * th.cos()), a * w)
            }
            Pattern::Fishtail => {
                // Thin strands that dwell at the two sides and cross quickly in between,
                // alternately in front and behind.
                let sat = (2.5 * th.sin()).tanh() / 2.5f32.tanh();
                (Vec2::new(0.78 * sat, depth * 0.4 * th.cos()), 0.2)
            }
            Pattern::Twist => (Vec2::new(0.5 * th.cos(), 0.5 * th.sin()), 0.5),
            Pattern::Loc { frizz } => (Vec2::ZERO, 1.0 - frizz.clamp(0.0, 0.5)),
            Pattern::Lock => (Vec2::ZERO, 1.0),
        }
    }
}

/// One hair strand's place in a braid: its stem and a point of the unit disc inside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Member {
    pub stem: usize,
    pub offset: Vec2,
    /// Per-strand seed (loc frizz).
    pub seed: u32,
}

/// A centreline with the frame that follows it: tangent, width direction `n` and depth
/// direction `b` per point (parallel transport, so the frame does not spin), and arc length.
#[derive(Clone, Debug, PartialEq)]
pub struct Frames {
    pub points: Vec<Vec3>,
    pub t: Vec<Vec3>,
    pub n: Vec<Vec3>,
    pub b: Vec<Vec3>,
    pub s: Vec<f32>,
}

impl Frames {
    /// Total arc length.
    pub fn length(&self) -> f32 {
        self.s.last().copied().unwrap_or(0.0)
    }
}

/// Parallel-transport frames along `line`; the width direction starts as `width_hint`
/// made perpendicular to the first tangent (a plait down the back lies flat: hint = x).
pub fn transport_frames(line: &[Vec3], width_hint: Vec3) -> Frames {
    let m = line.len();
    let mut f = Frames {
        points: line.to_vec(),
        t: Vec::with_capacity(m),
        n: Vec::with_capacity(m),
        b: Vec::with_capacity(m),
        s: Vec::with_capacity(m),
    };
    if m == 0 {
        return f;
    }
    let tangent = |k: usize| {
        let (a, b) = (line[k.saturating_sub(1)], line[(k + 1).min(m - 1)]);
        (b - a).normalize_or(Vec3::NEG_Y)
    };
    let mut t0 = tangent(0);
    let mut n0 = width_hint - t0 * width_hint.dot(t0);
    if n0.length_squared() < 1e-8 {
        n0 = t0.any_orthonormal_vector();
    }
    n0 = n0.normalize();
    let mut s = 0.0;
    for k in 0..m {
        if k > 0 {
            s += line[k].distance(line[k - 1]);
            let t1 = tangent(k);
            let axis = t0.cross(t1);
            let sin = axis.length();
            if sin > 1e-7 {
                n0 = rotate_about(n0, axis / sin, sin.atan2(t0.dot(t1)));
            }
            n0 = (n0 - t1 * n0.dot(t1)).normalize_or(t1.any_orthonormal_vector());
            t0 = t1;
        }
        f.t.push(t0);
        f.n.push(n0);
        f.b.push(t0.cross(n0));
        f.s.push(s);
    }
    f
}

pub(crate) fn rotate_about(v: Vec3, axis: Vec3, angle: f32) -> Vec3 {
    let (s, c) = angle.sin_cos();
    v * c + axis.cross(v) * s + axis * axis.dot(v) * (1.0 - c)
}

/// The pattern's phase at every frame point: 2π per wavelength, the wavelength scaled with
/// the local radius; frozen in the flare. `radius_at(s)` is the local radius (metres).
pub fn phases(section: &Section, frames: &Frames, radius_at: &dyn Fn(f32) -> f32) -> Vec<f32> {
    let len = frames.length();
    let braided = (len - section.flare).max(0.0);
    let mut th = Vec::with_capacity(frames.s.len());
    let mut theta = section.phase;
    for (k, &s) in frames.s.iter().enumerate() {
        if k > 0 {
            let s0 = frames.s[k - 1];
            let ds = (s.min(braided) - s0.min(braided)).max(0.0);
            let r = radius_at(0.5 * (s + s0)).max(1e-5);
            theta += std::f32::consts::TAU * ds / (section.wavelength.max(1e-5) * r / section.radius.max(1e-5));
        }
        th.push(theta);
    }
    th
}

/// The radius profile of a free braid: `radius` tapering linearly to `taper·radius` at the
/// end of the braided part, then opening by `flare_opening` over the flare.
pub fn free_radius(section: &Section, len: f32) -> impl Fn(f32) -> f32 + '_ {
    let braided = (len - section.flare).max(1e-6);
    move |s: f32| {
        let u = (s / braided).min(1.0);
        let r = section.radius * (1.0 + (section.taper - 1.0) * u);
        if s > braided && section.flare > 0.0 {
            let v = ((s - braided) / section.flare).min(1.0);
            r * (1.0 + (section.flare_opening - 1.0) * v * v)
        } else {
            r
        }
    }
}

/// Offset of `member` from the centreline at frame point `k` (world space).
pub fn member_offset(
    section: &Section,
    frames: &Frames,
    theta: &[f32],
    radius_at: &dyn Fn(f32) -> f32,
    member: &Member,
    k: usize,
) -> Vec3 {
    let s = frames.s[k];
    let r = radius_at(s);
    let (c, half) = section.stem_centre(member.stem % section.stems(), theta[k]);
    let mut o = member.offset;
    match section.pattern {
        Pattern::Twist => {
            // Each stem of a twist is itself twisted the other way (that is what holds a
            // two-strand twist together): the members turn inside their stem.
            o = Vec2::from_angle(-theta[k]).rotate(o);
        }
        Pattern::Loc { frizz } => o = crate::loc::frizzed(o, s, frizz, member.seed),
        _ => {}
    }
    let flare_open = (len_flare(section, frames, s)).clamp(0.0, 1.0);
    // In the flare the stems spread apart as well as open.
    let c = c * (1.0 + 0.6 * flare_open);
    let mut q = (c + o * half) * r;
    if section.pattern == Pattern::Lock && section.curl_radius > 0.0 {
        q += ringlet(section, member, s);
    }
    frames.n[k] * q.x + frames.b[k] * q.y
}

/// A plain lock's curl: members in one of 16 sectors of the lock's disc form one ringlet
/// and share its helix; the phase changes from ringlet to ringlet. The curl ramps in over
/// the first 3 cm (hair held by the tie is straight).
fn ringlet(section: &Section, member: &Member, s: f32) -> Vec2 {
    let o = member.offset;
    let sector = ((o.y.atan2(o.x) + std::f32::consts::PI) / std::f32::consts::TAU * 8.0) as u32;
    let ring = sector * 2 + (o.length() > 0.6) as u32;
    let phase = (ring.wrapping_mul(0x9E37_79B9) >> 8) as f32 / (1 << 24) as f32 * std::f32::consts::TAU;
    let a = std::f32::consts::TAU * s / section.curl_pitch.max(1e-4) + phase;
    let ramp = (s / 0.03).clamp(0.0, 1.0);
    Vec2::new(a.cos(), a.sin()) * (section.curl_radius * ramp)
}

/// Ringlet radius and pitch (metres) for a curl amount in 0..1 (straight .. coily): none
/// below 0.2, loose waves to tight coils of a few millimetres above.
pub fn curl_helix(curl: f32) -> (f32, f32) {
    if curl < 0.2 {
        return (0.0, 0.0);
    }
    let u = ((curl - 0.2) / 0.8).clamp(0.0, 1.0);
    (0.010 + (0.003 - 0.010) * u, 0.06 + (0.006 - 0.06) * u.sqrt())
}

fn len_flare(section: &Section, frames: &Frames, s: f32) -> f32 {
    if section.flare <= 0.0 {
        return 0.0;
    }
    (s - (frames.length() - section.flare)) / section.flare
}

/// The points of `member` along the whole centreline.
pub fn follow(section: &Section, frames: &Frames, radius_at: &dyn Fn(f32) -> f32, member: &Member) -> Vec<Vec3> {
    let theta = phases(section, frames, radius_at);
    (0..frames.points.len())
        .map(|k| frames.points[k] + member_offset(section, frames, &theta, radius_at, member, k))
        .collect()
}

/// Members for `count` strands of one braid, spread evenly over its stems and over each
/// stem's disc (a sunflower spiral), so any count fills the cross-section.
pub fn even_members(section: &Section, count: usize, seed: u32) -> Vec<Member> {
    let stems = section.stems();
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..count)
        .map(|i| {
            let stem = i % stems;
            let j = i / stems;
            let per = count.div_ceil(stems).max(1);
            let rho = ((j as f32 + 0.5) / per as f32).sqrt();
            Member { stem, offset: Vec2::from_angle(golden * j as f32) * rho, seed: seed.wrapping_add(i as u32) }
        })
        .collect()
}

/// Which stem a strand joins and where in it, from the direction it arrives from in the
/// braid's cross-section (`dir` in frame coordinates) and how far out it comes (`rho` in
/// 0..1): neighbouring hair goes to the same stem, the way a braider divides hair into
/// three sections.
pub fn member_from_direction(section: &Section, dir: Vec2, rho: f32, seed: u32) -> Member {
    let stems = section.stems();
    let ang = dir.y.atan2(dir.x).rem_euclid(std::f32::consts::TAU);
    let sector = std::f32::consts::TAU / stems as f32;
    let stem = ((ang / sector) as usize).min(stems - 1);
    // Inside the stem the arrival order is kept: the angle within the sector and rho.
    let within = (ang - stem as f32 * sector) / sector * std::f32::consts::TAU;
    Member { stem, offset: Vec2::from_angle(within) * rho.clamp(0.0, 1.0).sqrt(), seed }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(len: f32, n: usize) -> Vec<Vec3> {
        (0..n).map(|i| Vec3::new(0.0, -len * i as f32 / (n - 1) as f32, 0.0)).collect()
    }

    fn curved(len: f32, n: usize) -> Vec<Vec3> {
        // A quarter circle of radius 0.3 m falling and swinging forward.
        (0..n)
            .map(|i| {
                let a = (len / 0.3) * i as f32 / (n - 1) as f32;
                Vec3::new(0.02 * a.sin(), -0.3 * a.sin(), 0.3 * (1.0 - a.cos()))
            })
            .collect()
    }

    /// Number of times the members' order across the braid's width changes, per pair.
    fn crossings(section: &Section, frames: &Frames, r: &dyn Fn(f32) -> f32, a: &Member, b: &Member) -> usize {
        let th = phases(section, frames, r);
        let side = |k: usize| {
            let da = member_offset(section, frames, &th, r, a, k);
            let db = member_offset(section, frames, &th, r, b, k);
            (da - db).dot(frames.n[k])
        };
        (1..frames.points.len()).filter(|&k| side(k - 1).signum() != side(k).signum()).count()
    }

    #[test]
    fn three_stems_cross_at_the_set_frequency_and_stay_inside_the_radius() {
        for (line, wl) in [(straight(0.3, 1200), 0.05f32), (curved(0.3, 1200), 0.03)] {
            let section = Section { taper: 1.0, wavelength: wl, ..Section::plait(0.012) };
            let frames = transport_frames(&line, Vec3::X);
            let r = free_radius(&section, frames.length());
            let m: Vec<Member> = (0..3).map(|i| Member { stem: i, offset: Vec2::ZERO, seed: 0 }).collect();
            let periods = frames.length() / wl;
            // Each pair of stems swaps sides twice per period.
            for (i, j) in [(0, 1), (1, 2), (0, 2)] {
                let got = crossings(&section, &frames, &r, &m[i], &m[j]) as f32;
                assert!((got - 2.0 * periods).abs() <= 1.0, "pair {i}{j}: {got} crossings, want {}", 2.0 * periods);
            }
            // Every member, wherever it sits in its stem, is within the radius.
            for mem in even_members(&section, 60, 1) {
                for (k, p) in follow(&section, &frames, &r, &mem).iter().enumerate() {
                    let d = p.distance(frames.points[k]);
                    assert!(d <= section.radius * 1.0001, "{d} > {}", section.radius);
                }
            }
        }
    }

    #[test]
    fn stems_pass_over_and_under_without_meeting() {
        // Where two stems cross the width, they are apart in depth by more than two stem
        // half-widths, so the stems' hair does not pass through each other.
        for section in [
            Section::plait(0.01),
            Section::plait(0.01).with_pattern(Pattern::Plait { stems: 4 }),
            Section::plait(0.01).with_pattern(Pattern::Plait { stems: 5 }),
            Section::plait(0.01).with_pattern(Pattern::Twist),
        ] {
            let n = section.stems();
            let mut min_gap = f32::INFINITY;
            for k in 0..2000 {
                let th = k as f32 * std::f32::consts::TAU / 2000.0;
                for i in 0..n {
                    for j in i + 1..n {
                        let (ci, hi) = section.stem_centre(i, th);
                        let (cj, hj) = section.stem_centre(j, th);
                        min_gap = min_gap.min(ci.distance(cj) - hi - hj);
                    }
                }
            }
            assert!(min_gap > -1e-3, "{:?}: stems overlap by {min_gap}", section.pattern);
        }
    }

    #[test]
    fn taper_tightens_the_stitches_and_the_flare_opens_the_end() {
        let section = Section { taper: 0.5, flare: 0.05, flare_opening: 2.5, ..Section::plait(0.01) };
        let frames = transport_frames(&straight(0.4, 2000), Vec3::X);
        let r = free_radius(&section, frames.length());
        let th = phases(&section, &frames, &r);
        let rate = |k: usize| (th[k + 1] - th[k]) / (frames.s[k + 1] - frames.s[k]);
        // Half the radius near the end of the braided part: twice the phase rate.
        let (early, late) = (rate(10), rate(1700));
        let want = early / (r(frames.s[1700]) / r(frames.s[10]));
        assert!((late - want).abs() < 0.02 * want, "{late} vs {want}");
        // No crossing in the flare, and the strands spread there.
        assert_eq!(rate(1900), 0.0);
        let mem = Member { stem: 1, offset: Vec2::new(1.0, 0.0), seed: 0 };
        let p = follow(&section, &frames, &r, &mem);
        let spread_end = p[1999].distance(frames.points[1999]);
        let spread_tie = p[1740].distance(frames.points[1740]);
        assert!(spread_end > 1.5 * spread_tie, "{spread_end} vs {spread_tie}");
    }

    #[test]
    fn members_from_nearby_directions_share_a_stem() {
        let s = Section::plait(0.01);
        let a = member_from_direction(&s, Vec2::from_angle(0.3), 0.5, 0);
        let b = member_from_direction(&s, Vec2::from_angle(0.35), 0.9, 1);
        let c = member_from_direction(&s, Vec2::from_angle(3.0), 0.9, 2);
        assert_eq!(a.stem, b.stem);
        assert_ne!(a.stem, c.stem);
        assert!(a.offset.length() <= 1.0 && b.offset.length() <= 1.0);
        // Even members cover every stem equally.
        let m = even_members(&s, 30, 0);
        for stem in 0..3 {
            assert_eq!(m.iter().filter(|x| x.stem == stem).count(), 10);
        }
    }

    #[test]
    fn frames_stay_orthonormal_and_do_not_spin_on_a_straight_line() {
        let f = transport_frames(&curved(0.4, 300), Vec3::X);
        for k in 0..300 {
            assert!((f.n[k].length() - 1.0).abs() < 1e-4);
            assert!(f.n[k].dot(f.t[k]).abs() < 1e-3);
            assert!(f.b[k].dot(f.t[k]).abs() < 1e-3);
        }
        let f = transport_frames(&straight(0.4, 50), Vec3::new(1.0, 0.5, 0.0));
        assert!(f.n.iter().all(|n| n.distance(Vec3::X) < 1e-5));
    }
}
