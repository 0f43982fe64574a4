//! Small mesh-topology helpers: boundary loops, edge-connected face components.

use std::collections::BTreeMap;

/// Directed boundary edges (a, b) of a face set: edges whose twin (b, a) is absent.
pub fn boundary_edges(faces: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let mut directed: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    for f in faces {
        for e in 0..3 {
            *directed.entry((f[e], f[(e + 1) % 3])).or_default() += 1;
        }
    }
    directed.keys().filter(|&&(a, b)| !directed.contains_key(&(b, a))).copied().collect()
}

/// Boundary loops, each ordered along the faces' winding (a → b for each boundary edge).
/// `None` when a boundary vertex has more than one outgoing boundary edge (a pinch), which
/// makes the loops ambiguous.
pub fn boundary_loops(faces: &[[u32; 3]]) -> Option<Vec<Vec<u32>>> {
    let edges = boundary_edges(faces);
    let mut next: BTreeMap<u32, u32> = BTreeMap::new();
    for &(a, b) in &edges {
        if next.insert(a, b).is_some() {
            return None;
        }
    }
    let mut loops = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for &(start, _) in &edges {
        if seen.contains(&start) {
            continue;
        }
        let mut lp = vec![start];
        seen.insert(start);
        let mut v = next[&start];
        while v != start {
            if !seen.insert(v) {
                return None;
            }
            lp.push(v);
            v = *next.get(&v)?;
        }
        loops.push(lp);
    }
    Some(loops)
}

/// Edge-adjacency of faces: for each face, the faces sharing one of its edges.
pub fn face_neighbours(faces: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut by_edge: BTreeMap<(u32, u32), Vec<u32>> = BTreeMap::new();
    for (fi, f) in faces.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (f[e], f[(e + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(fi as u32);
        }
    }
    let mut nb = vec![Vec::new(); faces.len()];
    for list in by_edge.values() {
        for &a in list {
            for &b in list {
                if a != b {
                    nb[a as usize].push(b);
                }
            }
        }
    }
    nb
}

/// Connected components of the faces with `mask[f]` set, through shared edges; returns a
/// component id per face (`u32::MAX` for unmasked faces) and the component sizes.
pub fn components(nb: &[Vec<u32>], mask: &[bool]) -> (Vec<u32>, Vec<usize>) {
    let mut comp = vec![u32::MAX; mask.len()];
    let mut sizes = Vec::new();
    for s in 0..mask.len() {
        if !mask[s] || comp[s] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        let mut stack = vec![s as u32];
        comp[s] = id;
        let mut n = 0;
        while let Some(f) = stack.pop() {
            n += 1;
            for &g in &nb[f as usize] {
                if mask[g as usize] && comp[g as usize] == u32::MAX {
                    comp[g as usize] = id;
                    stack.push(g);
                }
            }
        }
        sizes.push(n);
    }
    (comp, sizes)
}

/// Turns a face mask into one disc-shaped patch: keeps the largest component, adds every
/// hole (an unmasked component other than the largest unmasked one), and peels faces at
/// pinched boundary vertices until the patch has a single simple boundary loop. Returns
/// `false` if that did not converge.
pub fn make_disc(faces: &[[u32; 3]], nb: &[Vec<u32>], mask: &mut [bool]) -> bool {
    for _ in 0..32 {
        let (comp, sizes) = components(nb, mask);
        let Some(big) = (0..sizes.len()).max_by_key(|&i| (sizes[i], usize::MAX - i)) else { return false };
        for f in 0..mask.len() {
            mask[f] = mask[f] && comp[f] == big as u32;
        }
        let inv: Vec<bool> = mask.iter().map(|m| !m).collect();
        let (icomp, isizes) = components(nb, &inv);
        if let Some(ibig) = (0..isizes.len()).max_by_key(|&i| (isizes[i], usize::MAX - i)) {
            for f in 0..mask.len() {
                if inv[f] && icomp[f] != ibig as u32 {
                    mask[f] = true;
                }
            }
        }
        let sel: Vec<[u32; 3]> = (0..faces.len()).filter(|&f| mask[f]).map(|f| faces[f]).collect();
        let edges = boundary_edges(&sel);
        let mut out_deg: BTreeMap<u32, u32> = BTreeMap::new();
        for &(a, _) in &edges {
            *out_deg.entry(a).or_default() += 1;
        }
        let pinched: Vec<u32> = out_deg.iter().filter(|(_, &d)| d > 1).map(|(&v, _)| v).collect();
        if pinched.is_empty() {
            if let Some(loops) = boundary_loops(&sel) {
                if loops.len() == 1 {
                    return true;
                }
            }
            return false;
        }
        for f in 0..faces.len() {
            if mask[f] && faces[f].iter().any(|v| pinched.binary_search(v).is_ok()) {
                mask[f] = false;
            }
        }
    }
    false
}
