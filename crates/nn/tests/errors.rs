//! Misuse is reported with the op's name and the shapes involved.

use nn::{tape, NnError, Op, Tensor};

fn panic_message(f: impl FnOnce() + std::panic::UnwindSafe) -> String {
    let err = std::panic::catch_unwind(f).expect_err("expected a panic");
    err.downcast_ref::<String>()
        .cloned()
        .or_else(|| err.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default()
}

#[test]
fn shape_mismatch_names_op_and_shapes() {
    let msg = panic_message(|| {
        let t = tape();
        let _ = t.constant(Tensor::zeros([2, 3])) + t.constant(Tensor::zeros([4]));
    });
    assert!(
        msg.contains("`add`") && msg.contains("[2, 3]") && msg.contains("[4]"),
        "{msg}"
    );
    let msg = panic_message(|| {
        let t = tape();
        let _ = t
            .constant(Tensor::zeros([2, 3]))
            .matmul(t.constant(Tensor::zeros([2, 3])));
    });
    assert!(msg.contains("`matmul`") && msg.contains("[2, 3]"), "{msg}");
}

/// `sqrt`-like op whose backward divides by zero at zero.
struct BadBackward;

impl Op for BadBackward {
    fn name(&self) -> &'static str {
        "bad_backward"
    }
    fn forward(&mut self, x: &[&Tensor]) -> Tensor {
        x[0].clone()
    }
    fn backward(&self, x: &[&Tensor], _: &Tensor, g: &Tensor, _: &[bool]) -> Vec<Option<Tensor>> {
        vec![Some(x[0].zip_map(g, |x, g| g / x))]
    }
}

#[test]
fn nan_check_names_the_op() {
    let t = tape();
    let x = t.leaf(Tensor::zeros([3]));
    let loss = x.apply(BadBackward, &[]).exp().sum();
    t.set_nan_check(true);
    match t.backward_retain(loss) {
        Err(NnError::NonFiniteGradient { op, input, shape }) => {
            assert_eq!((op, input, shape), ("bad_backward", 0, vec![3]));
        }
        other => panic!("expected a non-finite gradient error, got {other:?}"),
    }
    t.set_nan_check(false);
    let g = t.backward(loss).unwrap();
    assert!(g.wrt(x).unwrap().data().iter().all(|v| !v.is_finite()));
}

#[test]
fn detach_and_no_grad_stop_gradients() {
    let t = tape();
    let x = t.leaf(Tensor::from_vec(vec![2.0], [1]));
    let y = x.square() + x.detach().square() + t.no_grad(|| x.square());
    let g = t.backward(y.sum()).unwrap();
    // Only the first term is differentiated: d(x²)/dx = 2x = 4.
    assert_eq!(g.wrt(x).unwrap().data(), &[4.0]);
}
