//! Camera paths: keyframed camera motion for `tetcast replay`, and
//! `tetcast path`, which writes the standard ones.
//!
//! A path file is JSON:
//!
//! ```json
//! {"size": [512, 512],
//!  "keyframes": [{"t": 0.0, "camera": {"eye": [..], "target": [..], "up": [..],
//!                                      "projection": "perspective", "fov_y_deg": 30}},
//!                {"t": 1.0, "camera": {..}}]}
//! ```
//!
//! Between keyframes the eye moves linearly, the orientation (the camera's
//! right/up/back frame) turns by slerp, and the field of view (or the
//! orthographic height) and the eye-target distance change linearly. At a
//! keyframe's time, and on a segment between two equal keyframes (a hold),
//! the keyframe's camera is returned exactly, so a held camera never counts
//! as moving.

use crate::cli::{MotionArgs, PathArgs};
use crate::load::load;
use crate::output::write_file;
use anyhow::{bail, Context};
use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tetcast_core::render::camera::{Camera, Projection};
use tetcast_core::render::{size_in_range, MAX_SIDE};

/// The most keyframes a path may have (read or generated): 100 000, an
/// hour of rotation at 130 degrees per second, keyed every 5 degrees.
pub const MAX_KEYFRAMES: usize = 100_000;

/// The most frames a replay may have: 100 000, 55 minutes at 30 Hz.
pub const MAX_FRAMES: u64 = 100_000;

/// One keyframe: the camera at time `t` seconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Keyframe {
    /// Time in seconds from the start of the path.
    pub t: f64,
    /// The camera, in the image model's camera JSON.
    pub camera: Camera,
}

/// A camera path: an image size and keyframes in increasing time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraPath {
    /// Image size `[width, height]` the path was made for.
    pub size: [u32; 2],
    /// Keyframes, strictly increasing in `t`.
    pub keyframes: Vec<Keyframe>,
}

impl CameraPath {
    /// Check sizes, times and cameras; the problem is named in the error.
    pub fn validate(&self) -> anyhow::Result<()> {
        let [w, h] = self.size;
        if !size_in_range(w, h) {
            bail!("size [{w}, {h}]: each side must be in 1..={MAX_SIDE}");
        }
        if self.keyframes.is_empty() {
            bail!("no keyframes");
        }
        if self.keyframes.len() > MAX_KEYFRAMES {
            bail!(
                "{} keyframes: at most {MAX_KEYFRAMES} are allowed",
                self.keyframes.len()
            );
        }
        let mut prev: Option<f64> = None;
        for (i, k) in self.keyframes.iter().enumerate() {
            if !k.t.is_finite() || k.t < 0.0 {
                bail!("keyframe {i}: t = {} must be a finite time >= 0", k.t);
            }
            if let Some(p) = prev {
                if k.t <= p {
                    bail!(
                        "keyframe {i}: t = {} is not after the previous t = {p}",
                        k.t
                    );
                }
            }
            prev = Some(k.t);
            k.camera
                .validate()
                .with_context(|| format!("keyframe {i} (t = {})", k.t))?;
            let same_kind = matches!(
                (k.camera.projection, self.keyframes[0].camera.projection),
                (
                    Projection::Perspective { .. },
                    Projection::Perspective { .. }
                ) | (
                    Projection::Orthographic { .. },
                    Projection::Orthographic { .. }
                )
            );
            if !same_kind {
                bail!("keyframe {i}: mixes perspective and orthographic projections");
            }
        }
        Ok(())
    }

    /// Parse and validate a path's JSON text.
    pub fn from_json(text: &str) -> anyhow::Result<CameraPath> {
        let p: CameraPath = serde_json::from_str(text)?;
        p.validate()?;
        Ok(p)
    }

    /// Read a path file; errors name the file and the problem.
    pub fn read(path: &Path) -> anyhow::Result<CameraPath> {
        let text = tetcast_core::io::read_text(path).context("reading the camera path")?;
        Self::from_json(&text).with_context(|| format!("camera path {}", path.display()))
    }

