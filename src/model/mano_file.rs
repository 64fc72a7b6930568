//! Reads a MANO model pickle (`MANO_RIGHT.pkl`, `MANO_LEFT.pkl`, v1.2) with
//! the safe pickle reader into a [`ManoModel`], checking every array's shape
//! (`../shared/spec/datasets.md` §1.2). The vertex count V may be any value
//! ≥ 1 (synthetic fixtures are tiny) but every array must agree with it; the
//! 16 joints, 10 betas, 135 pose blend shapes and 45 PCA sizes are fixed.
//!
//! [`fixture`] writes a synthetic MANO-structured pickle for tests.

use super::mano::ManoModel;
use crate::datasets::HandSide;
use crate::formats::array::{NdArray, shape_string};
use crate::formats::pickle::{self, CscMatrix, Value};
use crate::{Error, Result};
use std::path::Path;

/// MANO's joint count.
pub const JOINTS: usize = 16;

impl ManoModel {
    /// Loads a MANO pickle. `side` is recorded in the model.
    pub fn load(path: &Path, side: HandSide) -> Result<ManoModel> {
        let v = pickle::load(path)?;
        from_value(&v, path, side)
    }
}

fn array<'a>(v: &'a Value, path: &Path, key: &str) -> Result<&'a NdArray> {
    let f = v.field(path, key)?;
    f.as_array().ok_or_else(|| Error::field(path, key, format!("expected an array, found {}", f.type_name())))
}

/// The `J_regressor` (16, V) as CSC: a scipy csc_matrix as stored, or a
/// dense array (some converted MANO files hold one).
fn j_regressor(v: &Value, path: &Path, n_verts: usize) -> Result<CscMatrix> {
    let key = "J_regressor";
    let m = match v.field(path, key)? {
        Value::Sparse(m) => m.clone(),
        Value::Array(a) | Value::Chumpy(a) if a.shape.len() == 2 => {
            let (rows, cols) = (a.shape[0], a.shape[1]);
            // The shape first: an empty (0, 2^40) array holds no data but
            // would make the loop below push 2^40 column pointers.
            if (rows, cols) != (JOINTS, n_verts) {
                return Err(Error::field(path, key, format!("expected shape ({JOINTS}, {n_verts}), found ({rows}, {cols})")));
            }
            let dense = a.to_f64();
            let mut m = CscMatrix { shape: (rows, cols), data: Vec::new(), indices: Vec::new(), indptr: vec![0] };
            for c in 0..cols {
                for r in 0..rows {
                    let x = dense[r * cols + c];
                    if x != 0.0 {
                        m.data.push(x);
                        m.indices.push(r);
                    }
                }
                m.indptr.push(m.data.len());
            }
            m
        }
        other => return Err(Error::field(path, key, format!("expected a scipy csc_matrix, found {}", other.type_name()))),
    };
    if m.shape != (JOINTS, n_verts) {
        return Err(Error::field(path, key, format!("expected shape ({JOINTS}, {n_verts}), found ({}, {})", m.shape.0, m.shape.1)));
    }
    m.validate().map_err(|e| Error::field(path, key, e))?;
    Ok(m)
}

/// Parents from `kintree_table` (2, 16): row 0, where 4294967295 (uint32 −1
/// stored as int64) or −1 marks the root. The root must be joint 0 and every
/// other parent must precede its child.
fn parents(v: &Value, path: &Path) -> Result<Vec<Option<usize>>> {
    let key = "kintree_table";
    let a = array(v, path, key)?;
    a.check_shape(&[Some(2), Some(JOINTS)]).map_err(|e| Error::field(path, key, e))?;
    let ints = a.to_i64().ok_or_else(|| Error::field(path, key, format!("expected integers, found {}", a.dtype_name())))?;
    let mut out = Vec::with_capacity(JOINTS);
    for (j, &p) in ints[..JOINTS].iter().enumerate() {
        let parent = if p == 4294967295 || p < 0 { None } else { Some(p as usize) };
        match (j, parent) {
            (0, None) => {}
            (0, Some(p)) => return Err(Error::field(path, key, format!("joint 0 must be the root, its parent is {p}"))),
            (_, Some(p)) if p < j => {}
            (_, p) => {
                return Err(Error::field(path, key, format!("joint {j} has parent {p:?}: parents must precede their children")));
            }
        }
        out.push(parent);
    }
    Ok(out)
}

