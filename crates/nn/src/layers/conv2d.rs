//! 2-D convolution layer over NHWC images.

use rand::Rng;

use super::Init;
use crate::{ConvParams, ParamId, ParamStore, Tensor, Var};

/// Configuration of a [`Conv2d`] layer (square kernel).
#[derive(Clone, Copy, Debug)]
pub struct Conv2dConfig {
    /// Input channels.
    pub c_in: usize,
    /// Output channels.
    pub c_out: usize,
    /// Kernel size.
    pub kernel: usize,
    /// Stride. Default 1.
    pub stride: usize,
    /// Zero padding on each side. Default 0.
    pub pad: usize,
    /// Whether there is a bias. Default true.
    pub bias: bool,
    /// Whether a ReLU follows, fused into the op (one pass less over the output). Default false.
    pub relu: bool,
    /// Weight initialiser (fans `c_in·k²`, `c_out·k²`). Default Glorot uniform.
    pub init: Init,
}

impl Conv2dConfig {
    /// `c_in → c_out` with a `kernel × kernel` window, stride 1, no padding.
    pub fn new(c_in: usize, c_out: usize, kernel: usize) -> Self {
        Conv2dConfig {
            c_in,
            c_out,
            kernel,
            stride: 1,
            pad: 0,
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

    /// Registers `{name}/weight` (`[c_out, k, k, c_in]`) and `{name}/bias`.
    ///
    /// # Panics
    /// If a name is already in the store.
    #[track_caller]
    pub fn init(&self, store: &mut ParamStore, name: &str, rng: &mut impl Rng) -> Conv2d {
        let k2 = self.kernel * self.kernel;
        let (weight, bias) = register(
            store,
            name,
            self.init,
            [self.c_out, self.kernel, self.kernel, self.c_in],
            (self.c_in * k2, self.c_out * k2),
            self.bias.then_some(self.c_out),
            rng,
        );
        Conv2d {
            weight,
            bias,
            params: ConvParams {
                stride: self.stride,
                pad: self.pad,
            },
            relu: self.relu,
        }
    }
}

/// Registers a convolution's `{name}/weight` (`dims`, drawn from `init` with fans
/// `(fan_in, fan_out)`) and, when `bias` gives the output channels `c_out`, `{name}/bias`
/// `[c_out]`: zeros, or PyTorch's default drawn after the weight for [`Init::TorchDefault`].
///
/// # Panics
/// If a name is already in the store.
#[track_caller]
pub(super) fn register(
    store: &mut ParamStore,
    name: &str,
    init: Init,
    dims: [usize; 4],
    (fan_in, fan_out): (usize, usize),
    bias: Option<usize>,
    rng: &mut impl Rng,
) -> (ParamId, Option<ParamId>) {
    let weight = store.add(
        format!("{name}/weight"),
        init.tensor(&dims, fan_in, fan_out, rng),
    );
    let bias = bias.map(|c_out| {
        let b = match init {
            Init::TorchDefault => Init::TorchDefault.tensor(&[c_out], fan_in, fan_out, rng),
            _ => Tensor::zeros([c_out]),
        };
        store.add(format!("{name}/bias"), b)
    });
    (weight, bias)
}

/// A 2-D convolution.
#[derive(Clone, Debug)]
pub struct Conv2d {
    /// Weight `[c_out, k, k, c_in]`.
    pub weight: ParamId,
    /// Bias `[c_out]`.
    pub bias: Option<ParamId>,
    /// Stride and padding.
    pub params: ConvParams,
    /// Whether a fused ReLU follows.
    pub relu: bool,
}

impl Conv2d {
    /// Applies the convolution (and the ReLU if configured).
    ///
    /// # Shapes
    /// `x: [N, H, W, c_in]` → `[N, (H + 2p − k)/s + 1, (W + 2p − k)/s + 1, c_out]`.
    ///
    /// # Panics
    /// If the channels do not match or the kernel does not fit.
    #[track_caller]
    pub fn forward<'t>(&self, x: Var<'t>) -> Var<'t> {
        let t = x.tape();
        let (w, b) = (t.param(self.weight), self.bias.map(|b| t.param(b)));
        if self.relu {
            x.conv2d_relu(w, b, self.params)
        } else {
            x.conv2d(w, b, self.params)
        }
    }
}