    /// The path as pretty JSON.
    pub fn to_json(&self) -> String {
        // A path of finite floats and plain structs always serializes.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Time of the first keyframe.
    pub fn start(&self) -> f64 {
        self.keyframes.first().map_or(0.0, |k| k.t)
    }

    /// Time of the last keyframe.
    pub fn end(&self) -> f64 {
        self.keyframes.last().map_or(0.0, |k| k.t)
    }

    /// The frames of a replay of the path at `hz`: one every `1 / hz`
    /// seconds, both ends included, at most [`MAX_FRAMES`].
    pub fn frames_at(&self, hz: f64) -> anyhow::Result<u64> {
        let span = self.end() - self.start();
        let n = (span * hz + 1e-9).floor() + 1.0;
        // NaN (an infinite span at any rate) is refused with the rest.
        if n.is_nan() || n > MAX_FRAMES as f64 {
            bail!(
                "the path spans {span} s, {n} frames at {hz} Hz: at most {MAX_FRAMES} frames are allowed (a shorter path or a lower --hz)"
            );
        }
        Ok(n as u64)
    }

    /// The camera at time `t` (clamped to the path's time span). A path must
    /// be valid ([`Self::validate`]) for the result to be a valid camera.
    pub fn camera_at(&self, t: f64) -> Camera {
        let ks = &self.keyframes;
        let (Some(first), Some(last)) = (ks.first(), ks.last()) else {
            // No keyframes: not a valid path; any camera will do.
            return Camera::auto([-1.0; 3], [1.0; 3]);
        };
        if t.is_nan() || t <= first.t {
            return first.camera;
        }
        if t >= last.t {
            return last.camera;
        }
        // The segment [k0, k1] with k0.t <= t < k1.t.
        let i = ks.partition_point(|k| k.t <= t).clamp(1, ks.len() - 1);
        let (k0, k1) = (&ks[i - 1], &ks[i]);
        if t == k0.t || k0.camera == k1.camera {
            return k0.camera;
        }
        let s = (t - k0.t) / (k1.t - k0.t);
        interpolate(&k0.camera, &k1.camera, s)
    }
}

/// The camera's orientation as a rotation taking (x, y, z) to (right, up,
/// back), and its eye-target distance.
fn orientation(c: &Camera) -> (DQuat, f64) {
    let eye = DVec3::from(c.eye);
    let d = DVec3::from(c.target) - eye;
    let f = d.normalize();
    // The hint scaled as the camera scales it, so a tiny or huge `up` that
    // the camera accepts does not underflow here.
    let r = f.cross(c.up_dir()).normalize();
    let u = r.cross(f);
    (DQuat::from_mat3(&DMat3::from_cols(r, u, -f)), d.length())
}

/// The camera a fraction `s` in [0, 1] of the way from `a` to `b`. Both must
/// be valid and of the same projection kind (else `b`'s projection is kept).
pub fn interpolate(a: &Camera, b: &Camera, s: f64) -> Camera {
    let (qa, da) = orientation(a);
    let (qb, db) = orientation(b);
    let q = qa.slerp(qb, s).normalize();
    let f = -(q * DVec3::Z);
    let u = q * DVec3::Y;
    let eye = DVec3::from(a.eye).lerp(DVec3::from(b.eye), s);
    let dist = da + (db - da) * s;
    let lerp = |x: f64, y: f64| x + (y - x) * s;
    let projection = match (a.projection, b.projection) {
        (Projection::Perspective { fov_y_deg: x }, Projection::Perspective { fov_y_deg: y }) => {
            Projection::Perspective {
                fov_y_deg: lerp(x, y),
            }
        }
        (Projection::Orthographic { height: x }, Projection::Orthographic { height: y }) => {
            Projection::Orthographic { height: lerp(x, y) }
        }
        (_, p) => p,
    };
    Camera {
        eye: eye.to_array(),
        target: (eye + f * dist).to_array(),
        up: u.to_array(),
        projection,
    }
}

/// The standard paths `tetcast path` and `tetcast replay --path` generate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathKind {
    /// Rotation about the mesh centre.
    Orbit,
    /// From far (1.5x the framing distance) to near (0.6x) and back, at the
    /// framing azimuth and the given elevation.
    Zoom,
    /// Alternately rotate and hold still, one second each.
    StopAndGo,
}

