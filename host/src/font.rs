//! A 5 x 7 pixel font for text that has to be pixels: the montage labels
//! of `tetcast tradeoff` and the overlay of `tetcast view`.
//!
//! The montage is a PNG and the viewer's window a framebuffer, so their
//! text is pixels: drawing it from a font file would need a system font
//! (font-kit and fontconfig) or one shipped with the binary, and this
//! project uses neither. So it comes from this table of hand-drawn glyphs:
//! upper-case letters, digits and the punctuation the labels use (lower
//! case is drawn as upper case, anything else as `?`). [`draw_text`] writes
//! them straight into an RGB8 buffer, [`draw_text_xrgb`] into the viewer's
//! `0RGB` words. (The Pareto chart is SVG, whose text needs no font: see
//! [`crate::chart`].)

/// Glyph width in font pixels.
pub const GLYPH_W: i32 = 5;
/// Glyph height in font pixels.
pub const GLYPH_H: i32 = 7;
/// Horizontal advance per character in font pixels (glyph and a gap).
pub const ADVANCE: i32 = 6;

/// The 7 rows of `c`'s glyph, bit 4 the leftmost column.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        ' ' => [0; 7],
        '0' => [0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e],
        '1' => [0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e],
        '2' => [0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f],
        '3' => [0x1f, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0e],
        '4' => [0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02],
        '5' => [0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e],
        '6' => [0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e],
        '7' => [0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e],
        '9' => [0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c],
        'A' => [0x0e, 0x11, 0x11, 0x1f, 0x11, 0x11, 0x11],
        'B' => [0x1e, 0x11, 0x11, 0x1e, 0x11, 0x11, 0x1e],
        'C' => [0x0e, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0e],
        'D' => [0x1c, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1c],
        'E' => [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x1f],
        'F' => [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x10],
        'G' => [0x0e, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0f],
        'H' => [0x11, 0x11, 0x11, 0x1f, 0x11, 0x11, 0x11],
        'I' => [0x0e, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0e],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0c],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1f],
        'M' => [0x11, 0x1b, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0e, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e],
        'P' => [0x1e, 0x11, 0x11, 0x1e, 0x10, 0x10, 0x10],
        'Q' => [0x0e, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0d],
        'R' => [0x1e, 0x11, 0x11, 0x1e, 0x14, 0x12, 0x11],
        'S' => [0x0f, 0x10, 0x10, 0x0e, 0x01, 0x01, 0x1e],
        'T' => [0x1f, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0a, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0a],
        'X' => [0x11, 0x11, 0x0a, 0x04, 0x0a, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0a, 0x04, 0x04, 0x04],
        'Z' => [0x1f, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1f],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0c, 0x0c],
        ',' => [0x00, 0x00, 0x00, 0x00, 0x0c, 0x04, 0x08],
        '%' => [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
        '=' => [0x00, 0x00, 0x1f, 0x00, 0x1f, 0x00, 0x00],
        '-' => [0x00, 0x00, 0x00, 0x1f, 0x00, 0x00, 0x00],
        '+' => [0x00, 0x04, 0x04, 0x1f, 0x04, 0x04, 0x00],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        '/' => [0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00],
        ':' => [0x00, 0x0c, 0x0c, 0x00, 0x0c, 0x0c, 0x00],
        '_' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1f],
        '\'' => [0x04, 0x04, 0x08, 0x00, 0x00, 0x00, 0x00],
        '*' => [0x00, 0x04, 0x15, 0x0e, 0x15, 0x04, 0x00],
        _ => [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04],
    }
}

/// Width in pixels of `text` drawn at `scale`.
pub fn text_width(text: &str, scale: i32) -> i32 {
    let n = text.chars().count() as i32;
    if n == 0 {
        0
    } else {
        (n * ADVANCE - (ADVANCE - GLYPH_W)) * scale
    }
}

/// Call `put(x, y)` for every lit pixel of `text` at `scale`, with the top
/// left of the first glyph at `(0, 0)`.
fn for_each_pixel(text: &str, scale: i32, mut put: impl FnMut(i32, i32)) {
    for (k, c) in text.chars().enumerate() {
        let g = glyph(c);
        let x0 = k as i32 * ADVANCE * scale;
        for (row, bits) in g.iter().enumerate() {
            for col in 0..GLYPH_W {
                if bits & (0x10 >> col) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            put(x0 + col * scale + dx, row as i32 * scale + dy);
                        }
                    }
                }
            }
        }
    }
}

