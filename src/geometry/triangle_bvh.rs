//! A bounding-volume hierarchy over the triangles of a mesh (f64), and the
//! exact closest-point query on it: the unsigned point–mesh distance, with
//! the closest feature (vertex, edge or face interior) that the
//! pseudo-normal sign test needs.
//!
//! The tree is binary over the faces sorted along a Z-order (Morton) curve
//! of their centroids, each range split in the middle, with at most
//! [`LEAF_SIZE`] triangles per leaf: building is one sort, and the depth is
//! ⌈log2(F / LEAF_SIZE)⌉ + 1. The query visits the nearer child
//! first and skips every box farther than the best distance found, which
//! makes it exact. Faces with a repeated vertex index are left out.

use super::mesh::TriMesh;
use super::vecmath::{Vec3, add, dot, scale, sub};

/// Most triangles per leaf.
pub const LEAF_SIZE: usize = 4;

/// A node: a box and either two children (`count == 0`: nodes `first` and
/// `first + 1`) or the leaf triangles `first .. first + count` of the tree order.
#[derive(Clone, Copy, Debug)]
pub struct BvhNode {
    /// Lower corner of the box.
    pub lo: Vec3,
    /// Upper corner of the box.
    pub hi: Vec3,
    /// First child, or first triangle of a leaf.
    pub first: u32,
    /// Number of leaf triangles (0 for an inner node).
    pub count: u32,
}

/// Which part of a triangle a closest point lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    /// Corner k.
    Vertex(u8),
    /// Side k, from corner k to corner k + 1 (mod 3).
    Edge(u8),
    /// The interior.
    Face,
}

/// The answer of a closest-point query.
#[derive(Clone, Copy, Debug)]
pub struct Closest {
    /// Squared distance.
    pub d2: f64,
    /// The closest point on the mesh.
    pub point: Vec3,
    /// The face it lies on (index into the mesh's faces).
    pub face: u32,
    /// Where on that face.
    pub feature: Feature,
}

/// The hierarchy.
#[derive(Clone, Debug)]
pub struct TriangleBvh {
    nodes: Vec<BvhNode>,
    order: Vec<u32>,
    corners: Vec<[Vec3; 3]>,
}

fn box_d2(n: &BvhNode, p: Vec3) -> f64 {
    let mut d2 = 0.0;
    for (k, &x) in p.iter().enumerate() {
        let d = (n.lo[k] - x).max(x - n.hi[k]).max(0.0);
        d2 += d * d;
    }
    d2
}

impl TriangleBvh {
    /// Builds the tree over the non-degenerate faces of `mesh` (indices must
    /// be in range: see [`TriMesh::validate`]).
    pub fn new(mesh: &TriMesh) -> TriangleBvh {
        let tri = |f: u32| {
            let t = mesh.faces[f as usize];
            [mesh.vertices[t[0] as usize], mesh.vertices[t[1] as usize], mesh.vertices[t[2] as usize]]
        };
        let faces: Vec<u32> = (0..mesh.faces.len() as u32)
            .filter(|&f| {
                let t = mesh.faces[f as usize];
                t[0] != t[1] && t[1] != t[2] && t[0] != t[2]
            })
            .collect();
        if faces.is_empty() {
            return TriangleBvh { nodes: Vec::new(), order: Vec::new(), corners: Vec::new() };
        }
        // Sort the faces along a Z-order curve of their centroids; split
        // every range in the middle: a balanced tree of spatially coherent leaves.
        let centroid: Vec<Vec3> = faces.iter().map(|&f| {
            let [a, b, c] = tri(f);
            scale(add(add(a, b), c), 1.0 / 3.0)
        }).collect();
        let mut clo = [f64::INFINITY; 3];
        let mut chi = [f64::NEG_INFINITY; 3];
        for c in &centroid {
            for k in 0..3 {
                clo[k] = if c[k] < clo[k] { c[k] } else { clo[k] };
                chi[k] = if c[k] > chi[k] { c[k] } else { chi[k] };
            }
        }
        // 10 bits per axis (a 1024³ grid) is plenty for coherent leaves; the
        // 30-bit key and the face index share one u64, sorted by radix.
        let ext = (0..3).map(|k| chi[k] - clo[k]).fold(0.0, f64::max);
        let q = if ext > 0.0 { 1023.0 / ext } else { 0.0 };
        let mut keyed: Vec<u64> = faces
            .iter()
            .zip(&centroid)
            .map(|(&f, c)| {
                let g = |k: usize| (((c[k] - clo[k]) * q) as u64).min(1023);
                (super::delaunay::morton(g(0), g(1), g(2)) << 32) | f as u64
            })
            .collect();
        radix_sort_high(&mut keyed);
        let order: Vec<u32> = keyed.into_iter().map(|k| k as u32).collect();
        let corners: Vec<[Vec3; 3]> = order.iter().map(|&f| tri(f)).collect();
        let mut nodes = Vec::with_capacity(2 * order.len() / LEAF_SIZE + 2);
        nodes.push(BvhNode { lo: [0.0; 3], hi: [0.0; 3], first: 0, count: 0 });
        let mut work = vec![(0usize, 0usize, order.len())];
        while let Some((ni, s, e)) = work.pop() {
            if e - s <= LEAF_SIZE {
                nodes[ni] = BvhNode { lo: [0.0; 3], hi: [0.0; 3], first: s as u32, count: (e - s) as u32 };
                continue;
            }
            let mid = s + (e - s) / 2;
            let left = nodes.len();
            nodes.push(BvhNode { lo: [0.0; 3], hi: [0.0; 3], first: 0, count: 0 });
            nodes.push(BvhNode { lo: [0.0; 3], hi: [0.0; 3], first: 0, count: 0 });
            nodes[ni].first = left as u32;
            work.push((left + 1, mid, e));
            work.push((left, s, mid));
        }
        // Boxes bottom-up (children come after their parent).
        for ni in (0..nodes.len()).rev() {
            let n = nodes[ni];
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            if n.count > 0 {
                // Plain comparisons, not f64::min/max (whose NaN rules cost
                // here): the corners are finite (TriMesh::validate).
                for t in &corners[n.first as usize..(n.first + n.count) as usize] {
                    for v in t {
                        for k in 0..3 {
                            lo[k] = if v[k] < lo[k] { v[k] } else { lo[k] };
                            hi[k] = if v[k] > hi[k] { v[k] } else { hi[k] };
                        }
                    }
                }
            } else {
                let (l, r) = (nodes[n.first as usize], nodes[n.first as usize + 1]);
                for k in 0..3 {
                    lo[k] = if r.lo[k] < l.lo[k] { r.lo[k] } else { l.lo[k] };
                    hi[k] = if r.hi[k] > l.hi[k] { r.hi[k] } else { l.hi[k] };
                }
            }
            nodes[ni].lo = lo;
            nodes[ni].hi = hi;
        }
        TriangleBvh { nodes, order, corners }
    }

