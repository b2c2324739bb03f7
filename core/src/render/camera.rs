//! The image model's camera: JSON, basis, and per-pixel rays.
//!
//! A frame works in *camera coordinates*: `X = (p - eye) . r`,
//! `Y = (p - eye) . u`, `Z = (p - eye) . f`. In them a pixel's ray is
//! described by its image-plane point `(x, y)` from the spec:
//! perspective rays leave the origin along `(x, y, 1)`, orthographic rays
//! leave `(x, y, 0)` along `(0, 0, 1)`. Both are lines through the homogeneous
//! point `(x, y, 1)` once a vertex is written as `(X, Y, W)` with `W = Z`
//! (perspective) or `W = 1` (orthographic); see [`super::plucker`].
//!
//! The JSON is read through a plain mirror of it ([`CameraJson`]) that
//! refuses unknown fields (`fovy` is a typo, not an extension) and checks
//! the length of each coordinate list, so every mistake is named; the
//! camera itself serializes as it always did.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The projection of a [`Camera`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "projection", rename_all = "lowercase")]
pub enum Projection {
    /// Pinhole camera with a vertical field of view.
    Perspective {
        /// Vertical field of view in degrees, in (0, 180).
        fov_y_deg: f64,
    },
    /// Parallel projection with a view height in world units.
    Orthographic {
        /// Height of the view in world units, > 0.
        height: f64,
    },
}

/// A camera exactly as the image model's JSON defines it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CameraJson")]
pub struct Camera {
    /// Eye position.
    pub eye: [f64; 3],
    /// Point looked at.
    pub target: [f64; 3],
    /// Up hint.
    pub up: [f64; 3],
    /// Projection and its parameter.
    #[serde(flatten)]
    pub projection: Projection,
}

/// The camera JSON as written: every field the image model defines and no
/// other, coordinates as lists so that a wrong length is named.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraJson {
    eye: Vec<f64>,
    target: Vec<f64>,
    up: Vec<f64>,
    projection: ProjectionKind,
    #[serde(default)]
    fov_y_deg: Option<f64>,
    #[serde(default)]
    height: Option<f64>,
}

/// The `projection` tag.
#[derive(Deserialize)]
#[serde(rename_all = "lowercase")]
enum ProjectionKind {
    Perspective,
    Orthographic,
}

/// `[x, y, z]` from a list that must hold three numbers.
fn point(name: &str, v: &[f64]) -> Result<[f64; 3], String> {
    match *v {
        [x, y, z] => Ok([x, y, z]),
        _ => Err(format!(
            "{name} must be three numbers [x, y, z], got {}",
            v.len()
        )),
    }
}

impl TryFrom<CameraJson> for Camera {
    type Error = String;

    fn try_from(j: CameraJson) -> Result<Camera, String> {
        let field = |what: &str| what.to_string();
        let projection = match (j.projection, j.fov_y_deg, j.height) {
            (ProjectionKind::Perspective, Some(fov_y_deg), None) => {
                Projection::Perspective { fov_y_deg }
            }
            (ProjectionKind::Orthographic, None, Some(height)) => {
                Projection::Orthographic { height }
            }
            (ProjectionKind::Perspective, _, Some(_)) => {
                return Err(field(
                    "height is for orthographic cameras; a perspective camera has fov_y_deg",
                ))
            }
            (ProjectionKind::Perspective, None, None) => {
                return Err(field("a perspective camera needs fov_y_deg"))
            }
            (ProjectionKind::Orthographic, Some(_), _) => {
                return Err(field(
                    "fov_y_deg is for perspective cameras; an orthographic camera has height",
                ))
            }
            (ProjectionKind::Orthographic, None, None) => {
                return Err(field("an orthographic camera needs height"))
            }
        };
        Ok(Camera {
            eye: point("eye", &j.eye)?,
            target: point("target", &j.target)?,
            up: point("up", &j.up)?,
            projection,
        })
    }
}

