use super::*;
use crate::full;
use faer::Mat;
use nn::gradcheck::{assert_grads, rand_tensor};
use nn::{tape, Tensor};
use rand::SeedableRng;

type Div = for<'t> fn(&Normal<'t>, &Normal<'t>) -> Var<'t>;

/// Evaluates `f` on rows given as plain vectors.
fn eval(f: Div, mp: &[f32], sp: &[f32], mq: &[f32], sq: &[f32]) -> f32 {
    let t = tape();
    let d = mp.len();
    let v = |x: &[f32]| t.constant(Tensor::from_slice(x, [1, d]));
    f(&Normal::new(v(mp), v(sp)), &Normal::new(v(mq), v(sq))).item()
}

fn kl_pq<'t>(p: &Normal<'t>, q: &Normal<'t>) -> Var<'t> {
    kl(p, q)
}

#[test]
fn one_dimensional_closed_forms() {
    // KL(N(0,1) ‖ N(1,2²)) = ln 2 + (1 + 1)/8 − ½
    let k = eval(kl_pq, &[0.0], &[1.0], &[1.0], &[2.0]);
    assert!((k - (2f32.ln() + 0.25 - 0.5)).abs() < 1e-6);
    // H²(N(0,1), N(1,2²)) = 1 − √(2·2/5)·exp(−1/20)
    let h = eval(hellinger_sq, &[0.0], &[1.0], &[1.0], &[2.0]);
    assert!((h - (1.0 - (0.8f32).sqrt() * (-0.05f32).exp())).abs() < 1e-6);
    assert!((eval(hellinger, &[0.0], &[1.0], &[1.0], &[2.0]) - h.sqrt()).abs() < 1e-6);
    // DCD = |0 − 1| + |1 − 2|, W2² = 1 + 1
    assert!((eval(dcd, &[0.0], &[1.0], &[1.0], &[2.0]) - 2.0).abs() < 1e-6);
    assert!((eval(w2_sq, &[0.0], &[1.0], &[1.0], &[2.0]) - 2.0).abs() < 1e-6);
}

#[test]
fn diagonal_matches_full_covariance_reference() {
    let d = 5;
    for seed in 0..4 {
        let mp = rand_tensor(&[d], -2.0, 2.0, 10 + seed);
        let mq = rand_tensor(&[d], -2.0, 2.0, 20 + seed);
        let sp = rand_tensor(&[d], 0.2, 2.0, 30 + seed);
        let sq = rand_tensor(&[d], 0.2, 2.0, 40 + seed);
        let f64s = |x: &Tensor| x.data().iter().map(|&v| v as f64).collect::<Vec<_>>();
        let cov = |s: &Tensor| {
            let s = f64s(s);
            Mat::from_fn(d, d, |i, j| if i == j { s[i] * s[i] } else { 0.0 })
        };
        let (cp, cq) = (cov(&sp), cov(&sq));
        let (mp64, mq64) = (f64s(&mp), f64s(&mq));
        let args = (mp.data(), sp.data(), mq.data(), sq.data());
        let close = |a: f32, b: f64, what: &str| {
            assert!(
                (a as f64 - b).abs() < 1e-4 * b.abs().max(1.0),
                "{what}: {a} vs {b}"
            );
        };
        close(
            eval(dcd, args.0, args.1, args.2, args.3),
            full::dcd(&mp64, cp.as_ref(), &mq64, cq.as_ref()).unwrap(),
            "dcd",
        );
        close(
            eval(w2_sq, args.0, args.1, args.2, args.3),
            full::w2_sq(&mp64, cp.as_ref(), &mq64, cq.as_ref()).unwrap(),
            "w2",
        );
        close(
            eval(kl_pq, args.0, args.1, args.2, args.3),
            full::kl(&mp64, cp.as_ref(), &mq64, cq.as_ref()).unwrap(),
            "kl",
        );
        close(
            eval(hellinger_sq, args.0, args.1, args.2, args.3),
            full::hellinger_sq(&mp64, cp.as_ref(), &mq64, cq.as_ref()).unwrap(),
            "hellinger",
        );
    }
}

