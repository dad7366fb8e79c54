//! Exact Euclidean distance transform of a raster (Felzenszwalb & Huttenlocher's separable
//! lower-envelope algorithm): linear in the number of pixels.

/// Distance (px) from each pixel centre of a `width` x `height` raster to the nearest pixel
/// centre where `seed` is true; `f32::INFINITY` everywhere when there is no seed.
pub fn distance_transform(width: usize, height: usize, seed: impl Fn(usize) -> bool) -> Vec<f32> {
    const INF: f32 = 1e20;
    let mut g: Vec<f32> = (0..width * height)
        .map(|i| if seed(i) { 0.0 } else { INF })
        .collect();
    let mut buf = Scratch::new(width.max(height));
    // Columns first, then rows: the squared distance separates into the two axes.
    let mut col = vec![0.0f32; height];
    for c in 0..width {
        for r in 0..height {
            col[r] = g[r * width + c];
        }
        buf.transform_1d(&mut col);
        for r in 0..height {
            g[r * width + c] = col[r];
        }
    }
    for r in 0..height {
        buf.transform_1d(&mut g[r * width..(r + 1) * width]);
    }
    g.iter()
        .map(|&d| {
            if d >= INF * 0.5 {
                f32::INFINITY
            } else {
                d.sqrt()
            }
        })
        .collect()
}

struct Scratch {
    v: Vec<usize>,
    z: Vec<f32>,
    out: Vec<f32>,
}

impl Scratch {
    fn new(n: usize) -> Self {
        Scratch {
            v: vec![0; n],
            z: vec![0.0; n + 1],
            out: vec![0.0; n],
        }
    }

    /// In-place 1-D squared distance transform: `f[q] = min_p (q - p)² + f[p]`.
    fn transform_1d(&mut self, f: &mut [f32]) {
        let n = f.len();
        if n == 0 {
            return;
        }
        let (v, z) = (&mut self.v, &mut self.z);
        let mut k = 0usize;
        v[0] = 0;
        z[0] = f32::NEG_INFINITY;
        z[1] = f32::INFINITY;
        // Intersection of the parabolas rooted at q and p.
        let cross = |f: &[f32], q: usize, p: usize| {
            ((f[q] + (q * q) as f32) - (f[p] + (p * p) as f32)) / (2.0 * (q as f32 - p as f32))
        };
        for q in 1..n {
            let mut s = cross(f, q, v[k]);
            while s <= z[k] {
                k -= 1;
                s = cross(f, q, v[k]);
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f32::INFINITY;
        }
        k = 0;
        for q in 0..n {
            while z[k + 1] < q as f32 {
                k += 1;
            }
            let d = q as f32 - v[k] as f32;
            self.out[q] = d * d + f[v[k]];
        }
        f.copy_from_slice(&self.out[..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        let (w, h) = (13, 9);
        let seeds = [(2usize, 3usize), (7, 11), (8, 0)];
        let d = distance_transform(w, h, |i| seeds.contains(&(i / w, i % w)));
        for r in 0..h {
            for c in 0..w {
                let bf = seeds
                    .iter()
                    .map(|&(sr, sc)| {
                        ((r as f32 - sr as f32).powi(2) + (c as f32 - sc as f32).powi(2)).sqrt()
                    })
                    .fold(f32::INFINITY, f32::min);
                assert!((d[r * w + c] - bf).abs() < 1e-4, "{r} {c}");
            }
        }
    }
}
