//! Optional capture of named intermediate tensors during a forward pass,
//! under the names of the golden reference files (`dino.layer0_out`,
//! `dense.stage1.knn_idx`, …), for parity tests and debugging.

use candle_core::Tensor;
use std::collections::BTreeMap;

/// Intermediate tensors by name; a disabled trace records nothing and costs
/// nothing.
#[derive(Debug, Default)]
pub struct Trace {
    enabled: bool,
    tensors: BTreeMap<String, Tensor>,
}

impl Trace {
    /// A trace that records nothing.
    pub fn off() -> Self {
        Trace::default()
    }

    /// A trace that records every named intermediate.
    pub fn on() -> Self {
        Trace { enabled: true, tensors: BTreeMap::new() }
    }

    /// Whether this trace records (a forward may then take the unfused
    /// path that has the named intermediates).
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Records `t` under `name` when enabled.
    pub fn put(&mut self, name: &str, t: &Tensor) {
        if self.enabled {
            self.tensors.insert(name.to_string(), t.clone());
        }
    }

    /// Records the tensor built by `f` under `name` when enabled.
    pub fn put_with(&mut self, name: &str, f: impl FnOnce() -> candle_core::Result<Tensor>) -> candle_core::Result<()> {
        if self.enabled {
            let t = f()?;
            self.tensors.insert(name.to_string(), t);
        }
        Ok(())
    }

    /// The recorded tensor `name`.
    pub fn get(&self, name: &str) -> Option<&Tensor> {
        self.tensors.get(name)
    }

    /// All recorded names.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.tensors.keys().map(|s| s.as_str())
    }
}