#[test]
fn monte_carlo_estimates_agree() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let (mp, sp, mq, sq) = ([0.3f64, -0.5], [0.8f64, 1.3], [-0.2f64, 0.4], [1.1f64, 0.6]);
    let n = 200_000;
    let ln_n = |x: f64, m: f64, s: f64| -0.5 * ((x - m) / s).powi(2) - s.ln();
    let (mut kl_mc, mut bc_mc) = (0.0, 0.0);
    let mut w2_mc = 0.0;
    for k in 0..2 {
        let (mut xs, mut ys) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for _ in 0..n {
            xs.push(mp[k] + sp[k] * nn::standard_normal(&mut rng) as f64);
            ys.push(mq[k] + sq[k] * nn::standard_normal(&mut rng) as f64);
        }
        // 1-D W2² is the mean squared distance between matched quantiles (sorted samples).
        xs.sort_by(f64::total_cmp);
        ys.sort_by(f64::total_cmp);
        w2_mc += xs
            .iter()
            .zip(&ys)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            / n as f64;
    }
    for _ in 0..n {
        // x ~ p: KL(p‖q) = E[ln p − ln q], BC = E_p[√(q/p)].
        let mut l = 0.0;
        for k in 0..2 {
            let x = mp[k] + sp[k] * nn::standard_normal(&mut rng) as f64;
            l += ln_n(x, mp[k], sp[k]) - ln_n(x, mq[k], sq[k]);
        }
        kl_mc += l;
        bc_mc += (-0.5 * l).exp();
    }
    let (kl_mc, h2_mc) = (kl_mc / n as f64, 1.0 - bc_mc / n as f64);
    let f = |x: [f64; 2]| x.map(|v| v as f32);
    let args = (f(mp), f(sp), f(mq), f(sq));
    let kl_cf = eval(kl_pq, &args.0, &args.1, &args.2, &args.3) as f64;
    let h2_cf = eval(hellinger_sq, &args.0, &args.1, &args.2, &args.3) as f64;
    let w2_cf = eval(w2_sq, &args.0, &args.1, &args.2, &args.3) as f64;
    assert!((kl_mc - kl_cf).abs() < 0.02, "kl {kl_mc} vs {kl_cf}");
    assert!((h2_mc - h2_cf).abs() < 0.01, "h2 {h2_mc} vs {h2_cf}");
    assert!((w2_mc - w2_cf).abs() < 0.02, "w2 {w2_mc} vs {w2_cf}");
}

#[test]
fn symmetry_triangle_and_identity() {
    let d = 4;
    let sample = |seed: u64| {
        (
            rand_tensor(&[d], -1.0, 1.0, seed).data().to_vec(),
            rand_tensor(&[d], 0.1, 2.0, seed + 100).data().to_vec(),
        )
    };
    let root_w2 = |a: &(Vec<f32>, Vec<f32>), b: &(Vec<f32>, Vec<f32>)| {
        eval(w2_sq, &a.0, &a.1, &b.0, &b.1).sqrt()
    };
    let metrics: [(&str, Div); 2] = [("dcd", dcd), ("hellinger", hellinger)];
    for seed in 0..20 {
        let (a, b, c) = (sample(seed), sample(seed + 1000), sample(seed + 2000));
        for (name, f) in metrics {
            let m = |x: &(Vec<f32>, Vec<f32>), y: &(Vec<f32>, Vec<f32>)| {
                eval(f, &x.0, &x.1, &y.0, &y.1)
            };
            assert!((m(&a, &b) - m(&b, &a)).abs() < 1e-6, "{name} symmetric");
            assert!(m(&a, &c) <= m(&a, &b) + m(&b, &c) + 1e-5, "{name} triangle");
            assert!(
                m(&a, &a).abs() < 1e-6 && m(&a, &b) > 0.0,
                "{name} zero iff equal"
            );
        }
        assert!(root_w2(&a, &c) <= root_w2(&a, &b) + root_w2(&b, &c) + 1e-5);
        assert!(
            (eval(w2_sq, &a.0, &a.1, &b.0, &b.1) - eval(w2_sq, &b.0, &b.1, &a.0, &a.1)).abs()
                < 1e-5
        );
    }
    // Zero iff equal: a change in one coordinate of the mean or of the spread is seen.
    let (m, s) = (vec![0.0; d], vec![1.0; d]);
    let mut m2 = m.clone();
    m2[2] = 1e-3;
    let mut s2 = s.clone();
    s2[0] = 1.0 + 1e-3;
    assert!(eval(dcd, &m, &s, &m2, &s) > 0.0 && eval(dcd, &m, &s, &m, &s2) > 0.0);
    // KL is not symmetric.
    let (a, b) = (sample(1), sample(2));
    assert!(
        (eval(kl_pq, &a.0, &a.1, &b.0, &b.1) - eval(kl_pq, &b.0, &b.1, &a.0, &a.1)).abs() > 1e-3
    );
}