/// Errors from camera validation.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CameraError {
    /// Eye and target coincide, or up is parallel to the view direction.
    #[error("degenerate camera: {0}")]
    Degenerate(&'static str),
    /// A parameter out of range.
    #[error("bad camera parameter: {0}")]
    Parameter(&'static str),
    /// The JSON did not parse.
    #[error("camera JSON: {0}")]
    Json(String),
    /// The eye is so far from the mesh, for its size, that double precision
    /// cannot tell its points apart in camera coordinates.
    #[error(
        "the eye is {distance:.3e} from a mesh {diagonal:.3e} across: at that distance \
         double precision cannot resolve the mesh in camera coordinates \
         (bring the eye within {limit:.3e} of it)"
    )]
    Unresolvable {
        /// Distance from the eye to the centre of the mesh's bounding box.
        distance: f64,
        /// The mesh's bounding-box diagonal.
        diagonal: f64,
        /// The largest distance that resolves it.
        limit: f64,
    },
    /// The mesh is smaller than the renderer's arithmetic resolves.
    #[error(
        "the mesh is {0:.3e} across: below {MIN_DIAGONAL:e} the frame's arithmetic \
         cannot resolve it (scale the coordinates up)"
    )]
    TooSmall(f64),
}

/// The smallest bounding-box diagonal a frame resolves: the renderer's
/// error bounds have absolute floors, below which its rays miss a mesh of
/// `1e-17` with nothing said.
pub const MIN_DIAGONAL: f64 = 1e-12;

/// Camera coordinates must resolve the mesh to this fraction of its
/// diagonal: the image model's thickness floor.
const RESOLUTION: f64 = 1e-7;

/// A camera resolved for one image size: orthonormal basis and pixel mapping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Eye position.
    pub eye: DVec3,
    /// Right.
    pub r: DVec3,
    /// Up.
    pub u: DVec3,
    /// Forward.
    pub f: DVec3,
    /// Half-width of the image plane at unit distance (or in world units).
    pub a: f64,
    /// Half-height.
    pub b: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Perspective (`true`) or orthographic.
    pub perspective: bool,
}

impl Camera {
    /// Parse the spec's camera JSON.
    pub fn from_json(text: &str) -> Result<Camera, CameraError> {
        let c: Camera = serde_json::from_str(text).map_err(|e| CameraError::Json(e.to_string()))?;
        c.validate()?;
        Ok(c)
    }

