//! Closed triangle meshes of simple solids (surfaces of revolution, torus),
//! used by the synthetic benchmark, the built-in predictors and the tests.
//! Every mesh is closed and wound counter-clockwise seen from outside
//! (positive signed volume).

use super::mesh::TriMesh;
use std::f64::consts::{PI, TAU};

/// A closed surface of revolution about the z axis. `profile` lists
/// (z, radius) from the bottom pole to the top pole; both ends must have
/// radius 0 (they become single pole vertices). `phase` rotates the rings.
pub fn revolve(profile: &[(f64, f64)], segments: usize, phase: f64) -> TriMesh {
    assert!(profile.len() >= 3 && segments >= 3);
    let rings = &profile[1..profile.len() - 1];
    let mut m = TriMesh::default();
    m.vertices.push([0.0, 0.0, profile[0].0]);
    for &(z, r) in rings {
        for j in 0..segments {
            let phi = phase + TAU * j as f64 / segments as f64;
            m.vertices.push([r * phi.cos(), r * phi.sin(), z]);
        }
    }
    m.vertices.push([0.0, 0.0, profile[profile.len() - 1].0]);
    let top = (m.vertices.len() - 1) as u32;
    let at = |k: usize, j: usize| (1 + k * segments + j % segments) as u32;
    for j in 0..segments {
        m.faces.push([0, at(0, j + 1), at(0, j)]);
    }
    for k in 0..rings.len() - 1 {
        for j in 0..segments {
            let (a, b, c, d) = (at(k, j), at(k, j + 1), at(k + 1, j + 1), at(k + 1, j));
            m.faces.push([a, b, c]);
            m.faces.push([a, c, d]);
        }
    }
    let last = rings.len() - 1;
    for j in 0..segments {
        m.faces.push([at(last, j), at(last, j + 1), top]);
    }
    m
}

/// A UV sphere of radius `r` with `rings` vertex rings.
pub fn sphere(r: f64, rings: usize, segments: usize) -> TriMesh {
    let profile: Vec<(f64, f64)> = (0..rings + 2)
        .map(|k| {
            let theta = PI * (1.0 - k as f64 / (rings + 1) as f64);
            (r * theta.cos(), if k == 0 || k == rings + 1 { 0.0 } else { r * theta.sin() })
        })
        .collect();
    revolve(&profile, segments, 0.0)
}

/// A closed cylinder of radius `r` and height `h`, centred at the origin.
pub fn cylinder(r: f64, h: f64, segments: usize) -> TriMesh {
    // Intermediate rings keep the side faces from being long slivers.
    let mut profile = vec![(-h / 2.0, 0.0)];
    for k in 0..=8 {
        profile.push((-h / 2.0 + h * k as f64 / 8.0, r));
    }
    profile.push((h / 2.0, 0.0));
    revolve(&profile, segments, 0.0)
}

/// A cone of base radius `r` and height `h`, centred at half height.
pub fn cone(r: f64, h: f64, segments: usize) -> TriMesh {
    let mut profile = vec![(-h / 2.0, 0.0)];
    for k in 0..8 {
        let t = k as f64 / 8.0;
        profile.push((-h / 2.0 + h * t, r * (1.0 - t)));
    }
    profile.push((h / 2.0, 0.0));
    revolve(&profile, segments, 0.0)
}

/// A capsule: a cylinder of radius `r` and length `len` (between the
/// hemisphere centres) with hemispherical ends; `cap_rings` rings per cap.
pub fn capsule(r: f64, len: f64, cap_rings: usize, body_rings: usize, segments: usize) -> TriMesh {
    let mut profile = vec![(-len / 2.0 - r, 0.0)];
    for k in 1..=cap_rings {
        let a = PI / 2.0 * (1.0 - k as f64 / cap_rings as f64);
        profile.push((-len / 2.0 - r * a.sin(), r * a.cos()));
    }
    for k in 1..body_rings.max(2) - 1 {
        profile.push((-len / 2.0 + len * k as f64 / (body_rings.max(2) - 1) as f64, r));
    }
    for k in 0..cap_rings {
        let a = PI / 2.0 * k as f64 / cap_rings as f64;
        profile.push((len / 2.0 + r * a.sin(), r * a.cos()));
    }
    profile.push((len / 2.0 + r, 0.0));
    revolve(&profile, segments, 0.0)
}

