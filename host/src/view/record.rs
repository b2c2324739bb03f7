//! `view --record`: the session as a camera path for `tetcast replay
//! --path`.

use crate::path::{CameraPath, Keyframe};
use tetcast_core::render::camera::Camera;

/// Builds the camera path of a session: a keyframe on every frame whose
/// camera changed, and one at the last frame of each still period (a hold
/// is two equal keyframes).
pub(super) struct Recorder {
    keys: Vec<Keyframe>,
    last: Option<(f64, Camera)>,
}

impl Recorder {
    pub(super) fn new() -> Recorder {
        Recorder {
            keys: Vec::with_capacity(4096),
            last: None,
        }
    }

    /// The frame shown at time `t` (increasing) had camera `cam`.
    pub(super) fn frame(&mut self, t: f64, cam: Camera) {
        if let Some((lt, lc)) = self.last {
            if lc == cam {
                self.last = Some((lt.max(t), cam));
                return;
            }
        }
        self.close_hold();
        match self.keys.last_mut() {
            // Two frames at one time stamp: the later camera wins.
            Some(k) if k.t >= t => k.camera = cam,
            _ => self.keys.push(Keyframe { t, camera: cam }),
        }
        self.last = Some((t, cam));
    }

    /// End the still period up to the last frame with a keyframe there.
    fn close_hold(&mut self) {
        if let Some((lt, lc)) = self.last {
            if self.keys.last().is_some_and(|k| k.t < lt) {
                self.keys.push(Keyframe { t: lt, camera: lc });
            }
        }
    }

    /// The path, for a `w x h` view.
    pub(super) fn finish(mut self, w: u32, h: u32) -> CameraPath {
        self.close_hold();
        CameraPath {
            size: [w, h],
            keyframes: self.keys,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(x: f64) -> Camera {
        let mut c = Camera::auto([-1.0; 3], [1.0; 3]);
        c.eye[0] += x;
        c
    }

    #[test]
    fn recorder_keeps_holds_and_moves() {
        let mut r = Recorder::new();
        // Still 0..=2, moving 3..=4, still 5..=7.
        let cams = [0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0];
        for (i, &x) in cams.iter().enumerate() {
            r.frame(i as f64 * 0.1, cam(x));
        }
        let p = r.finish(32, 24);
        p.validate().unwrap();
        let ts: Vec<f64> = p.keyframes.iter().map(|k| k.t).collect();
        let want = [0.0, 0.2, 0.3, 0.4, 0.7];
        assert_eq!(ts.len(), want.len(), "{ts:?}");
        for (a, b) in ts.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{ts:?}");
        }
        // Every frame's camera is the path's camera at its time.
        for (i, &x) in cams.iter().enumerate() {
            assert_eq!(p.camera_at(i as f64 * 0.1), cam(x), "frame {i}");
        }
        // A still session is one keyframe held to its end.
        let mut r = Recorder::new();
        r.frame(0.0, cam(0.0));
        r.frame(0.5, cam(0.0));
        let p = r.finish(8, 8);
        assert_eq!(p.keyframes.len(), 2);
        assert_eq!(p.camera_at(0.25), cam(0.0));
    }
}