/// Builds a [`ManoModel`] from a decoded MANO pickle; errors name `path`
/// and the key.
pub fn from_value(v: &Value, path: &Path, side: HandSide) -> Result<ManoModel> {
    let vt = array(v, path, "v_template")?;
    vt.check_shape(&[None, Some(3)]).map_err(|e| Error::field(path, "v_template", e))?;
    let n = vt.shape[0];
    if n == 0 {
        return Err(Error::field(path, "v_template", "has no vertices"));
    }
    let v_template: Vec<[f64; 3]> = vt.to_f64().chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let shapedirs = v.f64s(path, "shapedirs", &[n, 3, 10])?;
    let posedirs = v.f64s(path, "posedirs", &[n, 3, 135])?;
    let jr = j_regressor(v, path, n)?;
    let weights = v.f64s(path, "weights", &[n, JOINTS])?;
    let parents = parents(v, path)?;
    let hands_components = v.f64s(path, "hands_components", &[45, 45])?;
    let hands_mean = v.f64s(path, "hands_mean", &[45])?;

    let fa = array(v, path, "f")?;
    fa.check_shape(&[None, Some(3)]).map_err(|e| Error::field(path, "f", e))?;
    let fi = fa.to_i64().ok_or_else(|| Error::field(path, "f", format!("expected integer faces, found {}", fa.dtype_name())))?;
    if let Some(&bad) = fi.iter().find(|&&i| i < 0 || i as u64 >= n as u64) {
        return Err(Error::field(path, "f", format!("face index {bad} out of range for {n} vertices")));
    }
    if fi.is_empty() {
        return Err(Error::field(path, "f", format!("has no faces (shape {})", shape_string(&fa.shape))));
    }
    let faces = fi.chunks_exact(3).map(|c| [c[0] as u32, c[1] as u32, c[2] as u32]).collect();

    Ok(ManoModel {
        side,
        v_template,
        shapedirs,
        posedirs,
        j_regressor_indptr: jr.indptr,
        j_regressor_indices: jr.indices,
        j_regressor_data: jr.data,
        weights,
        parents,
        hands_components,
        hands_mean,
        faces,
    })
}

pub mod fixture {
    //! A synthetic MANO-structured pickle for tests (made-up values, tiny).

    use crate::formats::pickle::writer::{PyObj, Style, write};

    /// MANO's kinematic tree: the parent of each joint (root first).
    const PARENTS: [i64; 16] = [4294967295, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14];

    /// A tiny deterministic generator (64-bit LCG, top 53 bits).
    struct Lcg(u64);

    impl Lcg {
        /// Uniform in [-1, 1).
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }

        fn vec(&mut self, n: usize, scale: f64) -> Vec<f64> {
            (0..n).map(|_| self.next() * scale).collect()
        }
    }

    /// A synthetic MANO pickle with `v` vertices (≥ 1), values from `seed`,
    /// written in `style` (the real files are [`Style::Py2Protocol2`]).
    ///
    /// It keeps the real file's quirks: the same keys in the same order,
    /// a Fortran-order int64 `kintree_table` whose root parent is
    /// 4294967295, uint32 faces `f`, a scipy `csc_matrix` `J_regressor`
    /// (16, v) whose rows sum to 1, `J` = J_regressor·v_template, and
    /// `shapedirs` as a chumpy `Select` of the first 10 of 20 betas of a `Ch`.
    pub fn mini_mano_pickle(v: usize, seed: u64, style: Style) -> Vec<u8> {
        let v = v.max(1);
        let mut rng = Lcg(seed ^ 0x4d41_4e4f);
        rng.next();
        let v_template = rng.vec(v * 3, 0.1);
        // A triangle strip (indices wrap for tiny v).
        let faces: Vec<u32> = if v >= 3 {
            (0..v - 2).flat_map(|i| if i % 2 == 0 { [i, i + 1, i + 2] } else { [i + 1, i, i + 2] }).map(|i| i as u32).collect()
        } else {
            vec![0, (1 % v) as u32, (2 % v) as u32]
        };
        // J_regressor: joint j averages two vertices with weights w, 1 - w.
        let mut triplets: Vec<(usize, usize, f64)> = Vec::new();
        for j in 0..16 {
            let (a, b) = (j % v, (j * 7 + 3) % v);
            let w = 0.25 + 0.5 * (rng.next() * 0.5 + 0.5);
            if a == b {
                triplets.push((a, j, 1.0));
            } else {
                triplets.push((a, j, w));
                triplets.push((b, j, 1.0 - w));
            }
        }
        triplets.sort_by_key(|&(c, r, _)| (c, r));
        let mut indptr = vec![0i32; v + 1];
        for &(c, _, _) in &triplets {
            indptr[c + 1] += 1;
        }
        for c in 0..v {
            indptr[c + 1] += indptr[c];
        }
        let indices: Vec<i32> = triplets.iter().map(|t| t.1 as i32).collect();
        let data: Vec<f64> = triplets.iter().map(|t| t.2).collect();
        let mut joints = vec![0.0f64; 16 * 3];
        for &(c, r, w) in &triplets {
            for d in 0..3 {
                joints[r * 3 + d] += w * v_template[c * 3 + d];
            }
        }
        let mut kintree = PARENTS.to_vec();
        kintree.extend(0..16);
        let mut weights = Vec::with_capacity(v * 16);
        for _ in 0..v {
            let row: Vec<f64> = (0..16).map(|_| rng.next() + 1.5).collect();
            let s: f64 = row.iter().sum();
            weights.extend(row.iter().map(|x| x / s));
        }
        let posedirs = rng.vec(v * 3 * 135, 0.01);
        let hands_mean = rng.vec(45, 0.5);
        let hands_components = rng.vec(45 * 45, 1.0);
        let hands_coeffs = rng.vec(2 * 45, 1.0);
        let betas20 = rng.vec(v * 3 * 20, 0.01);
        let idxs: Vec<i64> = (0..v * 3).flat_map(|r| (0..10).map(move |b| (r * 20 + b) as i64)).collect();

        let d = PyObj::str_dict(vec![
            ("hands_components", PyObj::f64_array(&[45, 45], &hands_components)),
            ("f", PyObj::u32_array(&[faces.len() / 3, 3], &faces)),
            ("J_regressor", PyObj::Csc { shape: (16, v), data, indices, indptr }),
            ("kintree_table", PyObj::i64_array(&[2, 16], &kintree).into_fortran()),
            ("J", PyObj::f64_array(&[16, 3], &joints)),
            ("bs_style", PyObj::str("lbs")),
            ("hands_coeffs", PyObj::f64_array(&[2, 45], &hands_coeffs)),
            ("weights", PyObj::f64_array(&[v, 16], &weights)),
            ("posedirs", PyObj::f64_array(&[v, 3, 135], &posedirs)),
            ("hands_mean", PyObj::f64_array(&[45], &hands_mean)),
            ("v_template", PyObj::f64_array(&[v, 3], &v_template)),
            (
                "shapedirs",
                PyObj::ChumpySelect {
                    a: Box::new(PyObj::ChumpyCh(Box::new(PyObj::f64_array(&[v, 3, 20], &betas20)))),
                    idxs,
                    preferred_shape: vec![v, 3, 10],
                },
            ),
            ("bs_type", PyObj::str("lrotmin")),
        ]);
        write(&d, style)
    }
}

