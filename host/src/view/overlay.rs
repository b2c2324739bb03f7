//! The viewer's overlay: the frame rate, the target, the level and block
//! size on screen and the misses so far, drawn into the window's buffer in
//! the top left corner with the built-in bitmap font ([`crate::font`]).
//!
//! The image under the overlay changes only when a frame is shown, while
//! the text changes every frame (idle and refinement frames too), so the
//! overlay keeps the pixels it covers: each frame puts them back, then
//! saves the new box's and draws over it. A new image overwrites the whole
//! buffer, and then there is nothing to put back. The box darkens the image
//! to a quarter rather than hiding it, and its text is white. Nothing here
//! allocates after construction: the lines are formatted into strings of
//! fixed capacity and the saved pixels fit a buffer sized for the largest
//! box.

use crate::font::{draw_text_xrgb, ADVANCE, GLYPH_H};
use std::fmt::Write;

/// Lines of text.
const LINES: usize = 3;

/// Longest line, characters (longer ones are cut).
const LINE_CHARS: usize = 40;

/// The text colour, `0RGB`.
const TEXT: u32 = 0x00ff_ffff;

/// What the overlay shows.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OverlayInfo {
    /// Frames per second, measured.
    pub fps: f64,
    /// The target rate, Hz.
    pub hz: f64,
    /// Level and block size of the image on screen, if any.
    pub shown: Option<(usize, u8)>,
    /// Frames over budget so far, and frames.
    pub misses: u64,
    pub frames: u64,
}

/// The overlay's state.
pub struct Overlay {
    /// Drawn at all (the `o` key toggles it).
    pub on: bool,
    size: (u32, u32),
    scale: i32,
    /// Width and height of the box drawn last at the top left, whose image
    /// pixels are `under`, row by row.
    drawn: Option<(u32, u32)>,
    under: Vec<u32>,
    lines: [String; LINES],
}

impl Overlay {
    /// The overlay of a `w x h` window, drawn at twice the font's size on
    /// windows 1024 pixels wide or more.
    pub fn new(on: bool, (w, h): (u32, u32)) -> Overlay {
        let scale = if w >= 1024 { 2 } else { 1 };
        let (bw, bh) = Overlay::box_size(scale, LINE_CHARS, (w, h));
        Overlay {
            on,
            size: (w, h),
            scale,
            drawn: None,
            under: Vec::with_capacity((bw * bh) as usize),
            lines: std::array::from_fn(|_| String::with_capacity(4 * LINE_CHARS)),
        }
    }

    /// The box of `chars` characters a line at `scale`, clipped to the
    /// window.
    fn box_size(scale: i32, chars: usize, (w, h): (u32, u32)) -> (u32, u32) {
        let pad = 3 * scale;
        let bw = chars as i32 * ADVANCE * scale + 2 * pad;
        let bh = LINES as i32 * (GLYPH_H + 3) * scale + 2 * pad;
        ((bw as u32).min(w), (bh as u32).min(h))
    }

    /// The whole buffer was replaced by a new image: nothing to put back.
    pub fn image_replaced(&mut self) {
        self.drawn = None;
    }

    /// Put back the image pixels under the last box.
    fn restore(&mut self, fb: &mut [u32]) {
        let w = self.size.0 as usize;
        if let Some((bw, bh)) = self.drawn.take() {
            let bw = bw as usize;
            for (y, row) in self.under.chunks(bw).take(bh as usize).enumerate() {
                if let Some(dst) = fb.get_mut(y * w..y * w + bw) {
                    dst.copy_from_slice(row);
                }
            }
        }
    }