#[test]
fn full_covariance_bures_is_a_metric() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let d = 4;
    let mut spd = || {
        let a = Mat::from_fn(d, d, |_, _| nn::standard_normal(&mut rng) as f64);
        let mut m = &a * a.transpose();
        for i in 0..d {
            m[(i, i)] += 0.1;
        }
        m
    };
    for _ in 0..10 {
        let (a, b, c) = (spd(), spd(), spd());
        let bu = |x: &Mat<f64>, y: &Mat<f64>| full::bures(x.as_ref(), y.as_ref()).unwrap();
        assert!((bu(&a, &b) - bu(&b, &a)).abs() < 1e-8);
        assert!(bu(&a, &c) <= bu(&a, &b) + bu(&b, &c) + 1e-9);
        assert!(bu(&a, &a) < 1e-6);
    }
}

#[test]
fn gradients_match_finite_differences() {
    let mp = rand_tensor(&[3, 4], -1.0, 1.0, 1);
    let mq = rand_tensor(&[3, 4], -1.0, 1.0, 2);
    let sp = rand_tensor(&[3, 4], 0.5, 1.5, 3);
    let sq = rand_tensor(&[3, 4], 0.5, 1.5, 4);
    let inputs = [mp, sp, mq, sq];
    let fs: [Div; 5] = [kl_pq, hellinger_sq, hellinger, dcd, w2_sq];
    for f in fs {
        assert_grads(&inputs, |v| {
            f(&Normal::new(v[0], v[1]), &Normal::new(v[2], v[3]))
        });
    }
}

#[test]
fn dcd_stays_finite_where_kl_blows_up() {
    // σ_p → 0 (a collapsed prior) and far-apart, nearly non-overlapping masses.
    for (sp, gap) in [(1e-20f32, 0.0f32), (1e-20, 5.0), (1e-30, 50.0)] {
        let t = tape();
        t.set_nan_check(true);
        let mp = t.leaf(Tensor::from_vec(vec![0.0, 0.0], [1, 2]));
        let sdp = t.leaf(Tensor::from_vec(vec![sp, sp], [1, 2]));
        let mq = t.leaf(Tensor::from_vec(vec![gap, 0.0], [1, 2]));
        let sdq = t.leaf(Tensor::from_vec(vec![1.0, sp], [1, 2]));
        let (p, q) = (Normal::new(mp, sdp), Normal::new(mq, sdq));
        let k = kl(&q, &p).item();
        assert!(!k.is_finite() || k > 1e30, "KL should blow up, got {k}");
        for f in [dcd as Div, w2_sq] {
            let t = tape();
            t.set_nan_check(true);
            let leaves: Vec<_> = [&mp, &sdp, &mq, &sdq]
                .iter()
                .map(|v| t.leaf(v.value()))
                .collect();
            let y = f(
                &Normal::new(leaves[0], leaves[1]),
                &Normal::new(leaves[2], leaves[3]),
            )
            .sum();
            assert!(y.item().is_finite());
            let g = t.backward(y).expect("finite gradients");
            for l in &leaves {
                assert!(g.wrt(*l).unwrap().all_finite());
            }
        }
        let want = gap + (1.0 - sp);
        assert!((eval(dcd, &[0.0, 0.0], &[sp, sp], &[gap, 0.0], &[1.0, sp]) - want).abs() < 1e-5);
        if sp >= 1e-20 {
            // Bounded by 1 while σ² is representable; only DCD needs no such condition.
            assert!(eval(hellinger, &[0.0, 0.0], &[sp, sp], &[gap, 0.0], &[1.0, sp]) <= 1.0);
        }
    }
}
