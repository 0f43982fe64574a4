//! Where on the head a strand grows, for `--region`.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use strandhead_head::Head;

/// A part of the scalp an edit is restricted to, decided by each strand's root.
///
/// Front / back / left / right split the head by azimuth about its vertical axis (quarters
/// centred on +z, −z, +x = the avatar's left, −x); top is the crown, where the scalp normal
/// points mostly up (n_y > [`TOP_NORMAL_Y`]) whatever the azimuth, so it overlaps the others.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Region {
    All,
    Front,
    Back,
    Left,
    Right,
    Top,
}

/// Scalp normals with a y component above this count as the top of the head.
pub const TOP_NORMAL_Y: f32 = 0.7;

impl Region {
    /// Parses `front|back|left|right|top|all`.
    pub fn from_name(s: &str) -> Option<Region> {
        Some(match s.to_ascii_lowercase().as_str() {
            "all" => Region::All,
            "front" => Region::Front,
            "back" => Region::Back,
            "left" => Region::Left,
            "right" => Region::Right,
            "top" => Region::Top,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Region::All => "all",
            Region::Front => "front",
            Region::Back => "back",
            Region::Left => "left",
            Region::Right => "right",
            Region::Top => "top",
        }
    }

    /// Whether a root at `root` (with outward scalp normal `normal`) lies in this region.
    pub fn contains(self, head: &Head, root: Vec3, normal: Vec3) -> bool {
        let phi = root.x.atan2(root.z - head.landmarks.axis_z).to_degrees();
        match self {
            Region::All => true,
            Region::Front => phi.abs() < 45.0,
            Region::Back => phi.abs() > 135.0,
            Region::Left => (45.0..=135.0).contains(&phi),
            Region::Right => (-135.0..=-45.0).contains(&phi),
            Region::Top => normal.y > TOP_NORMAL_Y,
        }
    }
}
