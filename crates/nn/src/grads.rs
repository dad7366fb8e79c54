//! The gradients a backward pass returns.

use crate::{ParamId, Tensor, Var};

/// Gradients produced by [`crate::Tape::backward`], owned and independent of the tape.
#[derive(Clone, Debug, Default)]
pub struct Grads {
    pub(crate) params: Vec<Option<Tensor>>,
    pub(crate) leaves: Vec<(usize, Tensor)>,
}

impl Grads {
    /// The gradient of a parameter, if the loss depends on it.
    pub fn param(&self, id: ParamId) -> Option<&Tensor> {
        self.params.get(id.0).and_then(Option::as_ref)
    }

    /// Mutable access to a parameter gradient (for clipping).
    pub fn param_mut(&mut self, id: ParamId) -> Option<&mut Tensor> {
        self.params.get_mut(id.0).and_then(Option::as_mut)
    }

    /// The gradient with respect to a leaf created by [`crate::Tape::leaf`].
    pub fn wrt(&self, leaf: Var<'_>) -> Option<&Tensor> {
        self.leaves
            .iter()
            .find(|(i, _)| *i == leaf.id())
            .map(|(_, g)| g)
    }

    /// Number of parameters that received a gradient.
    pub fn n_params_with_grad(&self) -> usize {
        self.params.iter().filter(|g| g.is_some()).count()
    }
}
