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
