//! The viewer's camera: an orbit about a fixed centre.
//!
//! Drags turn the eye about the initial camera's target (the mesh centre for
//! the automatic view) on a sphere whose pole is the initial camera's up
//! direction; the wheel moves the eye along its ray (or, orthographically,
//! scales the view height). The state is kept as azimuth, elevation and
//! distance rather than as a camera, so many small drags never accumulate
//! rounding into a skewed frame. Until the first change the initial camera is
//! returned bit for bit, so a viewer that was not touched shows exactly what
//! `tetcast render --camera` shows.

use glam::DVec3;
use std::f64::consts::PI;
use tetcast_core::render::camera::{Camera, Projection};

/// Largest elevation above or below the equator: the view direction must not
/// become parallel to the up direction.
const MAX_ELEVATION: f64 = 85.0 * PI / 180.0;

/// An orbiting camera.
#[derive(Clone, Copy, Debug)]
pub struct Orbit {
    initial: Camera,
    changed: bool,
    target: DVec3,
    pole: DVec3,
    e1: DVec3,
    e2: DVec3,
    azimuth: f64,
    elevation: f64,
    dist: f64,
    dist0: f64,
    projection: Projection,
}

impl Orbit {
    /// An orbit through `camera`, which must be valid.
    pub fn new(camera: &Camera) -> Orbit {
        let target = DVec3::from(camera.target);
        let rel = DVec3::from(camera.eye) - target;
        let dist = rel.length().max(1e-300);
        let dir = rel / dist;
        let pole = DVec3::from(camera.up).normalize_or(DVec3::Z);
        let h = dir - pole * dir.dot(pole);
        let e1 = if h.length() > 1e-12 {
            h.normalize()
        } else {
            pole.any_orthonormal_vector()
        };
        let e2 = pole.cross(e1);
        let elevation = dir.dot(pole).clamp(-1.0, 1.0).asin();
        Orbit {
            initial: *camera,
            changed: false,
            target,
            pole,
            e1,
            e2,
            azimuth: 0.0,
            elevation: elevation.clamp(-MAX_ELEVATION, MAX_ELEVATION),
            dist,
            dist0: dist,
            projection: camera.projection,
        }
    }

    /// The camera now.
    pub fn camera(&self) -> Camera {
        if !self.changed {
            return self.initial;
        }
        let (sa, ca) = self.azimuth.sin_cos();
        let (se, ce) = self.elevation.sin_cos();
        let dir = ce * (ca * self.e1 + sa * self.e2) + se * self.pole;
        Camera {
            eye: (self.target + dir * self.dist).to_array(),
            target: self.target.to_array(),
            up: self.pole.to_array(),
            projection: self.projection,
        }
    }

    /// Turn by a pointer motion of `(dx, dy)` pixels in a `w x h` window: a
    /// drag across the whole width turns half a revolution, one down the
    /// whole height raises the eye by 180 degrees (clamped short of the
    /// poles).
    pub fn rotate(&mut self, dx: f64, dy: f64, w: u32, h: u32) {
        if dx == 0.0 && dy == 0.0 {
            return;
        }
        self.changed = true;
        self.azimuth -= dx / w.max(1) as f64 * PI;
        self.azimuth = self.azimuth.rem_euclid(2.0 * PI);
        self.elevation =
            (self.elevation + dy / h.max(1) as f64 * PI).clamp(-MAX_ELEVATION, MAX_ELEVATION);
    }

    /// Zoom by `steps` wheel notches (positive: closer), 10% per notch,
    /// between 1/1000 and 1000 times the initial distance or height.
    pub fn zoom(&mut self, steps: f64) {
        if steps == 0.0 || !steps.is_finite() {
            return;
        }
        self.changed = true;
        let f = 0.9f64.powf(steps);
        match &mut self.projection {
            Projection::Perspective { .. } => {
                self.dist = (self.dist * f).clamp(self.dist0 * 1e-3, self.dist0 * 1e3);
            }
            Projection::Orthographic { height } => {
                let h0 = match self.initial.projection {
                    Projection::Orthographic { height } => height,
                    Projection::Perspective { .. } => *height,
                };
                *height = (*height * f).clamp(h0 * 1e-3, h0 * 1e3);
            }
        }
    }

    /// Back to the initial camera.
    pub fn reset(&mut self) {
        *self = Orbit::new(&self.initial);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera::auto([-1.0, -2.0, -0.5], [3.0, 1.0, 2.5])
    }

    #[test]
    fn untouched_orbit_is_the_initial_camera() {
        let o = Orbit::new(&cam());
        assert_eq!(o.camera(), cam());
    }

    #[test]
    fn rotation_keeps_centre_distance_and_validity() {
        let c = cam();
        let mut o = Orbit::new(&c);
        let d0 = (DVec3::from(c.eye) - DVec3::from(c.target)).length();
        // A zero-length motion followed by a full-width drag each way: back
        // where it started (to rounding).
        o.rotate(37.0, 0.0, 100, 80);
        o.rotate(-37.0, 0.0, 100, 80);
        let b = o.camera();
        for k in 0..3 {
            assert!((b.eye[k] - c.eye[k]).abs() < 1e-9 * d0, "{b:?} vs {c:?}");
        }
        // Half a revolution: the eye is mirrored through the pole axis.
        o.rotate(100.0, 0.0, 100, 80);
        let m = o.camera();
        m.validate().unwrap();
        assert_eq!(m.target, c.target);
        let (e0, e1) = (
            DVec3::from(c.eye) - DVec3::from(c.target),
            DVec3::from(m.eye) - DVec3::from(m.target),
        );
        assert!((e1.length() - d0).abs() < 1e-9 * d0);
        assert!((e0.z - e1.z).abs() < 1e-9 * d0);
        assert!((e0.x + e1.x).abs() < 1e-9 * d0 && (e0.y + e1.y).abs() < 1e-9 * d0);
        // Far past the pole: clamped, still a valid camera.
        o.rotate(0.0, 10_000.0, 100, 80);
        o.camera().validate().unwrap();
        let top = DVec3::from(o.camera().eye) - DVec3::from(c.target);
        let el = (top.z / top.length()).asin();
        assert!((el - MAX_ELEVATION).abs() < 1e-9, "{}", el.to_degrees());
    }

    #[test]
    fn zoom_scales_the_distance_and_reset_restores() {
        let c = cam();
        let mut o = Orbit::new(&c);
        let d0 = (DVec3::from(c.eye) - DVec3::from(c.target)).length();
        o.zoom(2.0);
        let z = o.camera();
        let d = (DVec3::from(z.eye) - DVec3::from(z.target)).length();
        assert!((d / d0 - 0.81).abs() < 1e-12, "{}", d / d0);
        o.zoom(1e6);
        let z = o.camera();
        let d = (DVec3::from(z.eye) - DVec3::from(z.target)).length();
        assert!((d / d0 - 1e-3).abs() < 1e-12);
        o.reset();
        assert_eq!(o.camera(), c);
        let mut ortho = c;
        ortho.projection = Projection::Orthographic { height: 2.0 };
        let mut o = Orbit::new(&ortho);
        o.zoom(-1.0);
        match o.camera().projection {
            Projection::Orthographic { height } => {
                assert!((height - 2.0 / 0.9).abs() < 1e-12, "{height}")
            }
            p => panic!("{p:?}"),
        }
    }
}