/// An axis-aligned box with edge lengths `size`, centred at the origin
/// (a four-sided prism of revolution, scaled).
pub fn cuboid(size: [f64; 3]) -> TriMesh {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let mut profile = vec![(-0.5, 0.0)];
    for k in 0..=8 {
        profile.push((-0.5 + k as f64 / 8.0, h));
    }
    profile.push((0.5, 0.0));
    let mut m = revolve(&profile, 4, PI / 4.0);
    // Subdivide the caps' fans is unnecessary: sampling is area-weighted.
    for v in &mut m.vertices {
        v[0] *= size[0];
        v[1] *= size[1];
        v[2] *= size[2];
    }
    m
}

/// A torus about the z axis: main radius `big_r`, tube radius `r`.
pub fn torus(big_r: f64, r: f64, nu: usize, nv: usize) -> TriMesh {
    let mut m = TriMesh::default();
    for i in 0..nu {
        let u = TAU * i as f64 / nu as f64;
        for j in 0..nv {
            let v = TAU * j as f64 / nv as f64;
            let rho = big_r + r * v.cos();
            m.vertices.push([rho * u.cos(), rho * u.sin(), r * v.sin()]);
        }
    }
    let at = |i: usize, j: usize| ((i % nu) * nv + j % nv) as u32;
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            m.faces.push([a, b, c]);
            m.faces.push([a, c, d]);
        }
    }
    orient_outward(&mut m);
    m
}

/// Flips every face when the signed volume is negative.
pub fn orient_outward(m: &mut TriMesh) {
    if m.signed_volume() < 0.0 {
        for f in &mut m.faces {
            f.swap(1, 2);
        }
    }
}

/// Scales a mesh per axis about the origin.
pub fn scaled(mut m: TriMesh, s: [f64; 3]) -> TriMesh {
    for v in &mut m.vertices {
        for k in 0..3 {
            v[k] *= s[k];
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// Closed and consistently oriented: every directed edge appears once and
    /// its reverse once.
    fn assert_closed_oriented(m: &TriMesh) {
        let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
        for f in &m.faces {
            for k in 0..3 {
                *edges.entry((f[k], f[(k + 1) % 3])).or_default() += 1;
            }
        }
        for (&(a, b), &n) in &edges {
            assert_eq!(n, 1, "edge {a}->{b} used {n} times");
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}->{b} has no twin");
        }
        assert!(m.signed_volume() > 0.0);
    }

    #[test]
    fn solids_are_closed_with_the_right_volume() {
        let s = sphere(0.05, 40, 64);
        assert_closed_oriented(&s);
        let want = 4.0 / 3.0 * PI * 0.05f64.powi(3);
        assert!((s.signed_volume() - want).abs() / want < 0.01);
        let c = cylinder(0.03, 0.1, 64);
        assert_closed_oriented(&c);
        let want = PI * 0.03f64.powi(2) * 0.1;
        assert!((c.signed_volume() - want).abs() / want < 0.01);
        let b = cuboid([0.02, 0.04, 0.06]);
        assert_closed_oriented(&b);
        assert!((b.signed_volume() - 0.02 * 0.04 * 0.06).abs() < 1e-12);
        assert!((b.surface_area() - 2.0 * (0.02 * 0.04 + 0.02 * 0.06 + 0.04 * 0.06)).abs() < 1e-12);
        let t = torus(0.04, 0.01, 64, 32);
        assert_closed_oriented(&t);
        assert_closed_oriented(&capsule(0.01, 0.05, 4, 6, 16));
        assert_closed_oriented(&cone(0.03, 0.06, 32));
    }
}
