//! The best linear code of root-local strands: principal components of the training
//! displacements, and the linear codec (probabilistic PCA as a VAE with no hidden layers)
//! built from them.
//!
//! Works in the codec's internal layout (component-major displacements in units of
//! `length_scale`, see [`crate::model`]). The covariance is accumulated in f64 in fixed
//! row chunks summed in order, and diagonalised by cyclic Jacobi rotations, so the result
//! is deterministic; each eigenvector's sign is fixed by making its largest-magnitude entry
//! positive.

use crate::frame::{SEGMENTS, STRAND_DIM};
use crate::model::{displacements_to_tensor, CodecConfig, StrandCodec};
use crate::CodecError;
use candle_core::{DType, Device, Tensor};
use rayon::prelude::*;

/// Which vectors the components are computed on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PcaSpace {
    /// The 99 segment displacements (minimises squared displacement error).
    Displacements,
    /// The 99 root-local points, the running sums of the displacements (minimises squared
    /// point error, the reconstruction metric).
    Points,
}

/// Running sum along the segments of each component block (displacements → points).
fn cumulate(row: &mut [f64]) {
    for k in 0..3 {
        let mut acc = 0.0;
        for v in &mut row[k * SEGMENTS..(k + 1) * SEGMENTS] {
            acc += *v;
            *v = acc;
        }
    }
}

/// Differences along the segments of each component block (points → displacements).
fn differentiate(row: &[f64]) -> Vec<f64> {
    let mut out = row.to_vec();
    for k in 0..3 {
        for j in (1..SEGMENTS).rev() {
            out[k * SEGMENTS + j] -= row[k * SEGMENTS + j - 1];
        }
    }
    out
}

/// Principal components of a set of strands.
#[derive(Clone, Debug)]
pub struct Pca {
    /// The space of `mean` and `components`.
    pub space: PcaSpace,
    /// Mean displacement vector (297, network units, component-major).
    pub mean: Vec<f64>,
    /// All eigenvectors as rows (297 × 297), by decreasing eigenvalue.
    pub components: Vec<f64>,
    /// Eigenvalues of the covariance, decreasing.
    pub eigenvalues: Vec<f64>,
    /// The length scale the units refer to (metres per unit).
    pub length_scale: f32,
}

/// Rows per covariance chunk.
const CHUNK: usize = 4096;

