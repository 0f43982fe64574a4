//! The last optimisation step on the points: an exact line search on L_cur along its own
//! steepest-descent direction, through the hard-constraint projection.
//!
//! L_cur = |C_mean − C_target| is piecewise linear in a step along its gradient, and the
//! latent optimisation (whose steps are sized for L_ori) leaves C_mean wherever its last
//! step put it: on straight, flat-lying styles that is a few 1e-4 beside the target, which
//! can be further from it than the library groom was. A one-dimensional search finds the
//! step at which C_mean crosses the target (bracketing, then bisection), every trial state
//! passed through the same projection the final guides get, so the curvature that pushing
//! out adds is part of what is searched. The step is then backtracked until the whole prior
//! loss is lower than before it; if no step lowers it, the strands are left unchanged.

use glam::Vec3;
use strandhead_geom::StrandSet;

/// Smallest and largest trial step (the largest point displacement, metres).
const FIRST_STEP_M: f32 = 1e-5;
const MAX_STEP_M: f32 = 4e-3;
/// Bisection rounds once the crossing is bracketed (the bracket shrinks 2^-30).
const BISECTIONS: usize = 30;
/// Halvings of the step while the total loss is not lower.
const BACKTRACKS: usize = 8;

/// What [`line_search_cur`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LineSearch {
    /// Largest point displacement of the accepted step before the projection (0: none).
    pub step_m: f32,
    /// |C_mean − C_target| before and after.
    pub before: f64,
    pub after: f64,
    /// Trial states evaluated.
    pub trials: usize,
}

/// Up to `rounds` [`line_search_cur`]s, each along the steepest-descent direction at its own
/// start: C_mean is not monotone along one line (flat-lying styles), so one search can stop
/// at a local minimum of |C_mean − c_target| well above what a fresh direction reaches. Stops
/// when a search does not improve or the gap is below 1e-9 (on the target for every
/// purpose). Returns the searches merged: first `before`, last `after`, summed steps and trials.
pub fn line_search_cur_rounds(
    strands: &mut StrandSet,
    c_target: f64,
    rounds: usize,
    keep: &dyn Fn(&StrandSet, &mut [Vec3]),
    project: &dyn Fn(&mut StrandSet),
    total: &dyn Fn(&StrandSet) -> f64,
) -> LineSearch {
    let mut merged = line_search_cur(strands, c_target, keep, project, total);
    let mut improved = merged.after < merged.before;
    for _ in 1..rounds {
        // |C_mean − c_target| below 1e-9 is on the target for every purpose.
        if !improved || merged.after < 1e-9 {
            break;
        }
        let round = line_search_cur(strands, c_target, keep, project, total);
        improved = round.after < round.before;
        merged = LineSearch {
            step_m: merged.step_m + round.step_m,
            before: merged.before,
            after: round.after,
            trials: merged.trials + round.trials,
        };
    }
    merged
}

