//! Measured properties of a groom, one per operator, for tests, the style report and
//! `docs/prompts.md`: how much of the forehead a fringe covers in front view (and whether
//! the eyes stay clear), strand lengths per zone (clipper cuts, fades), where the front
//! hairline is, and how in step neighbouring curls are ([`super::ringlet_phase_correlation`]).

use super::layout::{zone_of, ZoneFrame};
use crate::roots::Root;
use crate::surface::HeadSurface;
use glam::Vec3;
use serde::Serialize;
use strandhead_geom::StrandSet;
use strandhead_spec::groom::Zone;

/// Share of front-view cells covered by hair.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FrontCoverage {
    /// Over the forehead: between the brows (1.5 cm above the eye centres) and 4.5 cm above
    /// the eye centres, from 1.5 cm outside one eye to 1.5 cm outside the other.
    pub forehead: f32,
    /// Over the eyes (±1.2 cm × ±0.8 cm around each eye centre).
    pub eyes: f32,
}

/// Front-view coverage: every segment of hair in front of the ears is drawn into a 1 mm
/// grid with a width of `strand_width_m`.
pub fn front_coverage(head: &dyn HeadSurface, strands: &StrandSet, strand_width_m: f32) -> FrontCoverage {
    let lm = head.landmarks();
    let cell = 0.001f32;
    let ey = 0.5 * (lm.eye_left.y + lm.eye_right.y);
    let (x0, x1) = (lm.eye_right.x.min(lm.eye_left.x) - 0.027, lm.eye_right.x.max(lm.eye_left.x) + 0.027);
    let (y0, y1) = (ey - 0.012, ey + 0.045);
    let nx = ((x1 - x0) / cell).ceil() as usize;
    let ny = ((y1 - y0) / cell).ceil() as usize;
    let mut grid = vec![false; nx * ny];
    let z_min = 0.5 * (lm.ear_left.z + lm.ear_right.z);
    let rad = (0.5 * strand_width_m / cell).max(0.5);
    for s in strands.iter() {
        for w in s.windows(2) {
            let (a, b) = (w[0], w[1]);
            if a.z < z_min && b.z < z_min {
                continue;
            }
            let len = ((b - a).truncate().length() / (0.5 * cell)).ceil().max(1.0) as usize;
            for k in 0..=len {
                let p = a.lerp(b, k as f32 / len as f32);
                let (gx, gy) = ((p.x - x0) / cell, (p.y - y0) / cell);
                if gx < -rad || gy < -rad || gx > nx as f32 + rad || gy > ny as f32 + rad {
                    continue;
                }
                let (lo_x, hi_x) = ((gx - rad).floor().max(0.0) as usize, ((gx + rad).ceil() as usize).min(nx));
                let (lo_y, hi_y) = ((gy - rad).floor().max(0.0) as usize, ((gy + rad).ceil() as usize).min(ny));
                for iy in lo_y..hi_y {
                    for ix in lo_x..hi_x {
                        grid[iy * nx + ix] = true;
                    }
                }
            }
        }
    }
    let share = |inside: &dyn Fn(f32, f32) -> bool| {
        let (mut hit, mut all) = (0usize, 0usize);
        for iy in 0..ny {
            for ix in 0..nx {
                let (x, y) = (x0 + (ix as f32 + 0.5) * cell, y0 + (iy as f32 + 0.5) * cell);
                if inside(x, y) {
                    all += 1;
                    hit += grid[iy * nx + ix] as usize;
                }
            }
        }
        hit as f32 / all.max(1) as f32
    };
    let forehead = share(&|_, y| y >= ey + 0.015);
    let eye = |e: Vec3, x: f32, y: f32| (x - e.x).abs() <= 0.012 && (y - e.y).abs() <= 0.008;
    let eyes = share(&|x, y| eye(lm.eye_left, x, y) || eye(lm.eye_right, x, y));
    FrontCoverage { forehead, eyes }
}

/// Mean polyline length of the strands whose root lies in `zone` (0 when none does).
pub fn zone_mean_length(head: &dyn HeadSurface, strands: &StrandSet, roots: &[Root], zone: Zone) -> f32 {
    let frame = ZoneFrame::new(head);
    let (mut sum, mut n) = (0.0f32, 0usize);
    for (i, r) in roots.iter().enumerate() {
        if zone_of(&frame, r.position) == zone {
            sum += strands.strand_length(i);
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f32
    }
}

/// Mean polyline length of the strands rooted within `band` (metres) of the height `y`
/// on the sides (|x| beyond 60 % of the skull radius) — what a clipper guard sets.
pub fn side_length_at(head: &dyn HeadSurface, strands: &StrandSet, roots: &[Root], y: f32, band: f32) -> f32 {
    let frame = ZoneFrame::new(head);
    let (mut sum, mut n) = (0.0f32, 0usize);
    for (i, r) in roots.iter().enumerate() {
        if (r.position.y - y).abs() <= band && (r.position.x - frame.c.x).abs() > 0.6 * frame.r {
            sum += strands.strand_length(i);
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f32
    }
}

/// The front hairline along the midline and at the temples: the largest z of a root within
/// 1 cm of x = skull centre, and within 1 cm of x = ± `temple_x_frac` skull radii.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FrontHairline {
    pub centre_z: f32,
    pub temple_z: f32,
}

pub fn front_hairline(head: &dyn HeadSurface, roots: &[Root], temple_x_frac: f32) -> FrontHairline {
    let frame = ZoneFrame::new(head);
    let front = |x_at: f32| {
        roots
            .iter()
            .filter(|r| r.position.y > frame.ear_y && ((r.position.x - frame.c.x).abs() - x_at).abs() < 0.01)
            .map(|r| r.position.z)
            .fold(f32::NEG_INFINITY, f32::max)
    };
    FrontHairline { centre_z: front(0.0), temple_z: front(temple_x_frac * frame.r) }
}
