//! The paper's strand losses in candle ops (differentiable), on root-local points.
//!
//! All three terms of L_fit are invariant under a rotation of a strand, so they are
//! evaluated on root-local points `(N, 3, 99)` (root excluded, it is the origin); the
//! result equals the world-space loss. Definitions follow `strandhead_geom::stats`:
//! orientation o_j = normalize(p_{j+1} − p_j), curvature c_j = ‖o_j − o_{j−1}‖.

use candle_core::{Result, Tensor};

/// Weights and units of L_fit.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LossWeights {
    /// Weight of mean ‖p − p̂‖.
    pub position: f64,
    /// Weight of mean (1 − cos) between orientations.
    pub orientation: f64,
    /// Weight of mean |c − ĉ|.
    pub curvature: f64,
    /// Metres per unit of the position term. The paper does not state its units; with
    /// metres the position term (≈ 0.003) would sit far below the others and the fit
    /// would ignore positions, so it is measured in millimetres (0.001).
    pub position_unit: f64,
}

impl Default for LossWeights {
    /// The paper's L_fit: 1 · position + 0.05 · orientation + 1 · curvature, positions in mm.
    fn default() -> Self {
        LossWeights { position: 1.0, orientation: 0.05, curvature: 1.0, position_unit: 0.001 }
    }
}

/// The three terms, each a scalar tensor, plus the weighted total.
pub struct LossTerms {
    /// Weighted sum.
    pub total: Tensor,
    /// Mean point distance in `position_unit`s.
    pub position: Tensor,
    /// Mean 1 − cos.
    pub orientation: Tensor,
    /// Mean |Δ curvature|.
    pub curvature: Tensor,
}

/// Orientations `(N, 3, 99)` and curvatures `(N, 98)` of root-local points `(N, 3, 99)`
/// (in any length unit; `eps` regularises the norms, in that unit squared).
pub fn orientation_curvature(points: &Tensor, eps: f64) -> Result<(Tensor, Tensor)> {
    let (n, _, m) = points.dims3()?;
    let root = Tensor::zeros((n, 3, 1), points.dtype(), points.device())?;
    let full = Tensor::cat(&[&root, points], 2)?; // (N, 3, 100)
    let seg = (full.narrow(2, 1, m)? - full.narrow(2, 0, m)?)?;
    let len = (seg.sqr()?.sum_keepdim(1)? + eps)?.sqrt()?;
    let o = seg.broadcast_div(&len)?;
    let turn = (o.narrow(2, 1, m - 1)? - o.narrow(2, 0, m - 1)?)?;
    let c = (turn.sqr()?.sum(1)? + 1e-12)?.sqrt()?;
    Ok((o, c))
}

/// L_fit between predicted and target root-local points (metres), both `(N, 3, 99)`.
/// The target's orientation and curvature can be passed precomputed (they are constant
/// during a fit).
pub fn strand_loss(
    pred: &Tensor,
    target: &Tensor,
    target_oc: Option<&(Tensor, Tensor)>,
    w: &LossWeights,
) -> Result<LossTerms> {
    let unit = 1.0 / w.position_unit;
    let pred_u = pred.affine(unit, 0.0)?;
    let target_u = target.affine(unit, 0.0)?;
    let dist = ((pred_u - &target_u)?.sqr()?.sum(1)? + 1e-10)?.sqrt()?;
    let position = dist.mean_all()?;
    // Orientation/curvature in the same units; eps ≈ (1 µm)² keeps zero segments finite.
    let eps = 1e-6 * unit * unit * 1e-6;
    let (po, pc) = orientation_curvature(&pred.affine(unit, 0.0)?, eps)?;
    let owned;
    let (to, tc) = match target_oc {
        Some(oc) => (&oc.0, &oc.1),
        None => {
            owned = orientation_curvature(&target_u, eps)?;
            (&owned.0, &owned.1)
        }
    };
    let cos = (po * to)?.sum(1)?;
    let orientation = cos.affine(-1.0, 1.0)?.mean_all()?;
    let curvature = (pc - tc)?.abs()?.mean_all()?;
    let total = ((position.affine(w.position, 0.0)? + orientation.affine(w.orientation, 0.0)?)?
        + curvature.affine(w.curvature, 0.0)?)?;
    Ok(LossTerms { total, position, orientation, curvature })
}

