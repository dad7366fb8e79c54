//! Transposed 2-D convolution layer over NHWC images (the image decoder's upsampling).

use rand::Rng;

use super::Init;
use crate::{ConvParams, ParamId, ParamStore, Var};

/// Configuration of a [`ConvTranspose2d`] layer (square kernel).
#[derive(Clone, Copy, Debug)]
pub struct ConvTranspose2dConfig {
    /// Input channels.
    pub c_in: usize,
    /// Output channels.
    pub c_out: usize,
    /// Kernel size.
    pub kernel: usize,
    /// Stride. Default 1.
    pub stride: usize,
    /// Padding removed from each side of the output. Default 0.
    pub pad: usize,
    /// Extra output rows/columns at the bottom/right (`< stride`). Default 0.
    pub output_pad: usize,
    /// Whether there is a bias. Default true.
    pub bias: bool,
    /// Whether a ReLU follows, fused into the op (one pass less over the output). Default false.
    pub relu: bool,
    /// Weight initialiser (fans `c_in·k²`, `c_out·k²`). Default Glorot uniform.
    pub init: Init,
}

impl ConvTranspose2dConfig {
    /// `c_in → c_out` with a `kernel × kernel` window, stride 1, no padding.
    pub fn new(c_in: usize, c_out: usize, kernel: usize) -> Self {
        ConvTranspose2dConfig {
            c_in,
            c_out,
            kernel,
            stride: 1,
            pad: 0,
            output_pad: 0,
            bias: true,
            relu: false,
            init: Init::GlorotUniform,
        }
    }

    /// The same followed by a fused ReLU.
    pub fn with_relu(mut self) -> Self {
        self.relu = true;
        self
    }

    /// The same with another stride.
    pub fn with_stride(mut self, stride: usize) -> Self {
        self.stride = stride;
        self
    }

    /// Registers `{name}/weight` (`[c_in, k, k, c_out]`) and `{name}/bias`.
    ///
    /// # Panics
    /// If a name is already in the store.
    #[track_caller]
    pub fn init(&self, store: &mut ParamStore, name: &str, rng: &mut impl Rng) -> ConvTranspose2d {
        let k2 = self.kernel * self.kernel;
        // PyTorch computes fan_in of a transposed conv from dim 1 of its weight, i.e. c_out·k².
        let (fi, fo) = match self.init {
            Init::TorchDefault => (self.c_out * k2, self.c_in * k2),
            _ => (self.c_in * k2, self.c_out * k2),
        };
        let (weight, bias) = super::conv2d::register(
            store,
            name,
            self.init,
            [self.c_in, self.kernel, self.kernel, self.c_out],
            (fi, fo),
            self.bias.then_some(self.c_out),
            rng,
        );
        ConvTranspose2d {
            weight,
            bias,
            params: ConvParams {
                stride: self.stride,
                pad: self.pad,
            },
            output_pad: self.output_pad,
            relu: self.relu,
        }
    }
}

/// A transposed 2-D convolution.
#[derive(Clone, Debug)]
pub struct ConvTranspose2d {
    /// Weight `[c_in, k, k, c_out]`.
    pub weight: ParamId,
    /// Bias `[c_out]`.
    pub bias: Option<ParamId>,
    /// Stride and padding.
    pub params: ConvParams,
    /// Whether a fused ReLU follows.
    pub relu: bool,
    /// Extra output rows/columns.
    pub output_pad: usize,
}

impl ConvTranspose2d {
    /// Applies the transposed convolution (and the ReLU if configured).
    ///
    /// # Shapes
    /// `x: [N, H, W, c_in]` → `[N, (H − 1)s − 2p + k + output_pad, …, c_out]`.
    ///
    /// # Panics
    /// If the channels do not match.
    #[track_caller]
    pub fn forward<'t>(&self, x: Var<'t>) -> Var<'t> {
        let t = x.tape();
        let (w, b) = (t.param(self.weight), self.bias.map(|b| t.param(b)));
        if self.relu {
            x.conv_transpose2d_relu(w, b, self.params, self.output_pad)
        } else {
            x.conv_transpose2d(w, b, self.params, self.output_pad)
        }
    }
}