    /// Draw the overlay of `info` onto `fb` (the window's `w x h` buffer,
    /// holding the image on screen and the last overlay drawn), or only
    /// take the last one off when the overlay is off.
    pub fn draw(&mut self, fb: &mut [u32], info: &OverlayInfo) {
        self.restore(fb);
        if !self.on {
            return;
        }
        for l in &mut self.lines {
            l.clear();
        }
        let [a, b, c] = &mut self.lines;
        let _ = write!(a, "{:.1} FPS, TARGET {} HZ", info.fps, info.hz);
        let _ = match info.shown {
            Some((level, p)) => write!(b, "LEVEL {level}, P={p}"),
            None => write!(b, "LEVEL -, P=-"),
        };
        let _ = write!(c, "MISSES {}/{}", info.misses, info.frames);
        for l in &mut self.lines {
            if l.len() > LINE_CHARS {
                l.truncate(LINE_CHARS);
            }
        }
        let chars = self.lines.iter().map(String::len).max().unwrap_or(0);
        let (w, h) = self.size;
        let (bw, bh) = Overlay::box_size(self.scale, chars, (w, h));
        let (wu, bwu) = (w as usize, bw as usize);
        self.under.clear();
        for y in 0..bh as usize {
            let Some(row) = fb.get_mut(y * wu..y * wu + bwu) else {
                break;
            };
            self.under.extend_from_slice(row);
            for p in row {
                *p = (*p >> 2) & 0x003f_3f3f;
            }
        }
        self.drawn = Some((bw, bh));
        let pad = 3 * self.scale;
        for (k, line) in self.lines.iter().enumerate() {
            let y = pad + k as i32 * (GLYPH_H + 3) * self.scale;
            draw_text_xrgb(fb, (w, h), (pad, y), line, self.scale, TEXT);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(w: u32, h: u32) -> Vec<u32> {
        (0..w * h)
            .map(|i| 0x0080_4020 ^ i.wrapping_mul(2_654_435_761))
            .collect()
    }

    #[test]
    fn the_overlay_covers_its_box_only_and_comes_off_again() {
        let (w, h) = (200u32, 120u32);
        let img: Vec<u32> = image(w, h).iter().map(|p| p & 0x00ff_ffff).collect();
        let mut fb = img.clone();
        let mut o = Overlay::new(true, (w, h));
        let info = OverlayInfo {
            fps: 29.96,
            hz: 30.0,
            shown: Some((3, 9)),
            misses: 2,
            frames: 120,
        };
        o.draw(&mut fb, &info);
        let (bw, bh) = o.drawn.unwrap();
        let mut white = 0;
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                if x >= bw || y >= bh {
                    assert_eq!(fb[i], img[i], "({x}, {y}) outside the box");
                } else if fb[i] == TEXT {
                    white += 1;
                } else {
                    assert_eq!(fb[i], (img[i] >> 2) & 0x003f_3f3f);
                }
            }
        }
        assert!(white > 100, "{white} text pixels");
        // A longer text next frame: drawn over the image, not over the old
        // box.
        o.draw(
            &mut fb,
            &OverlayInfo {
                misses: 12_345,
                frames: 1_000_000,
                ..info
            },
        );
        let (bw2, _) = o.drawn.unwrap();
        assert!(bw2 >= bw);
        for x in 0..w {
            let i = (bh + 1) as usize * w as usize + x as usize;
            assert_eq!(fb[i], img[i]);
        }
        // Off: the image as it was, bit for bit.
        o.on = false;
        o.draw(&mut fb, &info);
        assert_eq!(fb, img);
        // A replaced image is not restored over.
        o.on = true;
        o.draw(&mut fb, &info);
        let fresh = vec![7u32; (w * h) as usize];
        fb.copy_from_slice(&fresh);
        o.image_replaced();
        o.on = false;
        o.draw(&mut fb, &info);
        assert_eq!(fb, fresh);
    }

    #[test]
    fn a_window_smaller_than_the_box_is_clipped() {
        let (w, h) = (20u32, 8u32);
        let img = image(w, h);
        let mut fb = img.clone();
        let mut o = Overlay::new(true, (w, h));
        o.draw(&mut fb, &OverlayInfo::default());
        assert_eq!(o.drawn, Some((w, h)));
        o.on = false;
        o.draw(&mut fb, &OverlayInfo::default());
        assert_eq!(fb, img);
    }
}