    /// Check the camera can form a basis and its parameter is in range.
    pub fn validate(&self) -> Result<(), CameraError> {
        let all = self.eye.iter().chain(&self.target).chain(&self.up);
        if all.clone().any(|v| !v.is_finite()) {
            return Err(CameraError::Parameter("non-finite coordinate"));
        }
        let f = DVec3::from(self.target) - DVec3::from(self.eye);
        if !f.length().is_finite() || !DVec3::from(self.up).length().is_finite() {
            return Err(CameraError::Parameter("coordinates too large"));
        }
        if f.length() == 0.0 {
            return Err(CameraError::Degenerate("eye equals target"));
        }
        if DVec3::from(self.up) == DVec3::ZERO {
            return Err(CameraError::Degenerate(
                "up is [0, 0, 0]: it must be a non-zero vector",
            ));
        }
        let r = f.normalize().cross(self.up_dir());
        if r.length() < 1e-12 {
            return Err(CameraError::Degenerate(
                "up is parallel to the view direction",
            ));
        }
        match self.projection {
            Projection::Perspective { fov_y_deg } if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) => {
                Err(CameraError::Parameter("fov_y_deg must be in (0, 180)"))
            }
            Projection::Orthographic { height } if !(height > 0.0 && height.is_finite()) => {
                Err(CameraError::Parameter("height must be positive"))
            }
            _ => Ok(()),
        }
    }

    /// The up hint, scaled to unit size when it is so small or large that
    /// its cross product would underflow or overflow (a hint of ordinary
    /// size is used as it is, so the basis is what it always was).
    pub fn up_dir(&self) -> DVec3 {
        let up = DVec3::from(self.up);
        let m = up.abs().max_element();
        if (1e-100..=1e100).contains(&m) {
            up
        } else {
            (up / m).normalize()
        }
    }

    /// Check that a frame of this camera can resolve a mesh in the box
    /// `lo..hi`. Camera coordinates are differences from the eye in `f64`,
    /// rounded to about `2^-52` of the eye's and the mesh's magnitudes and
    /// of their distance; that must stay below [`RESOLUTION`] of the mesh's
    /// diagonal, or the frame is black or wrong with nothing said (an
    /// orthographic eye `1e30` away from a unit mesh).
    pub fn check_resolves(&self, lo: [f64; 3], hi: [f64; 3]) -> Result<(), CameraError> {
        let (lo, hi) = (DVec3::from(lo), DVec3::from(hi));
        let eye = DVec3::from(self.eye);
        let diagonal = (hi - lo).length();
        let distance = (eye - (lo + hi) / 2.0).length();
        if diagonal.is_nan() || diagonal < MIN_DIAGONAL {
            return Err(CameraError::TooSmall(diagonal));
        }
        // |eye| is at most |centre| + distance.
        let mesh = ((lo + hi) / 2.0).length() + lo.abs().max(hi.abs()).length();
        let rounding = (eye.length() + mesh + distance) * f64::EPSILON;
        if rounding <= RESOLUTION * diagonal {
            return Ok(());
        }
        Err(CameraError::Unresolvable {
            distance,
            diagonal,
            limit: (RESOLUTION * diagonal / f64::EPSILON - 2.0 * mesh).max(0.0) / 2.0,
        })
    }

    /// Resolve for a `width x height` image.
    pub fn view(&self, width: u32, height: u32) -> Result<View, CameraError> {
        self.validate()?;
        if width == 0 || height == 0 {
            return Err(CameraError::Parameter("image size must be positive"));
        }
        let eye = DVec3::from(self.eye);
        let f = (DVec3::from(self.target) - eye).normalize();
        let r = f.cross(self.up_dir()).normalize();
        let u = r.cross(f);
        let (b, perspective) = match self.projection {
            Projection::Perspective { fov_y_deg } => ((fov_y_deg.to_radians() / 2.0).tan(), true),
            Projection::Orthographic { height } => (height / 2.0, false),
        };
        let a = b * width as f64 / height as f64;
        Ok(View {
            eye,
            r,
            u,
            f,
            a,
            b,
            width,
            height,
            perspective,
        })
    }

    /// [`Self::auto`] for a mesh's bounding box: the `--camera auto` view.
    pub fn framing(mesh: &crate::Mesh) -> Camera {
        let (lo, hi) = mesh.bounds();
        Camera::auto(lo.as_dvec3().to_array(), hi.as_dvec3().to_array())
    }

    /// A three-quarter view framing a bounding box: perspective, 30 degrees,
    /// from above and to the side, far enough that the whole box is in view.
    pub fn auto(lo: [f64; 3], hi: [f64; 3]) -> Camera {
        let lo = DVec3::from(lo);
        let hi = DVec3::from(hi);
        let c = (lo + hi) / 2.0;
        // A floor only for a box of no size: a tiny mesh (1e-30 across) is
        // framed at its own scale, not from 1e-9 away.
        let radius = (hi - lo).length() / 2.0;
        let radius = if radius > 0.0 { radius } else { 1e-9 };
        let fov = 30.0f64;
        let dist = radius / (fov.to_radians() / 2.0).sin() * 0.92;
        let dir = DVec3::new(1.0, 0.8, 0.6).normalize();
        let eye = c + dir * dist;
        Camera {
            eye: eye.to_array(),
            target: c.to_array(),
            up: [0.0, 0.0, 1.0],
            projection: Projection::Perspective { fov_y_deg: fov },
        }
    }
}