/// Call `put(i)` with the row-major index of every lit pixel of `text` at
/// `scale` in a `w x h` image, its top left at `(x, y)`; pixels outside the
/// image are skipped.
fn for_each_index(
    (w, h): (u32, u32),
    (x, y): (i32, i32),
    text: &str,
    scale: i32,
    mut put: impl FnMut(usize),
) {
    for_each_pixel(text, scale, |px, py| {
        let (px, py) = (x + px, y + py);
        if px >= 0 && py >= 0 && (px as u32) < w && (py as u32) < h {
            put(py as usize * w as usize + px as usize);
        }
    });
}

/// Draw `text` into a row-major RGB8 buffer of `w x h` with its top left at
/// `(x, y)`; pixels outside the buffer are skipped.
pub fn draw_text(
    rgb: &mut [u8],
    size: (u32, u32),
    at: (i32, i32),
    text: &str,
    scale: i32,
    color: [u8; 3],
) {
    for_each_index(size, at, text, scale, |i| {
        if let Some(p) = rgb.get_mut(3 * i..3 * i + 3) {
            p.copy_from_slice(&color);
        }
    });
}

/// Draw `text` into a row-major buffer of `0RGB` words (the viewer's
/// window) of `w x h` with its top left at `(x, y)`; pixels outside the
/// buffer are skipped.
#[cfg(any(feature = "view", test))]
pub fn draw_text_xrgb(
    fb: &mut [u32],
    size: (u32, u32),
    at: (i32, i32),
    text: &str,
    scale: i32,
    color: u32,
) {
    for_each_index(size, at, text, scale, |i| {
        if let Some(p) = fb.get_mut(i) {
            *p = color;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_fit_five_columns_and_differ() {
        let chars = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ.,%=-+()/:_'*";
        let mut seen = std::collections::HashSet::new();
        for c in chars.chars() {
            let g = glyph(c);
            assert!(g.iter().all(|r| r & !0x1f == 0), "{c}: wider than 5");
            assert!(g.iter().any(|&r| r != 0), "{c}: blank");
            assert!(seen.insert(g), "{c}: same glyph as another");
        }
        assert_eq!(glyph('a'), glyph('A'));
    }

    #[test]
    fn text_lands_where_measured() {
        // "1" at scale 2: its stem is column 2 of the glyph, rows 0..7.
        let (w, h) = (40u32, 20u32);
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        draw_text(&mut rgb, (w, h), (3, 2), "1", 2, [255, 0, 0]);
        let lit = |x: u32, y: u32| rgb[3 * (y * w + x) as usize] == 255;
        assert!(lit(3 + 4, 2) && lit(3 + 5, 2 + 13));
        assert!(!lit(3, 2) && !lit(3 + 4, 2 + 14));
        let mut xmax = 0;
        for_each_pixel("W1", 3, |x, _| xmax = xmax.max(x));
        // The last lit column of "1" is its base's column 3.
        assert_eq!(xmax, ADVANCE * 3 + 3 * 3 + 2);
        assert_eq!(text_width("W1", 3), (2 * ADVANCE - 1) * 3);
    }

    #[test]
    fn both_buffers_get_the_same_pixels() {
        let (w, h) = (30u32, 12u32);
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        let mut fb = vec![0u32; (w * h) as usize];
        // Partly outside on the right: clipped alike.
        draw_text(&mut rgb, (w, h), (20, 1), "P=9", 1, [255, 255, 255]);
        draw_text_xrgb(&mut fb, (w, h), (20, 1), "P=9", 1, 0x00ff_ffff);
        let lit_rgb: Vec<bool> = rgb.chunks(3).map(|p| p[0] == 255).collect();
        let lit_fb: Vec<bool> = fb.iter().map(|&p| p == 0x00ff_ffff).collect();
        assert_eq!(lit_rgb, lit_fb);
        assert!(lit_fb.iter().any(|&l| l));
    }
}
