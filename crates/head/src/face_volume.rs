//! The face volume used by L_face: the face region extruded forward (+z).
//!
//! Extruding the face triangles themselves would fold under the nose and the chin, so
//! the volume is built as a height field: the face region is rasterised, seen from the
//! front, onto a regular (x, y) lattice of `cell`-sized squares holding the front-most
//! skin depth; the volume is {(x, y, z): (x, y) in the face's silhouette,
//! skin(x, y) ≤ z ≤ front}, with `front` a plane `depth` in front of the face's most
//! forward point. As a mesh: the skin-side surface, the front plane and vertical walls
//! along the silhouette — closed and consistently wound by construction, so it gets an
//! exact SDF like the head.

use glam::{Vec2, Vec3};
use strandhead_geom::TriMesh;

/// Builds the closed face-volume mesh from the face triangles (positions in metres).
/// Returns `None` when there is no face area.
pub fn build(tris: &[[Vec3; 3]], cell: f32, depth: f32) -> Option<TriMesh> {
    if tris.is_empty() || cell <= 0.0 {
        return None;
    }
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    let mut zmax = f32::NEG_INFINITY;
    for t in tris {
        for p in t {
            lo = lo.min(p.truncate());
            hi = hi.max(p.truncate());
            zmax = zmax.max(p.z);
        }
    }
    let nx = ((hi.x - lo.x) / cell).ceil() as usize + 3;
    let ny = ((hi.y - lo.y) / cell).ceil() as usize + 3;
    if nx * ny > 4_000_000 {
        return None;
    }
    let origin = lo - Vec2::splat(cell);
    let corner = |i: usize, j: usize| origin + Vec2::new(i as f32, j as f32) * cell;
    // Front-most skin depth at each lattice corner covered by a face triangle.
    let mut depth_at = vec![f32::NEG_INFINITY; nx * ny];
    for t in tris {
        let [a, b, c] = t.map(|p| p.truncate());
        let d = (b - a).perp_dot(c - a);
        if d.abs() < 1e-14 {
            continue;
        }
        let tlo = a.min(b).min(c);
        let thi = a.max(b).max(c);
        let i0 = ((tlo.x - origin.x) / cell).floor().max(0.0) as usize;
        let j0 = ((tlo.y - origin.y) / cell).floor().max(0.0) as usize;
        let i1 = (((thi.x - origin.x) / cell).ceil() as usize).min(nx - 1);
        let j1 = (((thi.y - origin.y) / cell).ceil() as usize).min(ny - 1);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let q = corner(i, j);
                let l1 = (q - a).perp_dot(c - a) / d;
                let l2 = (b - a).perp_dot(q - a) / d;
                let l0 = 1.0 - l1 - l2;
                if l0 >= -1e-6 && l1 >= -1e-6 && l2 >= -1e-6 {
                    let z = l0 * t[0].z + l1 * t[1].z + l2 * t[2].z;
                    let slot = &mut depth_at[i + nx * j];
                    *slot = slot.max(z);
                }
            }
        }
    }
    let covered: Vec<bool> = depth_at.iter().map(|z| z.is_finite()).collect();
    // Cells whose four corners are covered, then made one simply connected, pinch-free
    // region (holes filled; diagonal-only contacts closed).
    let mut cells = vec![false; (nx - 1) * (ny - 1)];
    let cid = |i: usize, j: usize| i + (nx - 1) * j;
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            cells[cid(i, j)] = covered[i + nx * j]
                && covered[i + 1 + nx * j]
                && covered[i + nx * (j + 1)]
                && covered[i + 1 + nx * (j + 1)];
        }
    }
    clean_cells(&mut cells, nx - 1, ny - 1);
    if !cells.iter().any(|&c| c) {
        return None;
    }
    // Depth for corners that filled cells use but no triangle covered: the mean of the
    // covered neighbours, spread outward ring by ring.
    let mut depth_filled = depth_at.clone();
    for _ in 0..(nx + ny) {
        let mut changed = false;
        let prev = depth_filled.clone();
        for j in 0..ny {
            for i in 0..nx {
                if prev[i + nx * j].is_finite() {
                    continue;
                }
                let mut s = 0.0;
                let mut n = 0;
                for (di, dj) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                    let (a, b) = (i as i32 + di, j as i32 + dj);
                    if a >= 0 && b >= 0 && (a as usize) < nx && (b as usize) < ny {
                        let v = prev[a as usize + nx * b as usize];
                        if v.is_finite() {
                            s += v;
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    depth_filled[i + nx * j] = s / n as f32;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let front = zmax + depth;
    // Vertices: back (skin side) and front copies of every corner that a cell uses.
    let mut back_id = vec![u32::MAX; nx * ny];
    let mut front_id = vec![u32::MAX; nx * ny];
    let mut positions = Vec::new();
    let mut vid = |i: usize, j: usize, front_side: bool, positions: &mut Vec<Vec3>| -> u32 {
        let k = i + nx * j;
        let table = if front_side { &mut front_id } else { &mut back_id };
        if table[k] == u32::MAX {
            let q = corner(i, j);
            let z = if front_side { front } else { depth_filled[k].min(front - 1e-4) };
            table[k] = positions.len() as u32;
            positions.push(Vec3::new(q.x, q.y, z));
        }
        table[k]
    };
    let mut faces = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            if !cells[cid(i, j)] {
                continue;
            }
            // Corners counter-clockwise seen from +z.
            let cs = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let b: Vec<u32> = cs.iter().map(|&(a, c)| vid(a, c, false, &mut positions)).collect();
            let f: Vec<u32> = cs.iter().map(|&(a, c)| vid(a, c, true, &mut positions)).collect();
            faces.push([f[0], f[1], f[2]]);
            faces.push([f[0], f[2], f[3]]);
            faces.push([b[0], b[2], b[1]]);
            faces.push([b[0], b[3], b[2]]);
            // Walls on edges to cells outside the region, in the cell's CCW edge order.
            let outside = |di: i32, dj: i32| {
                let (a, c) = (i as i32 + di, j as i32 + dj);
                a < 0 || c < 0 || a as usize >= nx - 1 || c as usize >= ny - 1 || !cells[cid(a as usize, c as usize)]
            };
            for (e, (di, dj)) in [(0, -1), (1, 0), (0, 1), (-1, 0)].into_iter().enumerate() {
                if outside(di, dj) {
                    let (a, c) = (e, (e + 1) % 4);
                    faces.push([b[a], b[c], f[c]]);
                    faces.push([b[a], f[c], f[a]]);
                }
            }
        }
    }
    Some(TriMesh::new(positions, faces))
}

/// Keeps the largest 4-connected component, fills holes, and closes diagonal-only
/// contacts (which would make a non-manifold vertex), repeating until stable.
fn clean_cells(cells: &mut [bool], w: usize, h: usize) {
    for _ in 0..64 {
        let before = cells.to_vec();
        keep_largest(cells, w, h, true);
        let mut inv: Vec<bool> = cells.iter().map(|c| !c).collect();
        // Holes: outside components that do not touch the border.
        let outer = flood_from_border(&inv, w, h);
        for k in 0..cells.len() {
            if inv[k] && !outer[k] {
                cells[k] = true;
            }
        }
        inv = cells.iter().map(|c| !c).collect();
        let _ = inv;
        for j in 0..h.saturating_sub(1) {
            for i in 0..w.saturating_sub(1) {
                let a = cells[i + w * j];
                let b = cells[i + 1 + w * j];
                let c = cells[i + w * (j + 1)];
                let d = cells[i + 1 + w * (j + 1)];
                if (a && d && !b && !c) || (b && c && !a && !d) {
                    // Fill the two empty cells so the contact becomes an edge.
                    cells[i + 1 + w * j] = true;
                    cells[i + w * (j + 1)] = true;
                }
            }
        }
        if cells == before.as_slice() {
            break;
        }
    }
}

fn keep_largest(cells: &mut [bool], w: usize, h: usize, value: bool) {
    let mut comp = vec![u32::MAX; cells.len()];
    let mut sizes = Vec::new();
    for s in 0..cells.len() {
        if cells[s] != value || comp[s] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        let mut stack = vec![s];
        comp[s] = id;
        let mut n = 0usize;
        while let Some(k) = stack.pop() {
            n += 1;
            let (i, j) = (k % w, k / w);
            let mut push = |kk: usize| {
                if cells[kk] == value && comp[kk] == u32::MAX {
                    comp[kk] = id;
                    stack.push(kk);
                }
            };
            if i > 0 {
                push(k - 1);
            }
            if i + 1 < w {
                push(k + 1);
            }
            if j > 0 {
                push(k - w);
            }
            if j + 1 < h {
                push(k + w);
            }
        }
        sizes.push(n);
    }
    if let Some(big) = (0..sizes.len()).max_by_key(|&i| (sizes[i], usize::MAX - i)) {
        for k in 0..cells.len() {
            if cells[k] == value && comp[k] != big as u32 {
                cells[k] = !value;
            }
        }
    }
}

fn flood_from_border(mask: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut seen = vec![false; mask.len()];
    let mut stack: Vec<usize> = (0..mask.len())
        .filter(|&k| {
            let (i, j) = (k % w, k / w);
            mask[k] && (i == 0 || j == 0 || i + 1 == w || j + 1 == h)
        })
        .collect();
    for &k in &stack {
        seen[k] = true;
    }
    while let Some(k) = stack.pop() {
        let (i, j) = (k % w, k / w);
        let mut nb = Vec::with_capacity(4);
        if i > 0 {
            nb.push(k - 1);
        }
        if i + 1 < w {
            nb.push(k + 1);
        }
        if j > 0 {
            nb.push(k - w);
        }
        if j + 1 < h {
            nb.push(k + w);
        }
        for kk in nb {
            if mask[kk] && !seen[kk] {
                seen[kk] = true;
                stack.push(kk);
            }
        }
    }
    seen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bumpy_patch_extrudes_to_a_closed_volume() {
        // A 10 cm square patch with a nose-like bump, facing +z.
        let n = 20;
        let h = |x: f32, y: f32| 0.02 * (-((x * x + y * y) / 0.0004)).exp();
        let p = |i: usize, j: usize| {
            let (x, y) = (-0.05 + 0.1 * i as f32 / n as f32, -0.05 + 0.1 * j as f32 / n as f32);
            Vec3::new(x, y, h(x, y))
        };
        let mut tris = Vec::new();
        for j in 0..n {
            for i in 0..n {
                tris.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
                tris.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
            }
        }
        let m = build(&tris, 0.004, 0.05).unwrap();
        assert!(m.is_closed_consistent());
        assert!(m.signed_volume() > 0.0);
        // Roughly 0.1 x 0.1 x (0.07 - mean height).
        let v = m.signed_volume();
        assert!(v > 0.1 * 0.1 * 0.05 * 0.8 && v < 0.1 * 0.1 * 0.07 * 1.1, "volume {v}");
    }
}
