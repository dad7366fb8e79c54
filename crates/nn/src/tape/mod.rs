//! The autodiff tape: a graph recorded during the forward pass and walked backwards once.
//!
//! A [`Tape`] borrows the [`ParamStore`] for one step. Every op appends a node holding its output
//! value and, when a gradient may flow through it, the boxed [`Op`] that knows its derivative. Node
//! ids grow in creation order, which is a topological order, so backward is one reverse sweep.

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;
use std::time::Instant;

mod backward;

use crate::grad_part::GradPart;
use crate::grads::Grads;
use crate::{ParamId, ParamStore, Result, Shape, Tensor};

/// A differentiable operation. Implement it to add a fused op outside this crate and run it with
/// [`Tape::apply`] or [`Var::apply`].
///
/// ```
/// use nn::{tape, Op, Tensor};
///
/// /// `y = x³`, with `dy/dx = 3x²`.
/// struct Cube;
///
/// impl Op for Cube {
///     fn name(&self) -> &'static str {
///         "cube"
///     }
///     fn forward(&mut self, x: &[&Tensor]) -> Tensor {
///         x[0].map(|v| v * v * v)
///     }
///     fn backward(&self, x: &[&Tensor], _y: &Tensor, g: &Tensor, _needs: &[bool]) -> Vec<Option<Tensor>> {
///         vec![Some(x[0].zip_map(g, |x, g| 3.0 * x * x * g))]
///     }
/// }
///
/// let t = tape();
/// let x = t.leaf(Tensor::from_vec(vec![2.0], [1]));
/// let y = x.apply(Cube, &[]).sum();
/// let grads = t.backward(y).unwrap();
/// assert_eq!(grads.wrt(x).unwrap().data(), &[12.0]);
/// // The same check the crate runs on its own ops:
/// nn::gradcheck::assert_grads(&[Tensor::from_vec(vec![0.5, -1.0], [2])], |v| v[0].apply(Cube, &[]));
/// ```
pub trait Op: 'static {
    /// A short name used in error messages.
    fn name(&self) -> &'static str;

    /// Computes the output from the input values. It may store whatever the backward pass needs
    /// (indices, statistics) in `self`.
    fn forward(&mut self, inputs: &[&Tensor]) -> Tensor;

    /// Given the inputs, the output and the gradient of the loss with respect to the output,
    /// returns one gradient per input, with that input's shape. Entries for inputs whose
    /// `needs_grad` is false may be `None` and are ignored.
    fn backward(
        &self,
        inputs: &[&Tensor],
        output: &Tensor,
        grad_out: &Tensor,
        needs_grad: &[bool],
    ) -> Vec<Option<Tensor>>;

    /// [`Op::backward`] with each gradient in whichever [`GradPart`] form is cheapest to produce;
    /// the tape calls this one. The default wraps `backward`'s dense gradients. Ops whose weight
    /// gradient is an outer product (`Gᵀ·x`) return it as [`GradPart::Outer`] so that the tape can
    /// sum all the steps of a recurrent loop with one GEMM; such ops implement `backward` with
    /// [`GradPart::into_dense_all`].
    fn backward_parts(
        &self,
        inputs: &[&Tensor],
        output: &Tensor,
        grad_out: &Tensor,
        needs_grad: &[bool],
    ) -> Vec<Option<GradPart>> {
        self.backward(inputs, output, grad_out, needs_grad)
            .into_iter()
            .map(|g| g.map(GradPart::Dense))
            .collect()
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Const,
    Leaf,
    Param(ParamId),
    Op,
}

struct Node {
    value: Option<Tensor>,
    op: Option<Box<dyn Op>>,
    inputs: Vec<usize>,
    requires_grad: bool,
    kind: Kind,
}

/// Records the operations of one forward pass. See the crate docs for an example.
pub struct Tape<'s> {
    store: &'s ParamStore,
    nodes: RefCell<Vec<Node>>,
    param_nodes: RefCell<Vec<Option<usize>>>,
    grad_enabled: Cell<bool>,
    nan_check: Cell<bool>,
    profile: RefCell<Option<BTreeMap<&'static str, OpTime>>>,
    // Transposed values of 2-D nodes, by node id (see `Tape::transposed`).
    transposed: RefCell<BTreeMap<usize, Tensor>>,
}

/// Time spent in one kind of op, collected when [`Tape::set_profiling`] is on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OpTime {
    /// Number of forward calls.
    pub calls: usize,
    /// Seconds in forward.
    pub forward_s: f64,
    /// Seconds in backward.
    pub backward_s: f64,
}

static EMPTY_STORE: ParamStore = ParamStore::new();

/// A value on a tape. It is `Copy`; ops on it append nodes to the tape it came from.
#[derive(Clone, Copy)]
pub struct Var<'t> {
    tape: &'t Tape<'t>,
    id: usize,
}

impl<'s> Tape<'s> {
    /// A tape reading parameters from `store`.
    pub fn new(store: &'s ParamStore) -> Self {
        Tape {
            store,
            nodes: RefCell::new(Vec::with_capacity(256)),
            param_nodes: RefCell::new(vec![None; store.len()]),
            grad_enabled: Cell::new(true),
            nan_check: Cell::new(false),
            profile: RefCell::new(None),
            transposed: RefCell::new(BTreeMap::new()),
        }
    }