/// Minimises `|C_mean − c_target|` over steps along `−∇|C_mean − c_target|` (roots fixed)
/// with the component along `keep`'s gradient removed, so the other loss terms `keep` adds
/// (e.g. L_ori) do not change to first order; each trial is passed through `project`. The
/// best step is accepted only where `total` (the whole loss, lower is better) drops below
/// its value on `strands`. `strands` should already satisfy `project`'s constraints (the
/// search compares against it as it is).
pub fn line_search_cur(
    strands: &mut StrandSet,
    c_target: f64,
    keep: &dyn Fn(&StrandSet, &mut [Vec3]),
    project: &dyn Fn(&mut StrandSet),
    total: &dyn Fn(&StrandSet) -> f64,
) -> LineSearch {
    let mut dir = vec![Vec3::ZERO; strands.num_points()];
    let before = strandhead_loss::l_cur(strands, c_target, 1.0, &mut dir);
    let mut out = LineSearch { step_m: 0.0, before, after: before, trials: 0 };
    let mut other = vec![Vec3::ZERO; strands.num_points()];
    keep(strands, &mut other);
    for &o in &strands.offsets()[..strands.num_strands()] {
        dir[o] = Vec3::ZERO;
        other[o] = Vec3::ZERO;
    }
    let dot = |a: &[Vec3], b: &[Vec3]| a.iter().zip(b).map(|(x, y)| x.dot(*y) as f64).sum::<f64>();
    let oo = dot(&other, &other);
    if oo > 0.0 {
        let k = (dot(&dir, &other) / oo) as f32;
        for (d, o) in dir.iter_mut().zip(&other) {
            *d -= *o * k;
        }
    }
    let scale = dir.iter().map(|d| d.length()).fold(0.0f32, f32::max);
    if before == 0.0 || !(scale.is_finite() && scale > 0.0) {
        return out;
    }
    for d in &mut dir {
        *d /= scale;
    }
    let base = strands.clone();
    let signed0 = signed_gap(&base, c_target);
    let mut trials = 0usize;
    let mut trial = |step: f32| -> StrandSet {
        trials += 1;
        let mut s = base.clone();
        for (p, d) in s.points_mut().iter_mut().zip(&dir) {
            *p -= *d * step;
        }
        project(&mut s);
        s
    };
    // Bracket the minimum of |gap| by doubling the step: either the gap changes sign (the
    // crossing lies in [lo, step]: bisection), or it grows again without crossing (C_mean is
    // not monotone along the line, e.g. a zigzag straightened past flat: the minimum lies
    // in [before lo, step]: golden-section search).
    let gap = |t: &mut dyn FnMut(f32) -> StrandSet, step: f32| signed_gap(&t(step), c_target) * signed0.signum();
    let (mut before_lo, mut lo, mut gap_lo) = (0.0f32, 0.0f32, signed0.abs());
    let mut bracket = None;
    let mut step = FIRST_STEP_M;
    while step <= MAX_STEP_M {
        let g = gap(&mut trial, step);
        if g <= 0.0 {
            bracket = Some((true, lo, step));
            break;
        }
        if g > gap_lo {
            bracket = Some((false, before_lo, step));
            break;
        }
        (before_lo, lo, gap_lo) = (lo, step, g);
        step *= 2.0;
    }
    let best = match bracket {
        Some((true, mut lo, mut hi)) => {
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                if gap(&mut trial, mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            // The end of the final bracket nearer the target.
            if gap(&mut trial, lo).abs() <= gap(&mut trial, hi).abs() {
                lo
            } else {
                hi
            }
        }
        Some((false, mut a, mut b)) => {
            const INV_PHI: f32 = 0.618_034;
            let mut x1 = b - INV_PHI * (b - a);
            let mut x2 = a + INV_PHI * (b - a);
            let (mut f1, mut f2) = (gap(&mut trial, x1).abs(), gap(&mut trial, x2).abs());
            for _ in 0..BISECTIONS {
                if f1 <= f2 {
                    (b, x2, f2) = (x2, x1, f1);
                    x1 = b - INV_PHI * (b - a);
                    f1 = gap(&mut trial, x1).abs();
                } else {
                    (a, x1, f1) = (x1, x2, f2);
                    x2 = a + INV_PHI * (b - a);
                    f2 = gap(&mut trial, x2).abs();
                }
            }
            if f1 <= f2 {
                x1
            } else {
                x2
            }
        }
        None => lo,
    };
    if best > 0.0 {
        let t0 = total(&base);
        let mut step = best;
        for _ in 0..=BACKTRACKS {
            let s = trial(step);
            if total(&s) < t0 {
                out.after = signed_gap(&s, c_target).abs();
                out.step_m = step;
                *strands = s;
                break;
            }
            step *= 0.5;
        }
    }
    out.trials = trials;
    out
}

/// `C_mean − c_target` of `s`.
fn signed_gap(s: &StrandSet, c_target: f64) -> f64 {
    let (sum, n) =
        s.iter().map(strandhead_loss::strand_curvature_sum).fold((0.0, 0usize), |(a, c), (x, k)| (a + x, c + k));
    if n == 0 {
        0.0
    } else {
        sum / n as f64 - c_target
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Zigzag strands along −y with a bend amplitude per strand.
    fn zigzags(amps: &[f32]) -> StrandSet {
        let mut s = StrandSet::new();
        for (k, &a) in amps.iter().enumerate() {
            let pts: Vec<Vec3> = (0..40)
                .map(|j| Vec3::new(k as f32 * 0.01 + if j % 2 == 1 { a } else { 0.0 }, -0.002 * j as f32, 0.0))
                .collect();
            s.push_strand(&pts);
        }
        s
    }

    #[test]
    fn reaches_the_target_from_either_side_and_keeps_roots() {
        for (amps, target) in [(vec![2e-4f32; 3], 0.05), (vec![2e-4f32; 3], 0.4), (vec![2e-4f32, 3e-4, 1e-4], 0.3)] {
            let mut s = zigzags(&amps);
            let roots: Vec<Vec3> = (0..s.num_strands()).map(|i| s.strand(i)[0]).collect();
            let total = |s: &StrandSet| signed_gap(s, target).abs();
            let r = line_search_cur(&mut s, target, &|_, _| {}, &|_| {}, &total);
            assert!(r.before > 0.01, "{r:?}");
            assert!(r.after < 1e-4 * r.before.max(1.0), "target {target}: {r:?}");
            assert!((signed_gap(&s, target).abs() - r.after).abs() < 1e-12);
            for (i, root) in roots.iter().enumerate() {
                assert_eq!(s.strand(i)[0], *root);
            }
        }
    }

    #[test]
    fn a_step_that_raises_the_total_is_refused() {
        let mut s = zigzags(&[2e-4, 3e-4]);
        let before = s.clone();
        // A total that every move makes worse: the distance from the starting points.
        let total = |x: &StrandSet| x.points().iter().zip(before.points()).map(|(a, b)| a.distance(*b) as f64).sum();
        let r = line_search_cur(&mut s, 0.05, &|_, _| {}, &|_| {}, &total);
        assert_eq!(r.step_m, 0.0);
        assert_eq!(s, before);
    }

    #[test]
    fn the_projection_is_part_of_every_trial() {
        // A projection that clamps x ≤ 0.0001 flattens part of the zigzag; the search must
        // still land C_mean on the target measured after the clamp.
        let mut s = zigzags(&[3e-4, 3e-4]);
        let project = |x: &mut StrandSet| {
            for p in x.points_mut() {
                p.x = p.x.min(0.01 + 2e-4);
            }
        };
        project(&mut s);
        let target = 0.05;
        let r = line_search_cur(&mut s, target, &|_, _| {}, &project, &|x| signed_gap(x, target).abs());
        let mut again = s.clone();
        project(&mut again);
        assert_eq!(again, s, "the result satisfies the projection");
        assert!(r.after < 0.05 * r.before, "{r:?}");
    }
}
