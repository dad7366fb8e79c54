//! The reverse sweep: gradients flow from the loss back through the recorded ops, accumulated
//! per node as [`GradPart`]s and summed when the sweep reaches the node.

use std::time::Instant;

use super::{Kind, Node, Tape, Var};
use crate::grad_part::{GradAcc, GradPart};
use crate::grads::Grads;
use crate::{NnError, ParamId, Result, Tensor};

impl Tape<'_> {
    #[track_caller]
    pub(super) fn run_backward(
        &self,
        loss: Var<'_>,
        free: bool,
        only: Option<&[ParamId]>,
    ) -> Result<Grads> {
        let mut nodes = self.nodes.borrow_mut();
        let root = loss.id;
        // With `only`: whether each node depends on a wanted parameter (or a leaf); gradients
        // flow only into those.
        let relevant: Option<Vec<bool>> = only.map(|ids| {
            let mut want = vec![false; self.store.len()];
            for id in ids {
                want[id.0] = true;
            }
            let mut rel = vec![false; root + 1];
            for i in 0..=root {
                let n = &nodes[i];
                rel[i] = n.requires_grad
                    && match n.kind {
                        Kind::Param(p) => want[p.0],
                        Kind::Leaf => true,
                        Kind::Const => false,
                        Kind::Op => n.inputs.iter().any(|&j| rel[j]),
                    };
            }
            rel
        });
        let needs_grad =
            |i: usize, n: &Node| n.requires_grad && relevant.as_ref().is_none_or(|r| r[i]);
        let lv = nodes[root].value.as_ref().expect("loss value freed");
        assert_eq!(
            lv.numel(),
            1,
            "backward: loss must have one element, got shape {:?}",
            lv.shape()
        );
        let mut grads: Vec<Option<GradAcc>> = (0..=root).map(|_| None).collect();
        let mut out = Grads {
            params: vec![None; self.store.len()],
            leaves: Vec::new(),
        };
        if needs_grad(root, &nodes[root]) {
            let mut acc = GradAcc::default();
            acc.add(
                GradPart::Dense(Tensor::full(lv.shape(), 1.0)),
                "loss",
                0,
                lv.shape(),
                None,
            );
            grads[root] = Some(acc);
        }
        let mut pending_params = Vec::new();
        // With two or more threads the sweep runs inside a rayon scope, so that groups of a
        // recurrent weight's outer-product gradients are summed on another thread while the
        // sweep goes on (see `GradAcc::add`); the scope ends when they are all done.
        let mut sweep = |spawner: Option<&rayon::Scope<'_>>| -> Result<()> {
            for id in (0..=root).rev() {
                let Some(acc) = grads[id].take() else {
                    if free && nodes[id].kind == Kind::Op {
                        nodes[id].op = None;
                        nodes[id].value = None;
                    }
                    continue;
                };
                let shape = nodes[id].value.as_ref().expect("node value").shape();
                if let Kind::Param(p) = nodes[id].kind {
                    // Nothing downstream needs a parameter's gradient: its products are summed
                    // after the sweep, several parameters at once.
                    pending_params.push((p, acc, shape));
                    continue;
                }
                let g = acc.finish(shape, None);
                match nodes[id].kind {
                    Kind::Leaf => out.leaves.push((id, g)),
                    // Parameters went to `pending_params` above.
                    Kind::Param(_) | Kind::Const => {}
                    Kind::Op => {
                        let node = &nodes[id];
                        let op = node.op.as_ref().expect("recorded op");
                        let needs: Vec<bool> = node
                            .inputs
                            .iter()
                            .map(|&i| needs_grad(i, &nodes[i]))
                            .collect();
                        let in_vals: Vec<&Tensor> = node
                            .inputs
                            .iter()
                            .map(|&i| nodes[i].value.as_ref().expect("input value freed"))
                            .collect();
                        let out_val = node.value.as_ref().expect("output value freed");
                        let t0 = self.profile.borrow().is_some().then(Instant::now);
                        let in_grads = op.backward_parts(&in_vals, out_val, &g, &needs);
                        self.record_time(op.name(), false, t0);
                        assert_eq!(
                            in_grads.len(),
                            node.inputs.len(),
                            "op `{}` returned {} gradients for {} inputs",
                            op.name(),
                            in_grads.len(),
                            node.inputs.len()
                        );
                        let inputs = node.inputs.clone();
                        let name = op.name();
                        for (k, (gi, &i)) in in_grads.into_iter().zip(inputs.iter()).enumerate() {
                            let Some(gi) = gi else { continue };
                            if !needs[k] {
                                continue;
                            }
                            let want = nodes[i].value.as_ref().expect("input value").shape();
                            // Only parameters sum their groups on other threads: they are
                            // finished after the scope, which waits for those sums while helping
                            // with them. A node finished inside the sweep would have to block on
                            // a sum that might sit in this thread's own queue.
                            let param_spawner =
                                spawner.filter(|_| matches!(nodes[i].kind, Kind::Param(_)));
                            if self.nan_check.get() && gi.tensors().iter().any(|t| !t.all_finite())
                            {
                                return Err(NnError::NonFiniteGradient {
                                    op: name,
                                    input: k,
                                    shape: want.dims().to_vec(),
                                });
                            }
                            grads[i].get_or_insert_with(GradAcc::default).add(
                                gi,
                                name,
                                k,
                                want,
                                param_spawner,
                            );
                        }
                        if free {
                            nodes[id].op = None;
                            nodes[id].value = None;
                        }
                    }
                }
            }
            Ok(())
        };
        if crate::threads::threads() >= 2 && rayon::current_num_threads() >= 2 {
            rayon::in_place_scope(|scope| sweep(Some(scope)))?;
        } else {
            sweep(None)?;
        }
        for (p, g) in GradAcc::finish_all(pending_params) {
            out.params[p.0] = Some(g);
        }
        if free {
            nodes.clear();
            self.transposed.borrow_mut().clear();
            self.param_nodes
                .borrow_mut()
                .iter_mut()
                .for_each(|p| *p = None);
        }
        Ok(out)
    }
}