    /// A tape on which nothing records gradients: for acting and evaluation.
    pub fn inference(store: &'s ParamStore) -> Self {
        let t = Self::new(store);
        t.grad_enabled.set(false);
        t
    }

    /// The parameter store the tape reads from.
    pub fn store(&self) -> &'s ParamStore {
        self.store
    }

    /// Turns gradient recording on or off for ops created from now on.
    pub fn set_grad_enabled(&self, on: bool) {
        self.grad_enabled.set(on);
    }

    /// Runs `f` with gradient recording off, restoring the previous setting afterwards.
    pub fn no_grad<R>(&self, f: impl FnOnce() -> R) -> R {
        let old = self.grad_enabled.replace(false);
        let r = f();
        self.grad_enabled.set(old);
        r
    }

    /// When on, backward checks every gradient it produces and returns
    /// [`NnError::NonFiniteGradient`] naming the op at the first NaN or infinity.
    pub fn set_nan_check(&self, on: bool) {
        self.nan_check.set(on);
    }

    /// Starts or stops timing every op's forward and backward by op name (wall-clock).
    pub fn set_profiling(&self, on: bool) {
        *self.profile.borrow_mut() = on.then(BTreeMap::new);
    }

    /// The per-op times collected since profiling was turned on, by op name.
    pub fn profile(&self) -> BTreeMap<&'static str, OpTime> {
        self.profile.borrow().clone().unwrap_or_default()
    }

    fn record_time(&self, name: &'static str, forward: bool, since: Option<Instant>) {
        let Some(t0) = since else { return };
        let dt = t0.elapsed().as_secs_f64();
        if let Some(p) = self.profile.borrow_mut().as_mut() {
            let e = p.entry(name).or_default();
            if forward {
                e.calls += 1;
                e.forward_s += dt;
            } else {
                e.backward_s += dt;
            }
        }
    }

    /// The value of the 2-D node `v`, transposed, computed once per node: a weight that many small
    /// products use (the steps of a recurrent loop) is transposed once so that every product reads
    /// it in the layout faer's kernels take without repacking. Node values never change, so the
    /// copy stays valid for the tape's life.
    ///
    /// # Panics
    /// If `v` is not 2-D.
    #[track_caller]
    pub fn transposed(&self, v: Var<'_>) -> Tensor {
        if let Some(t) = self.transposed.borrow().get(&v.id) {
            return t.clone();
        }
        let x = self.value_of(v.id);
        let d = x.dims();
        assert_eq!(
            d.len(),
            2,
            "transposed: node of shape {:?} is not 2-D",
            x.shape()
        );
        let t = Tensor::from_vec(
            crate::ops::transpose::transpose_data(x.data(), 1, d[0], d[1]),
            [d[1], d[0]],
        );
        self.transposed.borrow_mut().insert(v.id, t.clone());
        t
    }

    /// Number of nodes recorded so far.
    pub fn len(&self) -> usize {
        self.nodes.borrow().len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn push(
        &self,
        value: Tensor,
        op: Option<Box<dyn Op>>,
        inputs: Vec<usize>,
        requires_grad: bool,
        kind: Kind,
    ) -> usize {
        let mut nodes = self.nodes.borrow_mut();
        nodes.push(Node {
            value: Some(value),
            op,
            inputs,
            requires_grad,
            kind,
        });
        nodes.len() - 1
    }

    /// A constant input: no gradient flows into it.
    pub fn constant(&self, value: Tensor) -> Var<'_> {
        let id = self.push(value, None, Vec::new(), false, Kind::Const);
        Var {
            tape: self.cast(),
            id,
        }
    }

    /// An input whose gradient backward reports (see [`Grads::wrt`]).
    pub fn leaf(&self, value: Tensor) -> Var<'_> {
        let rg = self.grad_enabled.get();
        let id = self.push(value, None, Vec::new(), rg, Kind::Leaf);
        Var {
            tape: self.cast(),
            id,
        }
    }

    /// The parameter `id` of the store. Repeated calls return the same node.
    pub fn param(&self, id: ParamId) -> Var<'_> {
        if let Some(n) = self.param_nodes.borrow()[id.0] {
            return Var {
                tape: self.cast(),
                id: n,
            };
        }
        let rg = self.grad_enabled.get();
        let n = self.push(
            self.store.get(id).clone(),
            None,
            Vec::new(),
            rg,
            Kind::Param(id),
        );
        self.param_nodes.borrow_mut()[id.0] = Some(n);
        Var {
            tape: self.cast(),
            id: n,
        }
    }

    // Tape<'s> is covariant in 's, so a `&'t Tape<'s>` is a `&'t Tape<'t>`.
    fn cast<'t>(&'t self) -> &'t Tape<'t> {
        self
    }

    fn value_of(&self, id: usize) -> Tensor {
        match &self.nodes.borrow()[id].value {
            Some(v) => v.clone(),
            None => panic!("value of node {id} was freed by Tape::backward; read values before backward or use backward_retain"),
        }
    }

    /// Applies `op` to `inputs` and records it.
    ///
    /// # Panics
    /// If an input belongs to another tape, or whatever `op.forward` panics on (shape checks).
    #[track_caller]
    pub fn apply<'t>(&'t self, mut op: impl Op, inputs: &[Var<'t>]) -> Var<'t> {
        let mut rg = false;
        let mut vals = Vec::with_capacity(inputs.len());
        {
            let nodes = self.nodes.borrow();
            for v in inputs {
                assert!(
                    std::ptr::eq(v.tape, self.cast()),
                    "op `{}`: input from another tape",
                    op.name()
                );
                let n = &nodes[v.id];
                rg |= n.requires_grad;
                vals.push(n.value.clone().expect("input value freed by backward"));
            }
        }
        let refs: Vec<&Tensor> = vals.iter().collect();
        let t0 = self.profile.borrow().is_some().then(Instant::now);
        let out = op.forward(&refs);
        self.record_time(op.name(), true, t0);
        rg &= self.grad_enabled.get();
        let (boxed, ids): (Option<Box<dyn Op>>, Vec<usize>) = if rg {
            (Some(Box::new(op)), inputs.iter().map(|v| v.id).collect())
        } else {
            (None, Vec::new())
        };
        let id = self.push(out, boxed, ids, rg, Kind::Op);
        Var {
            tape: self.cast(),
            id,
        }
    }

    /// Computes the gradients of the scalar `loss` with respect to every parameter and leaf that
    /// it depends on, freeing node values and op state as it goes; the tape is spent afterwards.
    ///
    /// # Errors
    /// [`NnError::NonFiniteGradient`] when the NaN check is on and an op produced a non-finite
    /// gradient.
    ///
    /// # Panics
    /// If `loss` has more than one element.
    #[track_caller]
    pub fn backward(&self, loss: Var<'_>) -> Result<Grads> {
        self.run_backward(loss, true, None)
    }

    /// Like [`Tape::backward`] but only for the parameters `params` (and leaves): gradients are
    /// propagated only into nodes that depend on one of them, so e.g. an actor loss that flows
    /// through a world model does not compute the world model's weight gradients.
    ///
    /// # Errors
    /// As [`Tape::backward`].
    ///
    /// # Panics
    /// As [`Tape::backward`].
    #[track_caller]
    pub fn backward_for(&self, loss: Var<'_>, params: &[ParamId]) -> Result<Grads> {
        self.run_backward(loss, true, Some(params))
    }

    /// [`Tape::backward_for`] that keeps the graph, as [`Tape::backward_retain`].
    ///
    /// # Errors
    /// As [`Tape::backward`].
    ///
    /// # Panics
    /// As [`Tape::backward`].
    #[track_caller]
    pub fn backward_retain_for(&self, loss: Var<'_>, params: &[ParamId]) -> Result<Grads> {
        self.run_backward(loss, false, Some(params))
    }

    /// Like [`Tape::backward`] but keeps the graph, so that a second loss on the same graph can be
    /// differentiated (e.g. actor and critic losses sharing an imagined rollout).
    ///
    /// # Errors
    /// As [`Tape::backward`].
    ///
    /// # Panics
    /// As [`Tape::backward`].
    #[track_caller]
    pub fn backward_retain(&self, loss: Var<'_>) -> Result<Grads> {
        self.run_backward(loss, false, None)
    }
}