impl View {
    /// The image-plane point `(x, y)` of pixel `(i, j)`'s centre.
    #[inline]
    pub fn pixel_xy(&self, i: u32, j: u32) -> (f64, f64) {
        let x = (2.0 * (i as f64 + 0.5) / self.width as f64 - 1.0) * self.a;
        let y = (1.0 - 2.0 * (j as f64 + 0.5) / self.height as f64) * self.b;
        (x, y)
    }

    /// Camera coordinates of a world point.
    #[inline]
    pub fn to_camera(&self, p: DVec3) -> DVec3 {
        let q = p - self.eye;
        DVec3::new(q.dot(self.r), q.dot(self.u), q.dot(self.f))
    }

    /// The world-space ray (origin, unit direction) of pixel `(i, j)`, exactly
    /// as the spec writes it.
    pub fn ray(&self, i: u32, j: u32) -> (DVec3, DVec3) {
        let (x, y) = self.pixel_xy(i, j);
        if self.perspective {
            (self.eye, (self.f + x * self.r + y * self.u).normalize())
        } else {
            (self.eye + x * self.r + y * self.u, self.f)
        }
    }

    /// Continuous pixel coordinates `(i + 0.5, j + 0.5)`-style of an image
    /// plane point (inverse of [`Self::pixel_xy`] without the half offset).
    #[inline]
    pub fn xy_to_pixel(&self, x: f64, y: f64) -> (f64, f64) {
        let pi = (x / self.a + 1.0) * self.width as f64 / 2.0;
        let pj = (1.0 - y / self.b) * self.height as f64 / 2.0;
        (pi, pj)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_both_projections() {
        let c = Camera::from_json(
            r#"{"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0],
                "projection": "perspective", "fov_y_deg": 30.0}"#,
        )
        .unwrap();
        assert_eq!(c.projection, Projection::Perspective { fov_y_deg: 30.0 });
        let o = Camera::from_json(
            r#"{"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0],
                "projection": "orthographic", "height": 2.5}"#,
        )
        .unwrap();
        assert_eq!(o.projection, Projection::Orthographic { height: 2.5 });
        assert!(Camera::from_json(r#"{"eye": [0,0,0], "target": [0,0,0], "up": [0,1,0], "projection": "orthographic", "height": 1}"#).is_err());
        assert!(Camera::from_json(r#"{"eye": [0,0,1], "target": [0,0,0], "up": [0,0,1], "projection": "orthographic", "height": 1}"#).is_err());
        assert!(Camera::from_json(r#"{"eye": [0,0,1], "target": [0,0,0], "up": [0,1,0], "projection": "perspective", "fov_y_deg": 190}"#).is_err());
        assert_eq!(
            Camera::from_json(
                r#"{"eye": [1e308,0,0], "target": [-1e308,0,0], "up": [0,0,1], "projection": "perspective", "fov_y_deg": 30}"#
            ),
            Err(CameraError::Parameter("coordinates too large"))
        );
    }

    #[test]
    fn pixel_rays_follow_the_spec() {
        let c = Camera::from_json(
            r#"{"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0],
                "projection": "orthographic", "height": 2.0}"#,
        )
        .unwrap();
        let v = c.view(4, 2).unwrap();
        // f = -z, r = f x up = +x, u = y.
        assert!((v.r - DVec3::X).length() < 1e-15);
        assert!((v.u - DVec3::Y).length() < 1e-15);
        let (o, d) = v.ray(0, 0);
        // a = 1 * 4 / 2 = 2: x = (2 * 0.5 / 4 - 1) * 2 = -1.5; y = (1 - 0.5) * 1 = 0.5.
        assert!((o - DVec3::new(-1.5, 0.5, 5.0)).length() < 1e-15);
        assert!((d - DVec3::NEG_Z).length() < 1e-15);
        let (pi, pj) = v.xy_to_pixel(-1.5, 0.5);
        assert!((pi - 0.5).abs() < 1e-12 && (pj - 0.5).abs() < 1e-12);
    }
}