    /// The nodes (node 0 is the root).
    pub fn nodes(&self) -> &[BvhNode] {
        &self.nodes
    }

    /// The mesh face of each position in the tree order.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// The corners of each triangle, in the tree order.
    pub fn corners(&self) -> &[[Vec3; 3]] {
        &self.corners
    }

    /// Whether the tree holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The box of the whole mesh (`None` when empty).
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.nodes.first().map(|n| (n.lo, n.hi))
    }

    /// The closest point of the mesh to `p` among those strictly closer than
    /// √`max_d2` (`f64::INFINITY`: no limit); `None` if there is none.
    pub fn closest(&self, p: Vec3, max_d2: f64) -> Option<Closest> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best: Option<Closest> = None;
        let mut best_d2 = max_d2;
        let mut stack: Vec<(u32, f64)> = Vec::with_capacity(64);
        stack.push((0, box_d2(&self.nodes[0], p)));
        while let Some((ni, d2)) = stack.pop() {
            if d2 >= best_d2 {
                continue;
            }
            let n = &self.nodes[ni as usize];
            if n.count > 0 {
                for i in n.first as usize..(n.first + n.count) as usize {
                    let [a, b, c] = self.corners[i];
                    let (q, feature) = closest_on_triangle(p, a, b, c);
                    let d = sub(p, q);
                    let qd2 = dot(d, d);
                    if qd2 < best_d2 {
                        best_d2 = qd2;
                        best = Some(Closest { d2: qd2, point: q, face: self.order[i], feature });
                    }
                }
            } else {
                let (l, r) = (n.first, n.first + 1);
                let (dl, dr) = (box_d2(&self.nodes[l as usize], p), box_d2(&self.nodes[r as usize], p));
                // Push the farther child first so the nearer one is visited first.
                if dl <= dr {
                    stack.push((r, dr));
                    stack.push((l, dl));
                } else {
                    stack.push((l, dl));
                    stack.push((r, dr));
                }
            }
        }
        best
    }
}

/// Sorts by the 30-bit key in bits 32..62, stably (least-significant-digit
/// radix sort, three passes of 10 bits), so equal keys keep their order.
fn radix_sort_high(v: &mut Vec<u64>) {
    debug_assert!(v.iter().all(|&x| x >> 62 == 0), "keys have 30 bits");
    let mut tmp = vec![0u64; v.len()];
    for pass in 0..3 {
        let shift = 32 + 10 * pass;
        let mut count = [0usize; 1025];
        for &x in v.iter() {
            count[((x >> shift) & 0x3ff) as usize + 1] += 1;
        }
        if count[1..].iter().any(|&c| c == v.len()) {
            continue;
        }
        for i in 0..1024 {
            count[i + 1] += count[i];
        }
        for &x in v.iter() {
            let b = ((x >> shift) & 0x3ff) as usize;
            tmp[count[b]] = x;
            count[b] += 1;
        }
        std::mem::swap(v, &mut tmp);
    }
}