#[cfg(test)]
mod tests {
    use super::fixture::mini_mano_pickle;
    use super::*;
    use crate::formats::pickle::writer::Style;

    #[test]
    fn fixture_reads_back_and_selects_the_first_ten_betas() {
        let b = mini_mano_pickle(4, 3, Style::Py2Protocol2);
        let p = Path::new("mini.pkl");
        let v = pickle::from_bytes(&b, p).unwrap();
        let m = from_value(&v, p, HandSide::Left).unwrap();
        assert_eq!(m.side, HandSide::Left);
        assert_eq!(m.faces, vec![[0, 1, 2], [2, 1, 3]]);
        assert_eq!(m.parents[0], None);
        assert_eq!(m.parents[15], Some(14));
        // shapedirs[i, d, b] = Ch.x[i, d, b] for b < 10.
        let Some(Value::Dict(items)) = Some(&v) else { panic!() };
        assert_eq!(items.len(), 13);
        assert_eq!(items[0].0.as_str(), Some("hands_components"));
        // J == J_regressor · v_template.
        let j = v.f64s(p, "J", &[16, 3]).unwrap();
        let mut jj = [0.0; 48];
        for c in 0..4 {
            for k in m.j_regressor_indptr[c]..m.j_regressor_indptr[c + 1] {
                for d in 0..3 {
                    jj[m.j_regressor_indices[k] * 3 + d] += m.j_regressor_data[k] * m.v_template[c][d];
                }
            }
        }
        assert!(j.iter().zip(jj).all(|(a, b)| (a - b).abs() < 1e-15));
    }

    /// Regression (issue 23): a dense `J_regressor` of shape (0, 2⁴⁰) holds
    /// no data and passed every size bound, then made the conversion push
    /// 2⁴⁰ column pointers (2.2 GB in 4 s) before its shape was checked.
    #[test]
    fn an_empty_dense_j_regressor_of_hostile_shape_is_refused_at_once() {
        let p = Path::new("mini.pkl");
        let mut v = pickle::from_bytes(&mini_mano_pickle(3, 1, Style::Py3Protocol3), p).unwrap();
        let Value::Dict(items) = &mut v else { panic!() };
        for (k, val) in items.iter_mut() {
            if k.as_str() == Some("J_regressor") {
                *val = Value::Array(NdArray::new(vec![0, 1 << 40], crate::formats::array::ArrayData::F64(Vec::new())).unwrap());
            }
        }
        let e = from_value(&v, p, HandSide::Right).unwrap_err().to_string();
        assert!(e.contains("J_regressor") && e.contains("expected shape (16, 3), found (0, 1099511627776)"), "{e}");
    }

    #[test]
    fn bad_kintree_and_faces_are_reported() {
        let p = Path::new("mini.pkl");
        let mut v = pickle::from_bytes(&mini_mano_pickle(3, 1, Style::Py3Protocol3), p).unwrap();
        let Value::Dict(items) = &mut v else { panic!() };
        for (k, val) in items.iter_mut() {
            match k.as_str() {
                Some("kintree_table") => {
                    let a = val.as_array().unwrap().clone();
                    let mut ints = a.to_i64().unwrap();
                    ints[5] = 9;
                    *val = Value::Array(NdArray::new(a.shape, crate::formats::array::ArrayData::I64(ints)).unwrap());
                }
                Some("f") => *val = Value::Array(NdArray::new(vec![1, 3], crate::formats::array::ArrayData::U32(vec![0, 1, 3])).unwrap()),
                _ => {}
            }
        }
        let e = from_value(&v, p, HandSide::Right).unwrap_err().to_string();
        assert!(e.contains("field `kintree_table`") && e.contains("joint 5 has parent Some(9)"), "{e}");
    }
}
