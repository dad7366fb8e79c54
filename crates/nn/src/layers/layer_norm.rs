//! Layer normalisation layer.

use crate::{ParamId, ParamStore, Tensor, Var};

/// Configuration of a [`LayerNorm`].
#[derive(Clone, Copy, Debug)]
pub struct LayerNormConfig {
    /// Size of the normalised (last) axis.
    pub d: usize,
    /// Added to the variance. Default 1e-5 (PyTorch); DreamerV3 uses 1e-3.
    pub eps: f32,
    /// Whether to learn a scale (init 1) and shift (init 0). Default true.
    pub affine: bool,
}

impl LayerNormConfig {
    /// Layer norm over `d` features with learnt scale and shift.
    pub fn new(d: usize) -> Self {
        LayerNormConfig {
            d,
            eps: 1e-5,
            affine: true,
        }
    }

    /// Registers `{name}/weight` and `{name}/bias` when affine.
    ///
    /// # Panics
    /// If a name is already in the store.
    #[track_caller]
    pub fn init(&self, store: &mut ParamStore, name: &str) -> LayerNorm {
        let params = self.affine.then(|| {
            (
                store.add(format!("{name}/weight"), Tensor::ones([self.d])),
                store.add(format!("{name}/bias"), Tensor::zeros([self.d])),
            )
        });
        LayerNorm {
            params,
            eps: self.eps,
        }
    }
}

/// Layer normalisation over the last axis.
#[derive(Clone, Debug)]
pub struct LayerNorm {
    /// Scale and shift, `[d]` each.
    pub params: Option<(ParamId, ParamId)>,
    /// Added to the variance.
    pub eps: f32,
}

impl LayerNorm {
    /// Normalises.
    ///
    /// # Shapes
    /// `x: [.., d]` → `[.., d]`.
    ///
    /// # Panics
    /// If the last axis is not `d`.
    #[track_caller]
    pub fn forward<'t>(&self, x: Var<'t>) -> Var<'t> {
        let t = x.tape();
        x.layer_norm(self.params.map(|(g, b)| (t.param(g), t.param(b))), self.eps)
    }
}
