//! Cameras: look-at perspective cameras, the HumanNorm head-camera sampler, view words, and
//! `camera.json` export.
//!
//! Conventions (OpenGL-like, the same as nvdiffrast's):
//! - camera space: the camera looks down −z, +y is up in the image, +x is right;
//! - clip space: `clip = proj · view · [p, 1]`, NDC = clip.xyz / clip.w with x, y, z in [−1, 1]
//!   (z = −1 on the near plane, +1 on the far plane), +y up;
//! - pixels: row 0 is the top of the image, pixel (c, r) has its centre at
//!   NDC x = (c + 0.5)/W·2 − 1, y = 1 − (r + 0.5)/H·2.
//!
//! `camera.json` additionally gives the OpenCV form (x right, y down, z forward; intrinsics
//! in pixels) because most research code expects that.

use glam::{Mat3, Mat4, Vec3, Vec4};
use rand::Rng;
use serde::Serialize;
use strandhead_geom::TriMesh;

/// A look-at perspective camera. Angles are in radians except where a name says `_deg`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view, radians.
    pub fovy: f32,
    /// Width / height.
    pub aspect: f32,
    pub near: f32,
    pub far: f32,
}

impl Camera {
    /// A camera at `eye` looking at `target` with +y up, square aspect.
    pub fn look_at(eye: Vec3, target: Vec3, fovy_deg: f32, near: f32, far: f32) -> Self {
        let dir = (target - eye).normalize_or_zero();
        // Looking straight up or down: +y cannot be the up vector; the image top then
        // points to −z (the back of the head), so the face is at the bottom of a top view.
        let up = if dir.cross(Vec3::Y).length() < 1e-4 { Vec3::NEG_Z } else { Vec3::Y };
        Self { eye, target, up, fovy: fovy_deg.to_radians(), aspect: 1.0, near, far }
    }

    /// World-to-camera (view) matrix.
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.eye, self.target, self.up)
    }

    /// Camera-to-clip (projection) matrix, OpenGL depth range.
    pub fn proj(&self) -> Mat4 {
        Mat4::perspective_rh_gl(self.fovy, self.aspect, self.near, self.far)
    }

    /// World-to-clip matrix.
    pub fn view_proj(&self) -> Mat4 {
        self.proj() * self.view()
    }

    /// The rotation part of [`view`](Self::view): carries world normals to camera space.
    pub fn view_rotation(&self) -> Mat3 {
        Mat3::from_mat4(self.view())
    }

    /// Clip-space positions of world points (the rasteriser's input).
    pub fn project(&self, points: &[Vec3]) -> Vec<Vec4> {
        let m = self.view_proj();
        points.iter().map(|p| m * p.extend(1.0)).collect()
    }

    /// Backward of [`project`](Self::project): the projection is linear in the points, so
    /// dL/dp = (the 4×3 upper part of the matrix)ᵀ · dL/dclip.
    pub fn project_backward(&self, grad_clip: &[Vec4]) -> Vec<Vec3> {
        let mt = self.view_proj().transpose();
        grad_clip.iter().map(|g| (mt * *g).truncate()).collect()
    }

    /// Focal length in pixels for an image `height` pixels tall.
    pub fn focal_px(&self, height: usize) -> f32 {
        height as f32 / (2.0 * (0.5 * self.fovy).tan())
    }

    /// The `camera.json` record for an image of `width × height` pixels.
    pub fn to_json(&self, width: usize, height: usize) -> CameraJson {
        let f = self.focal_px(height);
        // Square pixels when aspect == width / height; otherwise x is stretched accordingly.
        let fx = f * (width as f32 / height as f32) / self.aspect;
        let w2c = self.view();
        // OpenCV camera = OpenGL camera with y and z flipped.
        let flip = Mat4::from_diagonal(Vec4::new(1.0, -1.0, -1.0, 1.0));
        let rows = |m: Mat4| -> [[f32; 4]; 4] { m.transpose().to_cols_array_2d() };
        CameraJson {
            convention: "world_to_camera: OpenGL camera (looks down -z, +y up, +x right); \
                         opencv_world_to_camera: x right, y down, z forward; K in pixels for the OpenCV \
                         camera, pixel (0,0) is the top-left pixel's corner; matrices row-major; metres",
            width,
            height,
            fovy_deg: self.fovy.to_degrees(),
            near: self.near,
            far: self.far,
            fx,
            fy: f,
            cx: width as f32 * 0.5,
            cy: height as f32 * 0.5,
            k: [[fx, 0.0, width as f32 * 0.5], [0.0, f, height as f32 * 0.5], [0.0, 0.0, 1.0]],
            eye: self.eye.to_array(),
            target: self.target.to_array(),
            world_to_camera: rows(w2c),
            opencv_world_to_camera: rows(flip * w2c),
            projection: rows(self.proj()),
        }
    }
}