/// The closest point of triangle (a, b, c) to p and the feature it lies on
/// (the Voronoi-region method of Ericson, *Real-Time Collision Detection*,
/// §5.1.5). Zero-area triangles fall back to their three sides.
pub fn closest_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Feature) {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (add(a, scale(ab, v)), Feature::Edge(0));
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (add(a, scale(ac, w)), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (add(b, scale(sub(c, b), w)), Feature::Edge(1));
    }
    let sum = va + vb + vc;
    if sum.is_nan() || sum <= 0.0 || sum.is_infinite() {
        return closest_on_sides(p, [a, b, c]);
    }
    let v = vb / sum;
    let w = vc / sum;
    (add(a, add(scale(ab, v), scale(ac, w))), Feature::Face)
}

fn closest_on_sides(p: Vec3, t: [Vec3; 3]) -> (Vec3, Feature) {
    let mut best = (t[0], Feature::Vertex(0));
    let mut best_d2 = f64::INFINITY;
    for k in 0..3 {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        let ab = sub(b, a);
        let len2 = dot(ab, ab);
        let s = if len2 > 0.0 { (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
        let q = add(a, scale(ab, s));
        let d = sub(p, q);
        let d2 = dot(d, d);
        if d2 < best_d2 {
            best_d2 = d2;
            let f = if s <= 0.0 {
                Feature::Vertex(k as u8)
            } else if s >= 1.0 {
                Feature::Vertex(((k + 1) % 3) as u8)
            } else {
                Feature::Edge(k as u8)
            };
            best = (q, f);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shapes::torus;
    use crate::rng::Rng;

    #[test]
    fn closest_point_matches_brute_force() {
        let m = torus(0.04, 0.012, 40, 20);
        let bvh = TriangleBvh::new(&m);
        let mut rng = Rng::new(3);
        for _ in 0..300 {
            let p = [0.08 * (rng.uniform() - 0.5) * 2.0, 0.08 * (rng.uniform() - 0.5) * 2.0, 0.03 * (rng.uniform() - 0.5) * 2.0];
            let got = bvh.closest(p, f64::INFINITY).unwrap();
            let mut want = f64::INFINITY;
            for fi in 0..m.faces.len() {
                let [a, b, c] = m.triangle(fi);
                let (q, _) = closest_on_triangle(p, a, b, c);
                let d = sub(p, q);
                want = want.min(dot(d, d));
            }
            assert!((got.d2 - want).abs() <= 1e-15, "{} vs {want}", got.d2);
            // A limit below the answer finds nothing.
            assert!(bvh.closest(p, got.d2 * 0.999).is_none());
        }
    }

    /// Cross-check with parry3d's `TriMesh` (f32, `ORIENTED`): the same
    /// distances to f32 precision, the same inside verdicts away from the surface.
    #[test]
    fn agrees_with_parry3d() {
        use parry3d::math::Vector;
        use parry3d::query::PointQuery;
        use parry3d::shape::{TriMesh as ParryMesh, TriMeshFlags};
        let m = torus(0.04, 0.012, 40, 20);
        let bvh = TriangleBvh::new(&m);
        let crossing = crate::geometry::ray_crossing::CrossingIndex::new(&m);
        let v: Vec<Vector> = m.vertices.iter().map(|p| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)).collect();
        let pm = ParryMesh::with_flags(v, m.faces.clone(), TriMeshFlags::ORIENTED).unwrap();
        let mut rng = Rng::new(4);
        for _ in 0..500 {
            let p = [0.06 * (rng.uniform() * 2.0 - 1.0), 0.06 * (rng.uniform() * 2.0 - 1.0), 0.02 * (rng.uniform() * 2.0 - 1.0)];
            let q = Vector::new(p[0] as f32, p[1] as f32, p[2] as f32);
            let pr = pm.project_local_point(q, true);
            let d_parry = (pr.point - q).length() as f64;
            let d = bvh.closest(p, f64::INFINITY).unwrap().d2.sqrt();
            assert!((d - d_parry).abs() < 1e-6, "{d} vs {d_parry}");
            if d > 1e-5 {
                assert_eq!(pr.is_inside, crossing.winding(p) == 1, "{p:?}");
            }
        }
    }

    #[test]
    fn features_are_named() {
        let (a, b, c) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        assert_eq!(closest_on_triangle([-1.0, -1.0, 1.0], a, b, c).1, Feature::Vertex(0));
        assert_eq!(closest_on_triangle([2.0, -0.1, 0.0], a, b, c).1, Feature::Vertex(1));
        assert_eq!(closest_on_triangle([0.5, -1.0, 0.0], a, b, c).1, Feature::Edge(0));
        assert_eq!(closest_on_triangle([1.0, 1.0, 0.3], a, b, c).1, Feature::Edge(1));
        assert_eq!(closest_on_triangle([-1.0, 0.5, 0.0], a, b, c).1, Feature::Edge(2));
        let (q, f) = closest_on_triangle([0.2, 0.3, -2.0], a, b, c);
        assert_eq!(f, Feature::Face);
        assert!((q[0] - 0.2).abs() < 1e-15 && (q[1] - 0.3).abs() < 1e-15 && q[2] == 0.0);
        // A zero-area triangle (collinear corners) uses its sides.
        let (q, _) = closest_on_triangle([0.5, 1.0, 0.0], a, b, [2.0, 0.0, 0.0]);
        assert!((q[0] - 0.5).abs() < 1e-15 && q[1] == 0.0);
    }
}
