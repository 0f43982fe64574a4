//! RGB float images, grids, and PNG / animated GIF output (written atomically: a temporary
//! name in the same folder, then a rename).

use crate::RenderError;
use std::path::Path;

/// An RGB image with values in [0, 1] (already display-encoded), row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[f32; 3]>,
}

impl Image {
    /// A `width × height` image filled with `c`.
    pub fn filled(width: usize, height: usize, c: [f32; 3]) -> Self {
        Self { width, height, data: vec![c; width * height] }
    }

    /// From `channels`-per-pixel floats (1 channel is repeated to grey, 3 copied).
    pub fn from_channels(width: usize, height: usize, channels: usize, v: &[f32]) -> Self {
        let data =
            v.chunks_exact(channels).map(|c| if channels >= 3 { [c[0], c[1], c[2]] } else { [c[0]; 3] }).collect();
        Self { width, height, data }
    }

    /// 8-bit RGB bytes (clamped, rounded).
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.data.iter().flat_map(|p| p.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)).collect()
    }

    /// Box-filters down by an integer factor.
    pub fn downsample(&self, k: usize) -> Image {
        if k <= 1 {
            return self.clone();
        }
        let (w, h) = (self.width / k, self.height / k);
        let mut data = vec![[0.0f32; 3]; w * h];
        let s = 1.0 / (k * k) as f32;
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0.0f32; 3];
                for dy in 0..k {
                    for dx in 0..k {
                        let p = self.data[(y * k + dy) * self.width + x * k + dx];
                        for c in 0..3 {
                            acc[c] += p[c];
                        }
                    }
                }
                data[y * w + x] = acc.map(|v| v * s);
            }
        }
        Image { width: w, height: h, data }
    }

    /// Side-by-side grid of equally sized images, `cols` per row.
    pub fn grid(images: &[Image], cols: usize) -> Result<Image, RenderError> {
        let first = images.first().ok_or_else(|| RenderError::Invalid("no images for a grid".into()))?;
        if images.iter().any(|i| i.width != first.width || i.height != first.height) {
            return Err(RenderError::Invalid("grid images differ in size".into()));
        }
        let cols = cols.clamp(1, images.len());
        let rows = images.len().div_ceil(cols);
        let (w, h) = (first.width, first.height);
        let mut out = Image::filled(w * cols, h * rows, [0.0; 3]);
        for (k, im) in images.iter().enumerate() {
            let (ox, oy) = ((k % cols) * w, (k / cols) * h);
            for y in 0..h {
                let dst = (oy + y) * out.width + ox;
                out.data[dst..dst + w].copy_from_slice(&im.data[y * w..(y + 1) * w]);
            }
        }
        Ok(out)
    }

    /// PNG bytes.
    pub fn png_bytes(&self) -> Result<Vec<u8>, RenderError> {
        let mut bytes = Vec::new();
        let enc = image::codecs::png::PngEncoder::new(&mut bytes);
        image::ImageEncoder::write_image(
            enc,
            &self.to_rgb8(),
            self.width as u32,
            self.height as u32,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| RenderError::Invalid(format!("PNG encoding failed: {e}")))?;
        Ok(bytes)
    }

    /// Writes a PNG atomically.
    pub fn save_png(&self, path: &Path) -> Result<(), RenderError> {
        write_atomic(path, &self.png_bytes()?)
    }
}

/// Writes an animated, looping GIF of equally sized frames (`delay_cs` hundredths of a
/// second per frame) atomically.
pub fn save_gif(frames: &[Image], delay_cs: u16, path: &Path) -> Result<(), RenderError> {
    let first = frames.first().ok_or_else(|| RenderError::Invalid("no frames for a GIF".into()))?;
    let (w, h) = (first.width, first.height);
    if w > u16::MAX as usize || h > u16::MAX as usize || frames.iter().any(|f| f.width != w || f.height != h) {
        return Err(RenderError::Invalid("GIF frames must share one size below 65536 pixels".into()));
    }
    let gif_err = |e: gif::EncodingError| RenderError::Invalid(format!("GIF encoding failed: {e}"));
    let mut bytes = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut bytes, w as u16, h as u16, &[]).map_err(gif_err)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
        for f in frames {
            let rgb = f.to_rgb8();
            let mut frame = gif::Frame::from_rgb_speed(w as u16, h as u16, &rgb, 10);
            frame.delay = delay_cs;
            enc.write_frame(&frame).map_err(gif_err)?;
        }
    }
    write_atomic(path, &bytes)
}

/// Writes `bytes` to `path` atomically ([`strandhead_geom::fs::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    strandhead_geom::fs::write_atomic(path, bytes)
        .map_err(|e| RenderError::Invalid(format!("cannot write {}: {e}", path.display())))
}

/// sRGB encoding of a linear value.
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Linear value of an sRGB-encoded one.
pub fn srgb_to_linear(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}
