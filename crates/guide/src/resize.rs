//! A differentiable image resize for candle tensors: separable triangle-filter weights as two
//! small matrices, applied with matrix products (which candle differentiates), so gradients
//! reach the rendered pixels. candle's own `upsample_bilinear2d` has no backward.
//!
//! Upscaling is bilinear with half-pixel centres (PyTorch's `align_corners = False`);
//! downscaling widens the triangle by the scale factor (area-like antialiasing, as PIL and
//! `antialias = True` do), so every input pixel contributes and no pixel's gradient is lost.

use candle_core::{Device, Result, Tensor};

/// The `out × in` row-normalised weight matrix mapping `n_in` samples to `n_out`.
pub fn resize_weights(n_in: usize, n_out: usize) -> Vec<f32> {
    let mut w = vec![0.0f32; n_out * n_in];
    if n_in == 0 || n_out == 0 {
        return w;
    }
    let scale = n_in as f64 / n_out as f64;
    let support = scale.max(1.0);
    for o in 0..n_out {
        let centre = (o as f64 + 0.5) * scale - 0.5;
        let lo = (centre - support).floor().max(0.0) as usize;
        let hi = ((centre + support).ceil() as usize).min(n_in - 1);
        let mut sum = 0.0;
        let row = &mut w[o * n_in..(o + 1) * n_in];
        for (i, r) in row.iter_mut().enumerate().take(hi + 1).skip(lo) {
            let k = (1.0 - ((i as f64 - centre) / support).abs()).max(0.0);
            *r = k as f32;
            sum += k;
        }
        if sum <= 0.0 {
            // Only at the border when upscaling: clamp to the nearest sample.
            row[centre.round().clamp(0.0, (n_in - 1) as f64) as usize] = 1.0;
        } else {
            row.iter_mut().for_each(|r| *r = (*r as f64 / sum) as f32);
        }
    }
    w
}

/// Resizes a `(B, C, H, W)` tensor to `(B, C, height, width)`. Identity sizes return the input.
pub fn resize_bchw(x: &Tensor, height: usize, width: usize) -> Result<Tensor> {
    let (_, _, h, w) = x.dims4()?;
    if (h, w) == (height, width) {
        return Ok(x.clone());
    }
    let dev: &Device = x.device();
    let rx = Tensor::from_vec(resize_weights(w, width), (width, w), dev)?.to_dtype(x.dtype())?;
    let ry = Tensor::from_vec(resize_weights(h, height), (height, h), dev)?.to_dtype(x.dtype())?;
    let xw = x.broadcast_matmul(&rx.t()?)?; // (B, C, H, width)
    ry.broadcast_matmul(&xw) // (B, C, height, width)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_sum_to_one_and_constant_images_stay_constant() {
        for (a, b) in [(32, 8), (8, 32), (512, 64), (7, 5), (5, 7), (1, 4), (4, 1)] {
            let w = resize_weights(a, b);
            for r in w.chunks(a) {
                let s: f32 = r.iter().sum();
                assert!((s - 1.0).abs() < 1e-5, "{a}->{b}: row sum {s}");
            }
        }
        let x = Tensor::full(0.3f32, (1, 3, 20, 12), &Device::Cpu).unwrap();
        let y = resize_bchw(&x, 7, 9).unwrap();
        assert_eq!(y.dims4().unwrap(), (1, 3, 7, 9));
        let v: Vec<f32> = y.flatten_all().unwrap().to_vec1().unwrap();
        assert!(v.iter().all(|&v| (v - 0.3).abs() < 1e-6));
    }

    #[test]
    fn halving_averages_neighbours_and_every_input_pixel_contributes() {
        let w = resize_weights(8, 4);
        // Output 1 (centre at input 2.5) weights inputs 1..=4 as 1:3:3:1.
        let row = &w[8..16];
        assert!((row[2] - row[3]).abs() < 1e-6 && (row[1] - row[4]).abs() < 1e-6);
        assert!((row[2] / row[1] - 3.0).abs() < 1e-4);
        for i in 0..8 {
            assert!((0..4).any(|o| w[o * 8 + i] > 0.0), "input {i} unused");
        }
    }

    #[test]
    fn gradient_matches_the_transposed_weights() {
        let dev = Device::Cpu;
        let x = candle_core::Var::from_tensor(&Tensor::randn(0f32, 1.0, (1, 1, 6, 10), &dev).unwrap()).unwrap();
        let y = resize_bchw(x.as_tensor(), 4, 3).unwrap();
        let probe = Tensor::randn(0f32, 1.0, (1, 1, 4, 3), &dev).unwrap();
        let loss = (y * &probe).unwrap().sum_all().unwrap();
        let g = loss.backward().unwrap();
        let gx: Vec<f32> = g.get(&x).unwrap().flatten_all().unwrap().to_vec1().unwrap();
        let (ry, rx) = (resize_weights(6, 4), resize_weights(10, 3));
        let p: Vec<f32> = probe.flatten_all().unwrap().to_vec1().unwrap();
        for i in 0..6 {
            for j in 0..10 {
                let mut want = 0.0;
                for o in 0..4 {
                    for q in 0..3 {
                        want += ry[o * 6 + i] * rx[q * 10 + j] * p[o * 3 + q];
                    }
                }
                assert!((gx[i * 10 + j] - want).abs() < 1e-5);
            }
        }
    }
}
