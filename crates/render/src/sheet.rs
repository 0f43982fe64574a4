//! Labelled contact sheets of many previews (the hairstyle sheets of docs/), with a 5×7
//! pixel font for the labels.

use crate::image::Image;
use crate::RenderError;

/// Tiles labelled images (all one size) into a sheet with `columns` columns on white, each
/// label in a 14-pixel band above its image.
pub fn contact_sheet(cells: &[(String, Image)], columns: usize) -> Result<Image, RenderError> {
    let first = cells.first().ok_or_else(|| RenderError::Invalid("no images for a contact sheet".into()))?;
    let (cw, ch) = (first.1.width, first.1.height);
    if cells.iter().any(|(_, i)| i.width != cw || i.height != ch) {
        return Err(RenderError::Invalid("contact sheet images differ in size".into()));
    }
    let columns = columns.max(1);
    let label_h = 14usize;
    let rows = cells.len().div_ceil(columns);
    let mut out = Image::filled(cw * columns, rows * (ch + label_h), [1.0; 3]);
    for (k, (label, img)) in cells.iter().enumerate() {
        let (x0, y0) = ((k % columns) * cw, (k / columns) * (ch + label_h));
        draw_text(&mut out, x0 + 4, y0 + 3, label, [0.12; 3]);
        for y in 0..ch {
            let dst = (y0 + label_h + y) * out.width + x0;
            out.data[dst..dst + cw].copy_from_slice(&img.data[y * cw..(y + 1) * cw]);
        }
    }
    Ok(out)
}

/// A 5×7 pixel font for labels: upper-case letters, digits, `_ - . /` and space.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        'A' => [14, 17, 17, 31, 17, 17, 17],
        'B' => [30, 17, 17, 30, 17, 17, 30],
        'C' => [14, 17, 16, 16, 16, 17, 14],
        'D' => [30, 17, 17, 17, 17, 17, 30],
        'E' => [31, 16, 16, 30, 16, 16, 31],
        'F' => [31, 16, 16, 30, 16, 16, 16],
        'G' => [14, 17, 16, 23, 17, 17, 15],
        'H' => [17, 17, 17, 31, 17, 17, 17],
        'I' => [14, 4, 4, 4, 4, 4, 14],
        'J' => [7, 2, 2, 2, 2, 18, 12],
        'K' => [17, 18, 20, 24, 20, 18, 17],
        'L' => [16, 16, 16, 16, 16, 16, 31],
        'M' => [17, 27, 21, 21, 17, 17, 17],
        'N' => [17, 17, 25, 21, 19, 17, 17],
        'O' => [14, 17, 17, 17, 17, 17, 14],
        'P' => [30, 17, 17, 30, 16, 16, 16],
        'Q' => [14, 17, 17, 17, 21, 18, 13],
        'R' => [30, 17, 17, 30, 20, 18, 17],
        'S' => [15, 16, 16, 14, 1, 1, 30],
        'T' => [31, 4, 4, 4, 4, 4, 4],
        'U' => [17, 17, 17, 17, 17, 17, 14],
        'V' => [17, 17, 17, 17, 17, 10, 4],
        'W' => [17, 17, 17, 21, 21, 21, 10],
        'X' => [17, 17, 10, 4, 10, 17, 17],
        'Y' => [17, 17, 10, 4, 4, 4, 4],
        'Z' => [31, 1, 2, 4, 8, 16, 31],
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        '_' => [0, 0, 0, 0, 0, 0, 31],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        '/' => [1, 1, 2, 4, 8, 16, 16],
        _ => [0; 7],
    }
}

/// Draws `text` with its top-left at (x, y), clipped to the image.
pub fn draw_text(img: &mut Image, x: usize, y: usize, text: &str, color: [f32; 3]) {
    for (k, c) in text.chars().enumerate() {
        for (row, bits) in glyph(c).iter().enumerate() {
            for col in 0..5usize {
                if bits & (16 >> col) != 0 {
                    let (px, py) = (x + k * 6 + col, y + row);
                    if px < img.width && py < img.height {
                        img.data[py * img.width + px] = color;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sheet_tiles_cells_under_their_labels() {
        let a = Image::filled(20, 10, [1.0, 0.0, 0.0]);
        let b = Image::filled(20, 10, [0.0, 0.0, 1.0]);
        let s = contact_sheet(&[("A".into(), a.clone()), ("B".into(), b), ("C".into(), a)], 2).unwrap();
        assert_eq!((s.width, s.height), (40, 48));
        assert_eq!(s.data[14 * 40 + 5], [1.0, 0.0, 0.0]);
        assert_eq!(s.data[14 * 40 + 25], [0.0, 0.0, 1.0]);
        // The label's ink is there: the top band is not all white.
        assert!(s.data[..14 * 20].iter().any(|p| *p != [1.0; 3]));
        assert!(contact_sheet(&[], 2).is_err());
    }
}
