//! A real screenshot of the viewer's window: the pixels the X server holds
//! for it, read back with `XGetImage` over a second connection.
//!
//! The framebuffer the viewer hands to minifb is only what it meant to show;
//! reading the window back from the server also checks the path through
//! minifb and X. libX11 is opened at run time (x11-dl), as minifb does, so
//! the build needs no X library.
//!
//! The read-back is on its own connection, and X orders requests per client
//! only, so the caller retries until the server's copy matches the last
//! image put (or gives up and says so).

use anyhow::{bail, Context};
use std::os::raw::c_int;
use x11_dl::xlib;

/// X errors during the read-back (a window unmapped under us) are reported
/// through the returned null image, not by Xlib's default handler, which
/// would end the process.
unsafe extern "C" fn ignore_x_error(_: *mut xlib::Display, _: *mut xlib::XErrorEvent) -> c_int {
    0
}

/// The 8-bit value of the channel under `mask` in `pixel`.
fn channel(pixel: u64, mask: u64) -> u8 {
    if mask == 0 {
        return 0;
    }
    let shift = mask.trailing_zeros();
    let bits = (mask >> shift).count_ones();
    let v = (pixel & mask) >> shift;
    let max = (1u64 << bits) - 1;
    ((v * 255 + max / 2) / max) as u8
}

/// Read the `w x h` contents of X window `window` as RGB8, row-major.
pub fn grab_window(window: u64, w: u32, h: u32) -> anyhow::Result<Vec<u8>> {
    let x = xlib::Xlib::open().map_err(|e| anyhow::anyhow!("loading libX11: {e}"))?;
    // SAFETY: plain Xlib calls on a display opened here and closed before
    // returning; the image is checked for null and its size before reading,
    // and destroyed once.
    unsafe {
        let dpy = (x.XOpenDisplay)(std::ptr::null());
        if dpy.is_null() {
            bail!("cannot open the X display for the screenshot");
        }
        let result = (|| {
            let mut attr: xlib::XWindowAttributes = std::mem::zeroed();
            if (x.XGetWindowAttributes)(dpy, window, &mut attr) == 0 {
                bail!("window 0x{window:x}: no attributes (is it open?)");
            }
            if attr.map_state != xlib::IsViewable {
                bail!("window 0x{window:x} is not viewable");
            }
            if attr.width < w as c_int || attr.height < h as c_int {
                bail!(
                    "window 0x{window:x} is {}x{}, smaller than the {w}x{h} image",
                    attr.width,
                    attr.height
                );
            }
            let old = (x.XSetErrorHandler)(Some(ignore_x_error));
            let img = (x.XGetImage)(dpy, window, 0, 0, w, h, !0, xlib::ZPixmap);
            (x.XSync)(dpy, 0);
            (x.XSetErrorHandler)(old);
            if img.is_null() {
                bail!("XGetImage of window 0x{window:x} failed");
            }
            let im = &*img;
            let (rm, gm, bm) = (
                im.red_mask as u64,
                im.green_mask as u64,
                im.blue_mask as u64,
            );
            let ok = im.width >= w as c_int && im.height >= h as c_int;
            let mut rgb = Vec::with_capacity((w * h * 3) as usize);
            if ok {
                for j in 0..h as c_int {
                    for i in 0..w as c_int {
                        let p = (x.XGetPixel)(img, i, j) as u64;
                        rgb.extend_from_slice(&[channel(p, rm), channel(p, gm), channel(p, bm)]);
                    }
                }
            }
            (x.XDestroyImage)(img);
            if !ok {
                bail!("XGetImage returned a smaller image than asked for");
            }
            Ok(rgb)
        })();
        (x.XCloseDisplay)(dpy);
        result.context("reading the window back from the X server")
    }
}

#[cfg(test)]
mod tests {
    use super::channel;

    #[test]
    fn channels_scale_to_eight_bits() {
        assert_eq!(channel(0x00ab_cdef, 0x00ff_0000), 0xab);
        assert_eq!(channel(0x00ab_cdef, 0x0000_00ff), 0xef);
        // 5-6-5: full scale maps to 255, zero to 0.
        assert_eq!(channel(0xf800, 0xf800), 255);
        assert_eq!(channel(0x07e0, 0x07e0), 255);
        assert_eq!(channel(0x0000, 0x001f), 0);
        assert_eq!(channel(0x1234, 0), 0);
    }
}