impl PathKind {
    /// Parse `orbit`, `zoom` or `stop-and-go`.
    pub fn parse(s: &str) -> Option<PathKind> {
        match s {
            "orbit" => Some(PathKind::Orbit),
            "zoom" => Some(PathKind::Zoom),
            "stop-and-go" | "stopandgo" | "stop_and_go" => Some(PathKind::StopAndGo),
            _ => None,
        }
    }

    /// The default length in seconds: 4 (orbit, zoom) or 3 (stop-and-go:
    /// rotate, hold, rotate).
    pub fn default_seconds(self) -> f64 {
        match self {
            PathKind::StopAndGo => 3.0,
            _ => 4.0,
        }
    }
}

/// Parameters of a generated path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GenParams {
    /// Rotation speed, degrees per second (orbit, stop-and-go).
    pub deg_per_s: f64,
    /// Elevation of the eye above the centre's horizontal plane, degrees.
    pub elevation_deg: f64,
    /// Length of the path in seconds.
    pub seconds: f64,
    /// Image size.
    pub size: [u32; 2],
}

impl GenParams {
    /// The parameters the user's `motion` options give a path of `kind`
    /// for images of `size`.
    pub fn of(motion: &MotionArgs, kind: PathKind, size: [u32; 2]) -> GenParams {
        GenParams {
            deg_per_s: motion.deg_per_s,
            elevation_deg: motion.elevation,
            seconds: motion.seconds.unwrap_or(kind.default_seconds()),
            size,
        }
    }

    fn validate(&self) -> anyhow::Result<()> {
        if !self.deg_per_s.is_finite() || self.deg_per_s.abs() > 36_000.0 {
            bail!(
                "--deg-per-s {}: must be a finite number of at most 36000 in size",
                self.deg_per_s
            );
        }
        if self.elevation_deg.is_nan() || self.elevation_deg.abs() >= 89.0 {
            bail!(
                "--elevation {}: must be strictly between -89 and 89 degrees",
                self.elevation_deg
            );
        }
        if !(self.seconds > 0.0 && self.seconds <= 3600.0) {
            bail!("--seconds {}: must be in (0, 3600]", self.seconds);
        }
        // Keyframes every 5 degrees of rotation and at least every 1/4 s
        // (see `generate`), plus one per second for stop-and-go's holds.
        let keys = self.seconds * (self.deg_per_s.abs() / 5.0).max(4.0) + self.seconds + 2.0;
        if keys > MAX_KEYFRAMES as f64 {
            bail!(
                "--seconds {} at --deg-per-s {}: about {keys:.0} keyframes, but at most {MAX_KEYFRAMES} are allowed (one every 5 degrees)",
                self.seconds,
                self.deg_per_s
            );
        }
        Ok(())
    }
}

/// Generate a `kind` path around the view `base` (whose target is the
/// centre and whose eye distance is the orbit radius; `Camera::framing` of
/// the mesh). The up direction is +z, as in `Camera::auto`.
pub fn generate(kind: PathKind, base: &Camera, p: &GenParams) -> anyhow::Result<CameraPath> {
    p.validate()?;
    base.validate().context("base camera")?;
    let c = DVec3::from(base.target);
    let rel = DVec3::from(base.eye) - c;
    let dist = rel.length();
    let azimuth0 = rel.y.atan2(rel.x);
    let at = |az_deg: f64, dist: f64, t: f64| {
        let (az, el) = (az_deg.to_radians(), p.elevation_deg.to_radians());
        let dir = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        Keyframe {
            t,
            camera: Camera {
                eye: (c + dir * dist).to_array(),
                target: c.to_array(),
                up: [0.0, 0.0, 1.0],
                projection: base.projection,
            },
        }
    };
    let az0 = azimuth0.to_degrees();
    // Keyframes every 5 degrees of rotation (and at least every 1/4 s), so
    // the eye's straight segments stay within 0.1 % of the circle.
    let orbit_keys = |t0: f64, t1: f64, az_start: f64, keys: &mut Vec<Keyframe>| {
        let span = t1 - t0;
        let n = ((span * p.deg_per_s.abs() / 5.0).ceil() as usize)
            .max((span * 4.0).ceil() as usize)
            .max(1);
        for j in 0..=n {
            let t = t0 + span * j as f64 / n as f64;
            if keys.last().is_some_and(|k: &Keyframe| k.t >= t) {
                continue;
            }
            keys.push(at(az_start + p.deg_per_s * (t - t0), dist, t));
        }
    };
    let mut keys = Vec::new();
    match kind {
        PathKind::Orbit => orbit_keys(0.0, p.seconds, az0, &mut keys),
        PathKind::Zoom => {
            let (far, near) = (dist * 1.5, dist * 0.6);
            let n = 16;
            for j in 0..=n {
                let t = p.seconds * j as f64 / n as f64;
                // Far to near in the first half, back in the second.
                let x = 1.0 - (2.0 * j as f64 / n as f64 - 1.0).abs();
                keys.push(at(az0, far + (near - far) * x, t));
            }
        }
        PathKind::StopAndGo => {
            let mut t = 0.0;
            let mut az = az0;
            let mut rotate = true;
            while t < p.seconds {
                let t1 = (t + 1.0).min(p.seconds);
                if rotate {
                    orbit_keys(t, t1, az, &mut keys);
                    az += p.deg_per_s * (t1 - t);
                } else {
                    if !keys.last().is_some_and(|k| k.t >= t) {
                        keys.push(at(az, dist, t));
                    }
                    keys.push(at(az, dist, t1));
                }
                t = t1;
                rotate = !rotate;
            }
        }
    }
    let path = CameraPath {
        size: p.size,
        keyframes: keys,
    };
    path.validate().context("generated path")?;
    Ok(path)
}