/// Precomputes a target's orientation and curvature for [`strand_loss`].
pub fn target_oc(target: &Tensor, w: &LossWeights) -> Result<(Tensor, Tensor)> {
    let unit = 1.0 / w.position_unit;
    orientation_curvature(&target.affine(unit, 0.0)?, 1e-6 * unit * unit * 1e-6)
}

/// A fit target on the host for [`fit_loss_host`]: root-local points (`N × 297`,
/// component-major, metres) with their orientations and curvatures precomputed in the
/// loss's units.
#[derive(Clone, Debug)]
pub struct HostTarget {
    strands: usize,
    points: Vec<f32>,
    /// `N × 99 × 3` unit orientations.
    orient: Vec<[f64; 3]>,
    /// `N × 98` curvatures.
    curv: Vec<f64>,
}

/// Per-strand work of L_fit on the host: orientations `o_j` (in loss units), segment
/// lengths `ℓ_j` and curvatures `c_j` of one strand's points (component-major, metres).
fn strand_oc(p: &[f32], unit: f64, o: &mut [[f64; 3]], len: &mut [f64], c: &mut [f64]) {
    let eps = 1e-6 * unit * unit * 1e-6;
    let mut prev = [0f64; 3];
    for j in 0..SEG {
        let q = [p[j] as f64 * unit, p[SEG + j] as f64 * unit, p[2 * SEG + j] as f64 * unit];
        let s = [q[0] - prev[0], q[1] - prev[1], q[2] - prev[2]];
        let l = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + eps).sqrt();
        len[j] = l;
        o[j] = [s[0] / l, s[1] / l, s[2] / l];
        prev = q;
    }
    for j in 0..SEG - 1 {
        let d = [o[j + 1][0] - o[j][0], o[j + 1][1] - o[j][1], o[j + 1][2] - o[j][2]];
        c[j] = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + 1e-12).sqrt();
    }
}

const SEG: usize = crate::frame::SEGMENTS;

impl HostTarget {
    /// Precomputes a target (`N × 297` component-major root-local points in metres).
    pub fn new(points: Vec<f32>, w: &LossWeights) -> HostTarget {
        let n = points.len() / (3 * SEG);
        let unit = 1.0 / w.position_unit;
        let mut orient = vec![[0f64; 3]; n * SEG];
        let mut curv = vec![0f64; n * (SEG - 1)];
        let mut len = [0f64; SEG];
        for i in 0..n {
            strand_oc(
                &points[i * 3 * SEG..(i + 1) * 3 * SEG],
                unit,
                &mut orient[i * SEG..(i + 1) * SEG],
                &mut len,
                &mut curv[i * (SEG - 1)..(i + 1) * (SEG - 1)],
            );
        }
        HostTarget { strands: n, points, orient, curv }
    }

    /// Strands in the target.
    pub fn strands(&self) -> usize {
        self.strands
    }
}

/// Values of L_fit's terms computed on the host.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HostLoss {
    /// Weighted sum.
    pub total: f64,
    /// Mean point distance in `position_unit`s.
    pub position: f64,
    /// Mean 1 − cos.
    pub orientation: f64,
    /// Mean |Δ curvature|.
    pub curvature: f64,
}

