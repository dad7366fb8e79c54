//! The element types images are written in.

/// An image element: `u8` (compact, 0 to 255) or `f32` (0.0 to 1.0).
///
/// Every image encoder is generic over this trait, so the same code writes the compact replay
/// buffer form (`u8`, one byte a pixel) and the network input form (`f32`). The trait is sealed:
/// only `u8` and `f32` implement it.
pub trait Pixel:
    sealed::Bars + Copy + Send + Sync + PartialEq + core::fmt::Debug + 'static
{
    /// The empty pixel (0).
    const ZERO: Self;
    /// The full pixel (255 for `u8`, 1.0 for `f32`).
    const ONE: Self;
    /// Converts a value in `[0, 1]` (clamped) to a pixel; `u8` rounds to the nearest of 256 levels.
    fn from_unit(x: f32) -> Self;
    /// Converts a pixel back to a value in `[0, 1]`.
    fn to_unit(self) -> f32;
}

pub(crate) mod sealed {
    /// Row-wise bar drawing for the polar bar chart, in the form that vectorises best for each
    /// pixel type.
    pub trait Bars: Sized {
        /// Per-column state of a bar.
        type Bar: Copy + Default;
        /// A bar whose `full` bottom rows are full and whose next row holds `top`.
        fn bar(full: i32, top: Self) -> Self::Bar;
        /// Writes one image row, `level` rows above the bottom edge, for the given columns.
        fn fill_row(level: i32, bars: &[Self::Bar], out: &mut [Self]);
    }
}

impl Pixel for u8 {
    const ZERO: Self = 0;
    const ONE: Self = 255;

    #[inline(always)]
    fn from_unit(x: f32) -> Self {
        // `as` saturates and maps NaN to 0.
        (x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
    }

    #[inline(always)]
    fn to_unit(self) -> f32 {
        f32::from(self) / 255.0
    }
}

impl sealed::Bars for u8 {
    /// `255 * full + top`: the pixel at `level` is that minus `255 * level`, clamped to a byte.
    type Bar = i32;

    #[inline(always)]
    fn bar(full: i32, top: Self) -> i32 {
        255 * full + i32::from(top)
    }

    #[inline(always)]
    fn fill_row(level: i32, bars: &[i32], out: &mut [Self]) {
        let base = 255 * level;
        for (px, &q) in out.iter_mut().zip(bars) {
            *px = (q - base).clamp(0, 255) as u8;
        }
    }
}

impl Pixel for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;

    #[inline(always)]
    fn from_unit(x: f32) -> Self {
        x.clamp(0.0, 1.0)
    }

    #[inline(always)]
    fn to_unit(self) -> f32 {
        self
    }
}

impl sealed::Bars for f32 {
    /// `full + top`: the pixel at `level` is that minus `level`, clamped to `[0, 1]`.
    type Bar = f32;

    #[inline(always)]
    fn bar(full: i32, top: Self) -> f32 {
        full as f32 + top
    }

    #[inline(always)]
    fn fill_row(level: i32, bars: &[f32], out: &mut [Self]) {
        let level = level as f32;
        for (px, &h) in out.iter_mut().zip(bars) {
            *px = (h - level).clamp(0.0, 1.0);
        }
    }
}
