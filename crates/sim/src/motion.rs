//! Rigid head motion over time: where the head's rest frame sits in the world at time `t`.
//!
//! A [`Pose`] maps head-rest coordinates (the coordinates the groom and the head SDF are
//! stored in) to world coordinates: `world = rotation · rest + translation`. The presets
//! [`HeadMotion::nod`] and [`HeadMotion::shake`] rotate about a pivot (the caller passes the
//! top of the neck) with a smooth ramp-in, so the hair is not kicked by an instantaneous
//! angular velocity at `t = 0`. [`HeadMotion::Keyframes`] interpolates given poses (slerp
//! for rotation, linear for translation) and holds the first and last pose outside them.

use crate::SimError;
use glam::{Quat, Vec3};

/// A rigid transform from head-rest coordinates to the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub rotation: Quat,
    pub translation: Vec3,
}

impl Default for Pose {
    fn default() -> Self {
        Pose::IDENTITY
    }
}

impl Pose {
    /// The head at rest.
    pub const IDENTITY: Pose = Pose { rotation: Quat::IDENTITY, translation: Vec3::ZERO };

    /// A rotation by `rotation` about the world point `pivot`.
    pub fn about(pivot: Vec3, rotation: Quat) -> Pose {
        Pose { rotation, translation: pivot - rotation * pivot }
    }

    /// Head-rest point → world.
    #[inline]
    pub fn apply(&self, p: Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }

    /// World point → head rest frame.
    #[inline]
    pub fn inverse_apply(&self, p: Vec3) -> Vec3 {
        self.rotation.conjugate() * (p - self.translation)
    }

    /// Column-major 4×4 matrix of the transform (column-vector convention).
    pub fn to_mat4(&self) -> glam::Mat4 {
        glam::Mat4::from_rotation_translation(self.rotation, self.translation)
    }
}

/// One pose at one time, for [`HeadMotion::Keyframes`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Keyframe {
    /// Seconds.
    pub time: f32,
    pub pose: Pose,
}

/// How the head moves.
#[derive(Clone, Debug, PartialEq)]
pub enum HeadMotion {
    /// The head stays at its rest pose.
    Still,
    /// `amplitude_deg · sin(2π t / period_s)` about a world axis through `pivot`, ramped in
    /// over the first `ramp_s` seconds with a smoothstep.
    Oscillate { pivot: Vec3, axis: Vec3, amplitude_deg: f32, period_s: f32, ramp_s: f32 },
    /// Poses at increasing times (at least one).
    Keyframes(Vec<Keyframe>),
}

/// Period of the nod and shake presets (seconds).
pub const PRESET_PERIOD_S: f32 = 1.0;
/// Ramp-in of the presets (seconds).
pub const PRESET_RAMP_S: f32 = 0.25;

impl HeadMotion {
    /// Nodding "yes": pitch about the x axis through `pivot`, ±20°, 1 s period.
    pub fn nod(pivot: Vec3) -> HeadMotion {
        HeadMotion::Oscillate {
            pivot,
            axis: Vec3::X,
            amplitude_deg: 20.0,
            period_s: PRESET_PERIOD_S,
            ramp_s: PRESET_RAMP_S,
        }
    }

    /// Shaking "no": yaw about the y axis through `pivot`, ±35°, 1 s period.
    pub fn shake(pivot: Vec3) -> HeadMotion {
        HeadMotion::Oscillate {
            pivot,
            axis: Vec3::Y,
            amplitude_deg: 35.0,
            period_s: PRESET_PERIOD_S,
            ramp_s: PRESET_RAMP_S,
        }
    }

    /// Keyframed motion; times must be finite and strictly increasing, rotations finite
    /// and non-zero (they are normalised).
    pub fn keyframes(mut frames: Vec<Keyframe>) -> Result<HeadMotion, SimError> {
        if frames.is_empty() {
            return Err(SimError::Motion("no keyframes".into()));
        }
        for (i, k) in frames.iter_mut().enumerate() {
            let q = k.pose.rotation;
            if !k.time.is_finite() || !q.is_finite() || !k.pose.translation.is_finite() {
                return Err(SimError::Motion(format!("keyframe {i}: non-finite time, rotation or translation")));
            }
            if q.length() < 1e-6 {
                return Err(SimError::Motion(format!("keyframe {i}: zero rotation quaternion")));
            }
            k.pose.rotation = q.normalize();
        }
        if let Some(i) = frames.windows(2).position(|w| w[1].time <= w[0].time) {
            return Err(SimError::Motion(format!(
                "keyframe {}: time {} is not after the previous one ({})",
                i + 1,
                frames[i + 1].time,
                frames[i].time
            )));
        }
        Ok(HeadMotion::Keyframes(frames))
    }