/// L_fit ([`strand_loss`], same definition and regularisers) of `pred` against `target`
/// and its gradient `dL/dpred` written to `grad` (resized), with an explicit backward:
/// both are `N × 297` component-major root-local points in metres. Strands run in
/// parallel; the sums are taken in strand order, so the result does not depend on the
/// thread count.
pub fn fit_loss_host(pred: &[f32], target: &HostTarget, w: &LossWeights, grad: &mut Vec<f32>) -> HostLoss {
    use rayon::prelude::*;
    let n = target.strands;
    assert_eq!(pred.len(), n * 3 * SEG, "fit_loss_host: prediction and target sizes differ");
    grad.resize(pred.len(), 0.0);
    let unit = 1.0 / w.position_unit;
    let np = (n * SEG).max(1) as f64;
    let nc = (n * (SEG - 1)).max(1) as f64;
    let mut per = vec![[0f64; 3]; n];
    grad.par_chunks_mut(3 * SEG).zip(per.par_iter_mut()).enumerate().for_each(|(i, (g, acc))| {
        let p = &pred[i * 3 * SEG..(i + 1) * 3 * SEG];
        let t = &target.points[i * 3 * SEG..(i + 1) * 3 * SEG];
        let to = &target.orient[i * SEG..(i + 1) * SEG];
        let tc = &target.curv[i * (SEG - 1)..(i + 1) * (SEG - 1)];
        let (mut o, mut len, mut c) = ([[0f64; 3]; SEG], [0f64; SEG], [0f64; SEG - 1]);
        strand_oc(p, unit, &mut o, &mut len, &mut c);
        // Position: d = sqrt(|u (p − t)|² + 1e-10).
        let mut pos = 0.0;
        for j in 0..SEG {
            let e = [
                (p[j] - t[j]) as f64 * unit,
                (p[SEG + j] - t[SEG + j]) as f64 * unit,
                (p[2 * SEG + j] - t[2 * SEG + j]) as f64 * unit,
            ];
            let d = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + 1e-10).sqrt();
            pos += d;
            let f = w.position * unit / (d * np);
            for k in 0..3 {
                g[k * SEG + j] = (f * e[k]) as f32;
            }
        }
        // dL/do from the orientation and curvature terms.
        let mut go = [[0f64; 3]; SEG];
        let mut ori = 0.0;
        for j in 0..SEG {
            ori += 1.0 - (o[j][0] * to[j][0] + o[j][1] * to[j][1] + o[j][2] * to[j][2]);
            for k in 0..3 {
                go[j][k] = -w.orientation * to[j][k] / np;
            }
        }
        let mut cur = 0.0;
        for j in 0..SEG - 1 {
            let diff = c[j] - tc[j];
            cur += diff.abs();
            let sign = if diff > 0.0 {
                1.0
            } else if diff < 0.0 {
                -1.0
            } else {
                0.0
            };
            let f = w.curvature * sign / (nc * c[j]);
            for k in 0..3 {
                let d = f * (o[j + 1][k] - o[j][k]);
                go[j + 1][k] += d;
                go[j][k] -= d;
            }
        }
        // o = s / ℓ: ds = (go − o (o · go)) / ℓ; s_j = q_j − q_{j−1}; q = u p.
        let mut ds_next = [0f64; 3];
        for j in (0..SEG).rev() {
            let dot = o[j][0] * go[j][0] + o[j][1] * go[j][1] + o[j][2] * go[j][2];
            let ds = [
                (go[j][0] - o[j][0] * dot) / len[j],
                (go[j][1] - o[j][1] * dot) / len[j],
                (go[j][2] - o[j][2] * dot) / len[j],
            ];
            for k in 0..3 {
                g[k * SEG + j] += ((ds[k] - ds_next[k]) * unit) as f32;
            }
            ds_next = ds;
        }
        *acc = [pos, ori, cur];
    });
    let (mut pos, mut ori, mut cur) = (0.0, 0.0, 0.0);
    for a in &per {
        pos += a[0];
        ori += a[1];
        cur += a[2];
    }
    let (position, orientation, curvature) = (pos / np, ori / np, cur / nc);
    HostLoss {
        total: w.position * position + w.orientation * orientation + w.curvature * curvature,
        position,
        orientation,
        curvature,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};

    #[test]
    fn curvature_matches_geom_stats() {
        let pts: Vec<glam::Vec3> = (0..100)
            .map(|i| {
                let t = i as f32 * 0.2;
                glam::Vec3::new(0.01 * t.cos() - 0.01, 0.01 * t.sin(), 0.004 * t)
            })
            .collect();
        let mut v = vec![0f32; 297];
        for j in 0..99 {
            for k in 0..3 {
                v[k * 99 + j] = pts[j + 1][k] - pts[0][k];
            }
        }
        let t = Tensor::from_vec(v, (1, 3, 99), &Device::Cpu).unwrap();
        let (_, c) = orientation_curvature(&t, 1e-18).unwrap();
        let c = c.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let want = strandhead_geom::curvatures(&pts);
        for (a, b) in c.iter().zip(&want) {
            assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        }
        let zero = strand_loss(&t, &t, None, &LossWeights::default()).unwrap();
        assert!(zero.total.to_dtype(DType::F64).unwrap().to_scalar::<f64>().unwrap() < 1e-3);
    }
}