impl Pca {
    /// Principal components of root-local displacements (segment-major metres, as in a
    /// [`crate::corpus::Corpus`]), in units of `length_scale`.
    pub fn fit(disp: &[f32], length_scale: f32, space: PcaSpace) -> Result<Pca, CodecError> {
        let n = disp.len() / STRAND_DIM;
        if n < 2 || !disp.len().is_multiple_of(STRAND_DIM) {
            return Err(CodecError::Config(format!("PCA needs at least 2 whole strands, got {} floats", disp.len())));
        }
        let x = displacements_to_tensor(disp, length_scale, DType::F64)?;
        let mut x = x.flatten_all()?.to_vec1::<f64>()?;
        let d = STRAND_DIM;
        if space == PcaSpace::Points {
            x.par_chunks_mut(d).for_each(cumulate);
        }
        let mut mean = vec![0f64; d];
        for row in x.chunks_exact(d) {
            for (m, v) in mean.iter_mut().zip(row) {
                *m += v;
            }
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        // Σ (x − μ)ᵀ(x − μ) per chunk (gemm), chunks summed in order.
        let partial: Vec<Vec<f64>> = x
            .par_chunks(CHUNK * d)
            .map(|chunk| {
                let rows = chunk.len() / d;
                let centred: Vec<f64> = chunk.iter().enumerate().map(|(i, v)| v - mean[i % d]).collect();
                let mut cov = vec![0f64; d * d];
                // SAFETY: `centred` is rows × d row-major; cov is d × d; read as
                // centredᵀ (d × rows: column stride d, row stride 1) times centred.
                unsafe {
                    gemm::gemm(
                        d,
                        d,
                        rows,
                        cov.as_mut_ptr(),
                        1,
                        d as isize,
                        false,
                        centred.as_ptr(),
                        d as isize,
                        1,
                        centred.as_ptr(),
                        1,
                        d as isize,
                        1.0,
                        1.0,
                        false,
                        false,
                        false,
                        gemm::Parallelism::None,
                    );
                }
                cov
            })
            .collect();
        let mut cov = vec![0f64; d * d];
        for p in &partial {
            for (c, v) in cov.iter_mut().zip(p) {
                *c += v;
            }
        }
        cov.iter_mut().for_each(|c| *c /= (n - 1) as f64);
        let (eigenvalues, components) = symmetric_eigen(cov, d)?;
        Ok(Pca { space, mean, components, eigenvalues, length_scale })
    }

    /// Fraction of the total variance captured by the first `k` components.
    pub fn explained(&self, k: usize) -> f64 {
        let total: f64 = self.eigenvalues.iter().map(|v| v.max(0.0)).sum();
        self.eigenvalues.iter().take(k).map(|v| v.max(0.0)).sum::<f64>() / total.max(1e-300)
    }

    /// The linear codec with a `k`-dimensional whitened code: encoder
    /// `z_j = (x − μ) · b_j / √λ_j` (log-variance output `log_variance` for every
    /// dimension), decoder `x̂ = μ + Σ_j z_j √λ_j b_j` (no hidden layers, no skip). Its
    /// encode → decode is the orthogonal projection onto the first `k` components, the
    /// smallest mean squared reconstruction error (in the PCA's space) of any linear code
    /// of that size on the data it was fitted to. Whitening gives every latent unit
    /// variance over the corpus, as a VAE's N(0, I) prior does, so optimiser step sizes
    /// tuned for a VAE latent (the NST fit, the pipeline) mean the same here.
    pub fn to_codec(&self, k: usize, log_variance: f32) -> Result<StrandCodec, CodecError> {
        let d = STRAND_DIM;
        if k == 0 || k > d {
            return Err(CodecError::Config(format!("PCA code size {k} is outside 1..={d}")));
        }
        let config = CodecConfig {
            latent: k,
            decoder_hidden: 1,
            decoder_layers: 0,
            encoder_hidden: 1,
            encoder_layers: 0,
            linear_skip: false,
            length_scale: self.length_scale,
        };
        let b = &self.components[..k * d]; // k × d rows, in `space`.
        let mut enc_w = vec![0f32; d * 2 * k]; // [in = d displacements, out = 2k]
        let mut enc_b = vec![log_variance; 2 * k];
        for j in 0..k {
            let row = &b[j * d..(j + 1) * d];
            let sd = self.eigenvalues[j].max(1e-12).sqrt();
            let mu_proj: f64 = self.mean.iter().zip(row).map(|(m, v)| m * v).sum::<f64>() / sd;
            // z_j = (P x − μ) · b_j with P the running sum: the weight of displacement i is
            // the sum of b_j over the points at or after it (Pᵀ b_j).
            let w = match self.space {
                PcaSpace::Displacements => row.to_vec(),
                PcaSpace::Points => {
                    let mut w = row.to_vec();
                    for kk in 0..3 {
                        for i in (0..SEGMENTS - 1).rev() {
                            w[kk * SEGMENTS + i] += w[kk * SEGMENTS + i + 1];
                        }
                    }
                    w
                }
            };
            for i in 0..d {
                enc_w[i * 2 * k + j] = (w[i] / sd) as f32;
            }
            enc_b[j] = -mu_proj as f32;
        }
        // The decoder emits displacements: point-space rows are differenced.
        let to_disp = |row: &[f64]| match self.space {
            PcaSpace::Displacements => row.to_vec(),
            PcaSpace::Points => differentiate(row),
        };
        let dec_w: Vec<f32> = b
            .chunks_exact(d)
            .enumerate()
            .flat_map(|(j, row)| {
                let sd = self.eigenvalues[j].max(1e-12).sqrt();
                to_disp(row).into_iter().map(move |v| (v * sd) as f32)
            })
            .collect(); // [k, d]
        let dec_b: Vec<f32> = to_disp(&self.mean).into_iter().map(|v| v as f32).collect();
        let t = |v: Vec<f32>, s: &[usize]| Tensor::from_vec(v, s, &Device::Cpu);
        let weights = vec![t(enc_w, &[d, 2 * k])?, t(enc_b, &[2 * k])?, t(dec_w, &[k, d])?, t(dec_b, &[d])?];
        StrandCodec::from_weights(config, weights)
    }
}

/// Eigen-decomposition of a symmetric `d × d` matrix (row-major) by cyclic Jacobi
/// rotations: eigenvalues decreasing and eigenvectors as rows, sign-normalised.
pub fn symmetric_eigen(mut a: Vec<f64>, d: usize) -> Result<(Vec<f64>, Vec<f64>), CodecError> {
    let mut v = vec![0f64; d * d]; // columns are eigenvectors
    for i in 0..d {
        v[i * d + i] = 1.0;
    }
    let norm: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..60 {
        let off: f64 = (0..d)
            .flat_map(|i| (0..d).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * d + j] * a[i * d + j])
            .sum::<f64>()
            .sqrt();
        if off <= 1e-14 * norm.max(1e-300) {
            break;
        }
        for p in 0..d {
            for q in p + 1..d {
                let apq = a[p * d + q];
                if apq.abs() <= 1e-300 {
                    continue;
                }
                let (app, aqq) = (a[p * d + p], a[q * d + q]);
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // A ← Jᵀ A J on rows/columns p, q.
                for k in 0..d {
                    let (akp, akq) = (a[k * d + p], a[k * d + q]);
                    a[k * d + p] = c * akp - s * akq;
                    a[k * d + q] = s * akp + c * akq;
                }
                for k in 0..d {
                    let (apk, aqk) = (a[p * d + k], a[q * d + k]);
                    a[p * d + k] = c * apk - s * aqk;
                    a[q * d + k] = s * apk + c * aqk;
                }
                for k in 0..d {
                    let (vkp, vkq) = (v[k * d + p], v[k * d + q]);
                    v[k * d + p] = c * vkp - s * vkq;
                    v[k * d + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&i, &j| a[j * d + j].total_cmp(&a[i * d + i]).then(i.cmp(&j)));
    let values: Vec<f64> = order.iter().map(|&i| a[i * d + i]).collect();
    let mut rows = vec![0f64; d * d];
    for (r, &i) in order.iter().enumerate() {
        let col: Vec<f64> = (0..d).map(|k| v[k * d + i]).collect();
        let big = col.iter().fold(0f64, |m, x| if x.abs() > m.abs() { *x } else { m });
        let sign = if big < 0.0 { -1.0 } else { 1.0 };
        for k in 0..d {
            rows[r * d + k] = sign * col[k];
        }
    }
    if values.iter().chain(&rows).any(|x| !x.is_finite()) {
        return Err(CodecError::Diverged("PCA eigen-decomposition"));
    }
    Ok((values, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_diagonalises_a_symmetric_matrix() {
        let d = 5;
        let mut a = vec![0f64; d * d];
        for i in 0..d {
            for j in 0..d {
                a[i * d + j] = 1.0 / (1.0 + (i + j) as f64) + if i == j { i as f64 } else { 0.0 };
            }
        }
        let (vals, vecs) = symmetric_eigen(a.clone(), d).unwrap();
        for r in 0..d {
            let v = &vecs[r * d..(r + 1) * d];
            for i in 0..d {
                let av: f64 = (0..d).map(|j| a[i * d + j] * v[j]).sum();
                assert!((av - vals[r] * v[i]).abs() < 1e-10, "A v = λ v fails for eigenpair {r}");
            }
            if r > 0 {
                assert!(vals[r] <= vals[r - 1]);
            }
        }
    }

    #[test]
    fn pca_codec_projects_onto_the_components() {
        let data = crate::corpus::synthetic(400, 2);
        for space in [PcaSpace::Displacements, PcaSpace::Points] {
            check_pca(&data, space);
        }
    }

    fn check_pca(data: &crate::corpus::Corpus, space: PcaSpace) {
        let pca = Pca::fit(&data.disp, 0.005, space).unwrap();
        assert!(pca.explained(64) > 0.9 && pca.explained(297) > 0.999_999);
        // All 297 components: reconstruction is exact up to f32 rounding.
        let full = pca.to_codec(297, -4.0).unwrap();
        let rec = full.reconstruct_local(&data.disp).unwrap();
        let err = rec.iter().zip(&data.disp).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
        assert!(err < 1e-5, "full-rank PCA codec error {err} m");
        // Fewer components: error grows monotonically.
        let e = |k: usize| {
            let c = pca.to_codec(k, -4.0).unwrap();
            crate::train::error_stats(&data.disp, &c.reconstruct_local(&data.disp).unwrap()).mean_m
        };
        assert!(e(16) > e(32) && e(32) > e(64));
        if space == PcaSpace::Points {
            // The point-space code minimises squared point error: at least as good as the
            // displacement-space code on the data it was fitted to, in RMS point error.
            let rms = |c: &StrandCodec| {
                let rec = c.reconstruct_local(&data.disp).unwrap();
                let (a, b) = (crate::model::local_points_host(&data.disp), crate::model::local_points_host(&rec));
                a.iter().zip(&b).map(|(x, y)| ((x - y) as f64).powi(2)).sum::<f64>()
            };
            let disp_pca = Pca::fit(&data.disp, 0.005, PcaSpace::Displacements).unwrap();
            assert!(rms(&pca.to_codec(32, -4.0).unwrap()) <= 1.0001 * rms(&disp_pca.to_codec(32, -4.0).unwrap()));
        }
        assert!(pca.to_codec(0, 0.0).is_err() && Pca::fit(&data.disp[..297], 0.005, space).is_err());
    }
}
