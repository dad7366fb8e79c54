//! The differentiable ops, one per file. Each file defines the [`crate::Op`], the [`crate::Var`]
//! method that applies it, the derivative in its doc comment, and a finite-difference test.

pub mod broadcast;
pub mod math;
pub mod unary;

pub mod abs;
pub mod add;
pub mod affine;
pub mod clamp;
pub mod concat;
pub mod concat_rows;
pub mod conv2d;
mod conv_bf16;
pub mod conv_transpose2d;
pub mod div;
pub mod elu;
pub mod exp;
pub mod gather;
pub mod gru_cell;
pub mod layer_norm;
pub mod leaky_relu;
pub mod linear;
pub mod log;
pub mod log_softmax;
pub mod matmul;
pub mod max;
pub mod mean;
pub mod mul;
pub mod neg;
mod overload;
pub mod relu;
pub mod reshape;
pub mod sigmoid;
pub mod slice;
pub mod slice_rows;
pub mod softmax;
pub mod softplus;
pub mod sqrt;
pub mod square;
pub mod straight_through;
pub mod sub;
pub mod sum;
pub mod tanh;
pub mod transpose;
pub mod where_mask;