/// Parse a path kind, naming the flag on error.
pub fn kind_arg(s: &str) -> anyhow::Result<PathKind> {
    PathKind::parse(s).with_context(|| format!("path kind {s:?}: use orbit, zoom or stop-and-go"))
}

/// Run `tetcast path`.
pub fn run(a: &PathArgs) -> anyhow::Result<()> {
    let kind = kind_arg(&a.kind)?;
    let (w, h) = crate::args::parse_size(&a.size)?;
    let loaded = load(&a.mesh)?;
    let params = GenParams::of(&a.motion, kind, [w, h]);
    let path = generate(kind, &Camera::framing(&loaded.mesh), &params)?;
    write_file(&a.out, path.to_json().as_bytes())?;
    println!(
        "wrote {} ({} keyframes, {:.2} s)",
        a.out.display(),
        path.keyframes.len(),
        path.end() - path.start()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Camera {
        Camera::auto([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])
    }

    fn params(seconds: f64) -> GenParams {
        GenParams {
            deg_per_s: 45.0,
            elevation_deg: 25.0,
            seconds,
            size: [64, 48],
        }
    }

    #[test]
    fn interpolation_hits_keyframes_exactly() {
        for kind in [PathKind::Orbit, PathKind::Zoom, PathKind::StopAndGo] {
            let p = generate(kind, &base(), &params(kind.default_seconds())).unwrap();
            assert!(p.keyframes.len() >= 2);
            for k in &p.keyframes {
                assert_eq!(p.camera_at(k.t), k.camera, "{kind:?} at t = {}", k.t);
            }
            assert_eq!(p.camera_at(-1.0), p.keyframes[0].camera);
            assert_eq!(p.camera_at(1e9), p.keyframes.last().unwrap().camera);
        }
    }

    #[test]
    fn a_tiny_or_huge_up_interpolates_to_a_finite_camera() {
        // The camera accepts an `up` of any finite non-zero size; a path
        // between such keyframes must stay finite (1e-300 once gave NaN).
        for scale in [1e-300, 1e-200, 1e150] {
            let a = base();
            let mut b = base();
            b.eye = [5.0, 0.0, 0.0];
            b.up = [0.0, scale, 0.0];
            b.validate().unwrap();
            for s in [0.0, 0.5, 1.0] {
                let v = interpolate(&a, &b, s).view(32, 16).unwrap();
                assert!(
                    [v.eye, v.r, v.u, v.f].iter().all(|d| d.is_finite()),
                    "up scale {scale}, s = {s}: {v:?}"
                );
                assert!((v.r.length() - 1.0).abs() < 1e-12 && (v.u.length() - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn slerp_midpoint_is_orthonormal_and_between() {
        let p = generate(PathKind::Orbit, &base(), &params(4.0)).unwrap();
        let (k0, k1) = (&p.keyframes[0], &p.keyframes[1]);
        let mid = p.camera_at((k0.t + k1.t) / 2.0);
        mid.validate().unwrap();
        let v = mid.view(64, 48).unwrap();
        for (x, y) in [(v.r, v.u), (v.u, v.f), (v.f, v.r)] {
            assert!(x.dot(y).abs() < 1e-12);
        }
        for x in [v.r, v.u, v.f] {
            assert!((x.length() - 1.0).abs() < 1e-12);
        }
        // The up vector is the frame's own: unit and orthogonal to f.
        let up = DVec3::from(mid.up);
        assert!((up.length() - 1.0).abs() < 1e-12 && up.dot(v.f).abs() < 1e-12);
        // An orbit keeps looking at the centre (to within the chord's
        // error: the eye moves on straight segments of 5 degrees).
        let to_c = (DVec3::ZERO - v.eye).normalize();
        assert!((to_c - v.f).length() < 1e-3, "{to_c:?} vs {:?}", v.f);
        // Distances stay within 0.1 % of the orbit radius.
        let r0 = DVec3::from(k0.camera.eye).length();
        assert!((v.eye.length() / r0 - 1.0).abs() < 1e-3);
    }

    #[test]
    fn stop_and_go_holds_exactly() {
        let p = generate(PathKind::StopAndGo, &base(), &params(3.0)).unwrap();
        let a = p.camera_at(1.0);
        for t in [1.1, 1.37, 1.5, 1.99, 2.0] {
            assert_eq!(p.camera_at(t), a, "t = {t}");
        }
        assert_ne!(p.camera_at(0.5), a);
        assert_ne!(p.camera_at(2.5), a);
        // Rotated 45 degrees in the first second.
        let e0 = DVec3::from(p.camera_at(0.0).eye);
        let e1 = DVec3::from(a.eye);
        let ang = e0.truncate().angle_to(e1.truncate()).to_degrees();
        assert!((ang - 45.0).abs() < 1e-6, "{ang}");
    }

    #[test]
    fn json_round_trip() {
        let p = generate(PathKind::Zoom, &base(), &params(2.0)).unwrap();
        let q = CameraPath::from_json(&p.to_json()).unwrap();
        assert_eq!(p, q);
        let text = r#"{"size": [32, 16], "keyframes": [
            {"t": 0, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0],
                                "projection": "orthographic", "height": 2}}]}"#;
        let one = CameraPath::from_json(text).unwrap();
        assert_eq!(one.camera_at(0.7), one.keyframes[0].camera);
    }

    #[test]
    fn malformed_paths_give_clear_errors() {
        let dir = std::env::temp_dir().join(format!("tetcast-path-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cam = r#"{"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "projection": "perspective", "fov_y_deg": 30}"#;
        let cases = [
            ("syntax.json", "{\"size\": [4, 4], \"keyframes\": [".to_string(), "EOF"),
            ("empty.json", r#"{"size": [4, 4], "keyframes": []}"#.to_string(), "no keyframes"),
            (
                "order.json",
                format!(r#"{{"size": [4, 4], "keyframes": [{{"t": 1, "camera": {cam}}}, {{"t": 0.5, "camera": {cam}}}]}}"#),
                "not after",
            ),
            (
                "size.json",
                format!(r#"{{"size": [0, 4], "keyframes": [{{"t": 0, "camera": {cam}}}]}}"#),
                "size",
            ),
            (
                "camera.json",
                r#"{"size": [4, 4], "keyframes": [{"t": 0, "camera": {"eye": [0,0,0], "target": [0,0,0], "up": [0,1,0], "projection": "perspective", "fov_y_deg": 30}}]}"#.to_string(),
                "eye equals target",
            ),
        ];
        for (name, text, want) in cases {
            let f = dir.join(name);
            std::fs::write(&f, text).unwrap();
            let msg = format!("{:#}", CameraPath::read(&f).unwrap_err());
            assert!(msg.contains(name), "{msg}");
            assert!(msg.contains(want), "{msg}");
        }
        let missing = format!(
            "{:#}",
            CameraPath::read(&dir.join("nope.json")).unwrap_err()
        );
        assert!(missing.contains("nope.json"), "{missing}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn frame_counts_are_bounded() {
        let p = generate(PathKind::Orbit, &base(), &params(4.0)).unwrap();
        assert_eq!(p.frames_at(30.0).unwrap(), 121);
        let mut one = p.clone();
        one.keyframes.truncate(1);
        assert_eq!(one.frames_at(30.0).unwrap(), 1);
        for span in [1e5, 1e15, 1e300] {
            let mut long = p.clone();
            long.keyframes.last_mut().unwrap().t = span;
            long.validate().unwrap();
            let e = format!("{:#}", long.frames_at(30.0).unwrap_err());
            assert!(e.contains(&MAX_FRAMES.to_string()), "{e}");
        }
    }

    #[test]
    fn mutated_paths_are_errors_or_valid() {
        use proptest::test_runner::{TestCaseError, TestRunner};
        use tetcast_tests::mutate::{apply, config, damage, edits};
        let base: serde_json::Value = serde_json::from_str(
            r#"{"size": [32, 16], "keyframes": [
            {"t": 0, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0],
                                "projection": "perspective", "fov_y_deg": 30}},
            {"t": 2, "camera": {"eye": [5, 0, 0], "target": [0, 0, 0], "up": [0, 1, 0],
                                "projection": "perspective", "fov_y_deg": 40}}]}"#,
        )
        .unwrap();
        let mut runner = TestRunner::new(config());
        let result = runner.run(&(edits(), damage()), |(edits, damage)| {
            let text = apply(&base, &edits, damage);
            let Ok(p) = CameraPath::from_json(&text) else {
                return Ok(());
            };
            let end = p.keyframes.last().map_or(0.0, |k| k.t);
            for t in [0.0, end / 3.0, end] {
                let c = p.camera_at(t);
                let v = c
                    .view(p.size[0], p.size[1])
                    .map_err(|e| TestCaseError::fail(format!("{text}: t = {t}: {e}")))?;
                let finite = [v.eye, v.r, v.u, v.f].iter().all(|d| d.is_finite());
                if !(finite && v.a.is_finite() && v.b.is_finite()) {
                    return Err(TestCaseError::fail(format!("{text}: t = {t}: {v:?}")));
                }
            }
            Ok(())
        });
        if let Err(e) = result {
            panic!("{e}");
        }
    }

    #[test]
    fn keyframe_counts_are_bounded() {
        // The generator's own estimate is an upper bound on what it makes.
        for (kind, deg, s) in [
            (PathKind::Orbit, 45.0, 4.0),
            (PathKind::StopAndGo, 700.0, 7.5),
            (PathKind::Orbit, 130.0, 3600.0),
        ] {
            let mut p = params(s);
            p.deg_per_s = deg;
            let path = generate(kind, &base(), &p).unwrap();
            let estimate = s * (deg / 5.0_f64).max(4.0) + s + 2.0;
            assert!(path.keyframes.len() as f64 <= estimate, "{kind:?}");
        }
        let mut p = params(3600.0);
        p.deg_per_s = 36_000.0;
        let e = format!("{:#}", generate(PathKind::Orbit, &base(), &p).unwrap_err());
        assert!(e.contains(&MAX_KEYFRAMES.to_string()), "{e}");
        let k = generate(PathKind::Orbit, &base(), &params(4.0))
            .unwrap()
            .keyframes[0];
        let many = CameraPath {
            size: [4, 4],
            keyframes: (0..=MAX_KEYFRAMES)
                .map(|i| Keyframe { t: i as f64, ..k })
                .collect(),
        };
        let e = format!("{:#}", many.validate().unwrap_err());
        assert!(e.contains(&MAX_KEYFRAMES.to_string()), "{e}");
    }

    #[test]
    fn bad_generator_parameters_are_refused() {
        let mut p = params(4.0);
        p.elevation_deg = 90.0;
        assert!(generate(PathKind::Orbit, &base(), &p).is_err());
        let p = params(0.0);
        assert!(generate(PathKind::Orbit, &base(), &p).is_err());
        assert!(PathKind::parse("spiral").is_none());
        assert_eq!(PathKind::parse("stop-and-go"), Some(PathKind::StopAndGo));
    }
}