/// What `camera.json` holds (see [`Camera::to_json`]).
#[derive(Clone, Debug, Serialize)]
pub struct CameraJson {
    pub convention: &'static str,
    pub width: usize,
    pub height: usize,
    pub fovy_deg: f32,
    pub near: f32,
    pub far: f32,
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    #[serde(rename = "K")]
    pub k: [[f32; 3]; 3],
    pub eye: [f32; 3],
    pub target: [f32; 3],
    pub world_to_camera: [[f32; 4]; 4],
    pub opencv_world_to_camera: [[f32; 4]; 4],
    pub projection: [[f32; 4]; 4],
}

/// The view word appended to prompts (HumanNorm/StrandHead): by azimuth, 45° thresholds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ViewWord {
    Front,
    /// The camera sees the avatar's left side (azimuth in [45°, 135°], toward +x).
    LeftSide,
    /// The camera sees the avatar's right side (azimuth in [−135°, −45°]).
    RightSide,
    Back,
}

impl ViewWord {
    /// |azimuth| < 45° → front, > 135° → back, otherwise the left side (positive azimuth,
    /// the camera toward the avatar's left, +x) or the right side (threestudio's thresholds,
    /// as in StrandHead's prompt processor). Azimuth 0 faces the face (+z).
    pub fn from_azimuth_deg(az: f32) -> Self {
        let w = wrap_deg(az);
        let a = w.abs();
        if a < 45.0 {
            ViewWord::Front
        } else if a > 135.0 {
            ViewWord::Back
        } else if w > 0.0 {
            ViewWord::LeftSide
        } else {
            ViewWord::RightSide
        }
    }

    /// The prompt suffix, e.g. `", front view"` (StrandHead's words: "front view",
    /// "left side view", "right side view", "back view").
    pub fn suffix(self) -> &'static str {
        match self {
            ViewWord::Front => ", front view",
            ViewWord::LeftSide => ", left side view",
            ViewWord::RightSide => ", right side view",
            ViewWord::Back => ", back view",
        }
    }
}

/// Wraps an angle in degrees to (−180, 180].
pub fn wrap_deg(a: f32) -> f32 {
    let mut x = (a + 180.0).rem_euclid(360.0) - 180.0;
    if x <= -180.0 {
        x += 360.0;
    }
    x
}

/// A similarity that carries a head into the sampler's normalised space: centred on the
/// bounding-box centre and scaled so that every vertex has |v| ≤ 0.9.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadNormalization {
    pub center: Vec3,
    /// Normalised = (world − center) · scale.
    pub scale: f32,
}

impl HeadNormalization {
    /// Radius the normalised head fits in.
    pub const RADIUS: f32 = 0.9;

    /// From a mesh's bounding box and farthest vertex; `None` for an empty or degenerate mesh.
    pub fn of_mesh(mesh: &TriMesh) -> Option<Self> {
        let (lo, hi) = mesh.bounds()?;
        let center = 0.5 * (lo + hi);
        let r = mesh.positions.iter().map(|p| p.distance(center)).fold(0.0f32, f32::max);
        (r > 0.0 && r.is_finite()).then_some(Self { center, scale: Self::RADIUS / r })
    }