impl<'t> Var<'t> {
    /// The tape this value lives on.
    pub fn tape(&self) -> &'t Tape<'t> {
        self.tape
    }

    /// The node id on the tape (stable for the tape's lifetime).
    pub fn id(&self) -> usize {
        self.id
    }

    /// The value (a cheap shared copy).
    ///
    /// # Panics
    /// If the tape was spent by [`Tape::backward`].
    pub fn value(&self) -> Tensor {
        self.tape.value_of(self.id)
    }

    /// The shape of the value.
    pub fn shape(&self) -> Shape {
        self.value().shape()
    }

    /// The dimensions of the value.
    pub fn dims(&self) -> Vec<usize> {
        self.value().dims().to_vec()
    }

    /// The single value of a one-element variable.
    ///
    /// # Panics
    /// If the value has more than one element.
    #[track_caller]
    pub fn item(&self) -> f32 {
        self.value().item()
    }

    /// Whether a gradient can flow into this value.
    pub fn requires_grad(&self) -> bool {
        self.tape.nodes.borrow()[self.id].requires_grad
    }

    /// The same value cut off from the graph (stop-gradient).
    pub fn detach(self) -> Var<'t> {
        self.tape.constant(self.value())
    }

    /// Applies a custom op with `self` as first input, followed by `others`.
    pub fn apply(self, op: impl Op, others: &[Var<'t>]) -> Var<'t> {
        let mut all = Vec::with_capacity(others.len() + 1);
        all.push(self);
        all.extend_from_slice(others);
        self.tape.apply(op, &all)
    }
}

/// Short-hand used in tests and examples: a tape without parameters.
pub fn tape() -> Tape<'static> {
    Tape::new(&EMPTY_STORE)
}
