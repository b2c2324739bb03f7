//! The image model's camera, re-derived from `image-model.md` alone.
//!
//! With `f = normalize(target - eye)`, `r = normalize(f x up)`, `u = r x f`,
//! pixel `(i, j)` of a `W x H` image is sampled through its centre:
//! `x = (2 (i + 0.5) / W - 1) a`, `y = (1 - 2 (j + 0.5) / H) b`; perspective
//! `b = tan(fov_y / 2)`, orthographic `b = height / 2`, and `a = b W / H`.

use crate::vec::V3;
use tetcast_core::render::camera::{Camera, Projection};

/// A camera resolved for one image size, by the spec's formulas.
#[derive(Clone, Copy, Debug)]
pub struct SpecView {
    /// Eye.
    pub eye: V3,
    /// Forward.
    pub f: V3,
    /// Right.
    pub r: V3,
    /// Up.
    pub u: V3,
    /// Image-plane half width.
    pub a: f64,
    /// Image-plane half height.
    pub b: f64,
    /// Width in pixels.
    pub w: u32,
    /// Height in pixels.
    pub h: u32,
    /// Perspective or orthographic.
    pub perspective: bool,
}

impl SpecView {
    /// Resolve `cam` for a `w x h` image.
    pub fn new(cam: &Camera, w: u32, h: u32) -> SpecView {
        let eye = V3::from_array(cam.eye);
        let f = (V3::from_array(cam.target) - eye).unit();
        let r = f.cross(V3::from_array(cam.up)).unit();
        let u = r.cross(f);
        let (b, perspective) = match cam.projection {
            Projection::Perspective { fov_y_deg } => ((fov_y_deg.to_radians() / 2.0).tan(), true),
            Projection::Orthographic { height } => (height / 2.0, false),
        };
        let a = b * w as f64 / h as f64;
        SpecView {
            eye,
            f,
            r,
            u,
            a,
            b,
            w,
            h,
            perspective,
        }
    }

    /// Image-plane point of pixel `(i, j)`'s centre.
    pub fn xy(&self, i: u32, j: u32) -> (f64, f64) {
        let x = (2.0 * (i as f64 + 0.5) / self.w as f64 - 1.0) * self.a;
        let y = (1.0 - 2.0 * (j as f64 + 0.5) / self.h as f64) * self.b;
        (x, y)
    }

    /// The ray (origin, unit direction) through the image-plane point `(x, y)`.
    pub fn ray_xy(&self, x: f64, y: f64) -> (V3, V3) {
        if self.perspective {
            (self.eye, (self.f + x * self.r + y * self.u).unit())
        } else {
            (self.eye + x * self.r + y * self.u, self.f)
        }
    }

    /// The ray of pixel `(i, j)`.
    pub fn ray(&self, i: u32, j: u32) -> (V3, V3) {
        let (x, y) = self.xy(i, j);
        self.ray_xy(x, y)
    }

    /// The ray of pixel `(i, j)` moved by `(dx, dy)` in the image plane
    /// (world units for orthographic, tangent units for perspective).
    pub fn ray_shifted(&self, i: u32, j: u32, dx: f64, dy: f64) -> (V3, V3) {
        let (x, y) = self.xy(i, j);
        self.ray_xy(x + dx, y + dy)
    }

    /// The eye for perspective views (the origin shared by every ray), or
    /// `None` for orthographic ones.
    pub fn eye_point(&self) -> Option<V3> {
        self.perspective.then_some(self.eye)
    }
}

/// An orthographic camera.
pub fn ortho(eye: [f64; 3], target: [f64; 3], up: [f64; 3], height: f64) -> Camera {
    Camera {
        eye,
        target,
        up,
        projection: Projection::Orthographic { height },
    }
}

/// A perspective camera.
pub fn persp(eye: [f64; 3], target: [f64; 3], up: [f64; 3], fov_y_deg: f64) -> Camera {
    Camera {
        eye,
        target,
        up,
        projection: Projection::Perspective { fov_y_deg },
    }
}

/// An up vector not parallel to `dir`.
pub fn up_for(dir: V3) -> [f64; 3] {
    let d = dir.unit();
    if d.z.abs() < 0.9 {
        [0.0, 0.0, 1.0]
    } else {
        [0.0, 1.0, 0.0]
    }
}