    /// A camera given in normalised space, expressed in world space (same image).
    pub fn camera_to_world(&self, c: &Camera) -> Camera {
        let back = |p: Vec3| self.center + p / self.scale;
        Camera { eye: back(c.eye), target: back(c.target), near: c.near / self.scale, far: c.far / self.scale, ..*c }
    }
}

/// One sampled view (in the normalised head space).
#[derive(Clone, Copy, Debug)]
pub struct HeadView {
    pub camera: Camera,
    pub azimuth_deg: f32,
    pub elevation_deg: f32,
    pub distance: f32,
    pub view: ViewWord,
}

/// HumanNorm's head cameras: distance U[3, 5], fovy U[40°, 45°], elevation U[−5°, 15°]
/// (texture stage: up to 45°), azimuth U[−180°, 180°], looking at the origin of the
/// normalised head space ([`HeadNormalization`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadCameraSampler {
    pub distance: (f32, f32),
    pub fovy_deg: (f32, f32),
    pub elevation_deg: (f32, f32),
    pub azimuth_deg: (f32, f32),
    pub near: f32,
    pub far: f32,
}

impl Default for HeadCameraSampler {
    fn default() -> Self {
        Self {
            distance: (3.0, 5.0),
            fovy_deg: (40.0, 45.0),
            elevation_deg: (-5.0, 15.0),
            azimuth_deg: (-180.0, 180.0),
            near: 0.1,
            far: 100.0,
        }
    }
}

impl HeadCameraSampler {
    /// The geometry-stage sampler (the default).
    pub fn geometry() -> Self {
        Self::default()
    }

    /// The texture-stage sampler (StrandHead strand-texture-coarse): distance 3, elevation up to 45°.
    pub fn texture() -> Self {
        Self { distance: (3.0, 3.0), elevation_deg: (-5.0, 45.0), ..Self::default() }
    }

    /// Draws one view.
    pub fn sample(&self, rng: &mut impl Rng) -> HeadView {
        let u = |rng: &mut dyn rand::RngCore, (a, b): (f32, f32)| a + (b - a) * rng.gen::<f32>();
        let distance = u(rng, self.distance);
        let fovy = u(rng, self.fovy_deg);
        let el = u(rng, self.elevation_deg);
        let az = u(rng, self.azimuth_deg);
        self.view_at(az, el, distance, fovy)
    }

    /// The view at given angles (degrees) and distance.
    pub fn view_at(&self, azimuth_deg: f32, elevation_deg: f32, distance: f32, fovy_deg: f32) -> HeadView {
        let eye = orbit_eye(azimuth_deg, elevation_deg, distance);
        HeadView {
            camera: Camera::look_at(eye, Vec3::ZERO, fovy_deg, self.near, self.far),
            azimuth_deg,
            elevation_deg,
            distance,
            view: ViewWord::from_azimuth_deg(azimuth_deg),
        }
    }
}