    /// Checks the parameters of an [`Oscillate`](HeadMotion::Oscillate) motion.
    pub fn validate(&self) -> Result<(), SimError> {
        if let HeadMotion::Oscillate { pivot, axis, amplitude_deg, period_s, ramp_s } = self {
            if !pivot.is_finite() || !axis.is_finite() || axis.length() < 1e-6 {
                return Err(SimError::Motion("oscillation pivot/axis must be finite with a non-zero axis".into()));
            }
            let ok = amplitude_deg.is_finite() && *period_s > 0.0 && period_s.is_finite() && *ramp_s >= 0.0;
            if !ok {
                return Err(SimError::Motion("oscillation needs a finite amplitude, period > 0, ramp ≥ 0".into()));
            }
        }
        Ok(())
    }

    /// Pose at time `t` (seconds).
    pub fn pose(&self, t: f32) -> Pose {
        match self {
            HeadMotion::Still => Pose::IDENTITY,
            HeadMotion::Oscillate { pivot, axis, amplitude_deg, period_s, ramp_s } => {
                let ramp = if *ramp_s > 0.0 {
                    let x = (t / ramp_s).clamp(0.0, 1.0);
                    x * x * (3.0 - 2.0 * x)
                } else {
                    1.0
                };
                let angle = amplitude_deg.to_radians() * ramp * (std::f32::consts::TAU * t / period_s).sin();
                Pose::about(*pivot, Quat::from_axis_angle(axis.normalize(), angle))
            }
            HeadMotion::Keyframes(k) => {
                let first = k[0];
                let last = k[k.len() - 1];
                if t <= first.time {
                    return first.pose;
                }
                if t >= last.time {
                    return last.pose;
                }
                let i = k.partition_point(|f| f.time <= t) - 1;
                let (a, b) = (k[i], k[i + 1]);
                let s = (t - a.time) / (b.time - a.time);
                Pose {
                    rotation: a.pose.rotation.slerp(b.pose.rotation, s).normalize(),
                    translation: a.pose.translation.lerp(b.pose.translation, s),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_inverse_round_trips() {
        let p = Pose::about(Vec3::new(0.0, 1.5, 0.0), Quat::from_rotation_y(0.4) * Quat::from_rotation_x(-0.2));
        let x = Vec3::new(0.05, 1.7, 0.08);
        assert!(p.inverse_apply(p.apply(x)).distance(x) < 1e-6);
        // The pivot is fixed.
        assert!(p.apply(Vec3::new(0.0, 1.5, 0.0)).distance(Vec3::new(0.0, 1.5, 0.0)) < 1e-6);
    }

    #[test]
    fn presets_start_at_rest_and_reach_their_amplitude() {
        let m = HeadMotion::shake(Vec3::new(0.0, 1.5, 0.0));
        assert_eq!(m.pose(0.0).rotation, Quat::IDENTITY);
        // After the ramp, at a quarter period, the yaw is the full amplitude.
        let q = m.pose(1.25).rotation;
        assert!((q.angle_between(Quat::IDENTITY).to_degrees() - 35.0).abs() < 0.1);
        // Smooth start: the angle after one 96 Hz substep is tiny.
        assert!(m.pose(1.0 / 96.0).rotation.angle_between(Quat::IDENTITY).to_degrees() < 0.1);
    }

    #[test]
    fn keyframes_interpolate_and_reject_bad_times() {
        let a = Keyframe { time: 0.0, pose: Pose::IDENTITY };
        let b = Keyframe { time: 1.0, pose: Pose { rotation: Quat::from_rotation_y(1.0), translation: Vec3::X } };
        let m = HeadMotion::keyframes(vec![a, b]).unwrap();
        let mid = m.pose(0.5);
        assert!((mid.rotation.angle_between(Quat::IDENTITY) - 0.5).abs() < 1e-5);
        assert!(mid.translation.distance(Vec3::X * 0.5) < 1e-6);
        assert_eq!(m.pose(5.0), b.pose);
        assert!(HeadMotion::keyframes(vec![b, a]).is_err());
        assert!(HeadMotion::keyframes(vec![]).is_err());
        let zero = Keyframe { time: 2.0, pose: Pose { rotation: Quat::from_xyzw(0.0, 0.0, 0.0, 0.0), ..b.pose } };
        assert!(HeadMotion::keyframes(vec![a, zero]).is_err());
    }
}
