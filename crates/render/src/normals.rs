//! Area-weighted vertex normals and their backward, so that normal-map losses reach
//! vertex positions (prism normals are computed this way too, strand by strand).

use glam::Vec3;

/// Unit area-weighted vertex normals (zero where a vertex has no area around it).
pub fn vertex_normals(positions: &[Vec3], faces: &[[u32; 3]]) -> Vec<Vec3> {
    let mut m = raw_normals(positions, faces);
    m.iter_mut().for_each(|n| *n = n.normalize_or_zero());
    m
}

fn raw_normals(positions: &[Vec3], faces: &[[u32; 3]]) -> Vec<Vec3> {
    let mut m = vec![Vec3::ZERO; positions.len()];
    for f in faces {
        let [a, b, c] = f.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in f {
            m[i as usize] += n;
        }
    }
    m
}

/// Backward of [`vertex_normals`]: dL/dnormals → dL/dpositions.
pub fn vertex_normals_backward(positions: &[Vec3], faces: &[[u32; 3]], grad_normals: &[Vec3]) -> Vec<Vec3> {
    let m = raw_normals(positions, faces);
    // n = m/|m|: dn = (I − n nᵀ) dm / |m|.
    let gm: Vec<Vec3> = m
        .iter()
        .zip(grad_normals)
        .map(|(m, g)| {
            let l = m.length();
            if l <= 0.0 {
                return Vec3::ZERO;
            }
            let n = *m / l;
            (*g - n * n.dot(*g)) / l
        })
        .collect();
    let mut gp = vec![Vec3::ZERO; positions.len()];
    for f in faces {
        let [a, b, c] = f.map(|i| positions[i as usize]);
        let g = gm[f[0] as usize] + gm[f[1] as usize] + gm[f[2] as usize];
        // cr = (b − a) × (c − a); g·(db × v) = db·(v × g), g·(u × dc) = dc·(g × u).
        let gb = (c - a).cross(g);
        let gc = g.cross(b - a);
        gp[f[1] as usize] += gb;
        gp[f[2] as usize] += gc;
        gp[f[0] as usize] -= gb + gc;
    }
    gp
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_backward_matches_finite_differences() {
        let mesh = crate::shapes::ellipsoid(Vec3::new(0.1, 0.0, 0.0), Vec3::new(1.0, 0.7, 0.5), 5, 7);
        let w: Vec<Vec3> =
            (0..mesh.positions.len()).map(|i| Vec3::new((i as f32).sin(), (i as f32 * 0.7).cos(), 0.3)).collect();
        let loss =
            |p: &[Vec3]| -> f64 { vertex_normals(p, &mesh.faces).iter().zip(&w).map(|(n, w)| n.dot(*w) as f64).sum() };
        let g = vertex_normals_backward(&mesh.positions, &mesh.faces, &w);
        for v in [0usize, 3, 9, 20] {
            for k in 0..3 {
                let mut p = mesh.positions.clone();
                let h = 1e-3;
                p[v][k] += h;
                let up = loss(&p);
                p[v][k] -= 2.0 * h;
                let dn = loss(&p);
                let fd = (up - dn) / (2.0 * h as f64);
                assert!((fd - g[v][k] as f64).abs() < 2e-3 * (1.0 + fd.abs()), "v{v} k{k}: {fd} vs {}", g[v][k]);
            }
        }
    }
}