/// Eye position on an orbit around the origin: azimuth 0 is on +z (in front of the face),
/// positive azimuth turns toward +x (the avatar's left), positive elevation looks from above.
pub fn orbit_eye(azimuth_deg: f32, elevation_deg: f32, distance: f32) -> Vec3 {
    let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    distance * Vec3::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn view_words_follow_45_degree_thresholds() {
        assert_eq!(ViewWord::from_azimuth_deg(0.0), ViewWord::Front);
        assert_eq!(ViewWord::from_azimuth_deg(44.9), ViewWord::Front);
        assert_eq!(ViewWord::from_azimuth_deg(-46.0), ViewWord::RightSide);
        assert_eq!(ViewWord::from_azimuth_deg(134.0), ViewWord::LeftSide);
        assert_eq!(ViewWord::from_azimuth_deg(90.0).suffix(), ", left side view");
        assert_eq!(ViewWord::from_azimuth_deg(-90.0).suffix(), ", right side view");
        assert_eq!(ViewWord::from_azimuth_deg(-170.0), ViewWord::Back);
        assert_eq!(ViewWord::from_azimuth_deg(200.0), ViewWord::Back);
        assert_eq!(ViewWord::from_azimuth_deg(300.0), ViewWord::RightSide);
    }

    #[test]
    fn sampler_stays_in_ranges_and_is_seeded() {
        let s = HeadCameraSampler::default();
        let mut a = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut b = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let v = s.sample(&mut a);
            let w = s.sample(&mut b);
            assert_eq!(v.camera, w.camera);
            assert!((3.0..=5.0).contains(&v.distance));
            assert!((v.camera.eye.length() - v.distance).abs() < 1e-4);
            assert!((40.0..=45.0).contains(&v.camera.fovy.to_degrees()));
            assert!((-5.0..=15.0).contains(&v.elevation_deg));
            assert_eq!(v.view, ViewWord::from_azimuth_deg(v.azimuth_deg));
        }
    }

    #[test]
    fn front_camera_sees_the_face_at_the_image_centre_and_plus_z_toward_camera() {
        let v = HeadCameraSampler::default().view_at(0.0, 0.0, 4.0, 40.0);
        let c = v.camera.project(&[Vec3::ZERO, Vec3::new(0.0, 0.0, 0.5), Vec3::new(0.5, 0.0, 0.0)]);
        assert!(c[0].x.abs() < 1e-6 && c[0].y.abs() < 1e-6);
        // Nearer point has smaller NDC depth.
        assert!(c[1].z / c[1].w < c[0].z / c[0].w);
        // +x of the avatar is to the image's right in a front view (we face the avatar, whose
        // left is on our right).
        assert!(c[2].x / c[2].w > 0.0);
        // Camera-space normal of the face (+z) points toward the camera (+z in camera space).
        let n = v.camera.view_rotation() * Vec3::Z;
        assert!((n - Vec3::Z).length() < 1e-5);
    }

    #[test]
    fn normalisation_round_trips_cameras() {
        let mesh = TriMesh::new(
            vec![Vec3::new(0.0, 1.6, 0.0), Vec3::new(0.2, 1.8, 0.1), Vec3::new(-0.1, 1.7, 0.2)],
            vec![[0, 1, 2]],
        );
        let n = HeadNormalization::of_mesh(&mesh).unwrap();
        for p in &mesh.positions {
            assert!(((*p - n.center) * n.scale).length() <= 0.9 + 1e-5);
        }
        let v = HeadCameraSampler::default().view_at(30.0, 10.0, 4.0, 42.0);
        let w = n.camera_to_world(&v.camera);
        // A point and its normalised image project identically.
        let p = mesh.positions[1];
        let a = w.project(&[p])[0];
        let b = v.camera.project(&[(p - n.center) * n.scale])[0];
        assert!((a.truncate() / a.w - b.truncate() / b.w).length() < 1e-4);
    }

    #[test]
    fn camera_json_intrinsics_match_projection() {
        let mut cam = Camera::look_at(Vec3::new(0.3, 0.2, 2.0), Vec3::ZERO, 45.0, 0.1, 10.0);
        cam.aspect = 640.0 / 480.0;
        let j = cam.to_json(640, 480);
        let p = Vec3::new(0.1, -0.05, 0.2);
        let c = cam.project(&[p])[0];
        let px_gl = ((c.x / c.w) * 0.5 + 0.5) * 640.0;
        let py_gl = (0.5 - 0.5 * (c.y / c.w)) * 480.0;
        let m = j.opencv_world_to_camera;
        let pc: Vec<f32> = (0..3).map(|r| m[r][0] * p.x + m[r][1] * p.y + m[r][2] * p.z + m[r][3]).collect();
        assert!(pc[2] > 0.0);
        let u = j.fx * pc[0] / pc[2] + j.cx;
        let v = j.fy * pc[1] / pc[2] + j.cy;
        assert!((v - py_gl).abs() < 1e-2, "{v} vs {py_gl}");
        assert!((u - px_gl).abs() < 1e-2, "{u} vs {px_gl}");
    }
}
