//! The D-G upper bound by limited-memory quasi-Newton descent in a whitened frame.
//!
//! The same certificate as [`super::descent`] (Fan, Tits & Doyle 1991: µ_Δ(M) ≤ β(D, G) for any
//! D ∈ 𝒟, G ∈ 𝒢), the same smoothed objective, another optimiser: where the optimal D spans
//! many orders of magnitude (the launcher's truncated LFTs near the drift pair's ridge), a step
//! that is small for one block is huge for another and steepest descent stalls far above the
//! optimum. Here each outer step rescales the problem by T = D'^{1/2}, which commutes with Δ, so
//! that L-BFGS always starts from D = I (docs/mu.md, "The quasi-Newton bound").

use faer::{c64, Mat, MatRef, Side};

use super::descent::{upper_bound_descent, DescentBound, DescentSettings, SoftPoint};
use super::structure::{Block, BlockStructure};
use super::{certify_upper_bound, MuError};

/// Number of real coordinates of the D part and of the G part of a structure's scalings.
fn coordinate_counts(blocks: &BlockStructure) -> (usize, usize) {
    let mut nd = 0;
    let mut ng = 0;
    for b in blocks.blocks() {
        let k = b.rows();
        match b {
            Block::RepeatedReal(_) => {
                nd += k * k;
                ng += k * k;
            }
            Block::RepeatedComplex(_) => nd += k * k,
            Block::FullComplex { .. } => nd += 1,
        }
    }
    (nd, ng)
}

/// The Hermitian block matrices (X, G) of the real coordinates `x` (D part first).
fn unpack(x: &[f64], blocks: &BlockStructure, n: usize) -> (Mat<c64>, Mat<c64>) {
    let offs = blocks.offsets();
    let mut xd = Mat::<c64>::zeros(n, n);
    let mut g = Mat::<c64>::zeros(n, n);
    let mut at = 0;
    let fill = |m: &mut Mat<c64>, o: usize, k: usize, at: &mut usize| {
        for r in 0..k {
            m[(o + r, o + r)] = c64::new(x[*at], 0.0);
            *at += 1;
            for c in r + 1..k {
                let z = c64::new(x[*at], x[*at + 1]);
                *at += 2;
                m[(o + r, o + c)] = z;
                m[(o + c, o + r)] = z.conj();
            }
        }
    };
    for (bi, b) in blocks.blocks().iter().enumerate() {
        let (o, k) = (offs[bi].0, b.rows());
        match b {
            Block::FullComplex { .. } => {
                for r in 0..k {
                    xd[(o + r, o + r)] = c64::new(x[at], 0.0);
                }
                at += 1;
            }
            _ => fill(&mut xd, o, k, &mut at),
        }
    }
    for (bi, b) in blocks.blocks().iter().enumerate() {
        if let Block::RepeatedReal(_) = b {
            fill(&mut g, offs[bi].0, b.rows(), &mut at);
        }
    }
    (xd, g)
}

/// The gradient in real coordinates of the Hermitian gradients (∂/∂D, ∂/∂G): the adjoint of
/// [`unpack`] (an off-diagonal pair (re, im) carries 2 Re and 2 Im of the upper entry).
fn pack_gradient(gd: &Mat<c64>, gg: &Mat<c64>, blocks: &BlockStructure, out: &mut Vec<f64>) {
    out.clear();
    let offs = blocks.offsets();
    let take = |m: &Mat<c64>, o: usize, k: usize, out: &mut Vec<f64>| {
        for r in 0..k {
            out.push(m[(o + r, o + r)].re);
            for c in r + 1..k {
                let z = m[(o + r, o + c)];
                out.push(2.0 * z.re);
                out.push(2.0 * z.im);
            }
        }
    };
    for (bi, b) in blocks.blocks().iter().enumerate() {
        let (o, k) = (offs[bi].0, b.rows());
        match b {
            Block::FullComplex { .. } => out.push((0..k).map(|r| gd[(o + r, o + r)].re).sum()),
            _ => take(gd, o, k, out),
        }
    }
    for (bi, b) in blocks.blocks().iter().enumerate() {
        if let Block::RepeatedReal(_) = b {
            take(gg, offs[bi].0, b.rows(), out);
        }
    }
}

/// T = D^{1/2} block by block (D block Hermitian positive definite) and T⁻¹.
fn block_sqrt(d: &Mat<c64>, blocks: &BlockStructure) -> Option<(Mat<c64>, Mat<c64>)> {
    let n = d.nrows();
    let offs = blocks.offsets();
    let mut t = Mat::<c64>::zeros(n, n);
    let mut ti = Mat::<c64>::zeros(n, n);
    for (bi, b) in blocks.blocks().iter().enumerate() {
        let (o, k) = (offs[bi].0, b.rows());
        let blk = Mat::from_fn(k, k, |r, c| (d[(o + r, o + c)] + d[(o + c, o + r)].conj()) * 0.5);
        let eig = blk.self_adjoint_eigen(Side::Lower).ok()?;
        let u = eig.U();
        let s: Vec<f64> = (0..k).map(|i| eig.S().column_vector()[i].re).collect();
        if s.iter().any(|&x| x.is_nan() || x <= 0.0 || !x.is_finite()) {
            return None;
        }
        for r in 0..k {
            for c in 0..k {
                let (mut a, mut z) = (c64::new(0.0, 0.0), c64::new(0.0, 0.0));
                for (i, &si) in s.iter().enumerate() {
                    let p = u[(r, i)] * u[(c, i)].conj();
                    a += p * si.sqrt();
                    z += p / si.sqrt();
                }
                t[(o + r, o + c)] = a;
                ti[(o + r, o + c)] = z;
            }
        }
    }
    Some((t, ti))
}

/// The soft maximum's smoothing τ, relative to β² (the best certified bound squared): the
/// eigenvalues within 27.6 τ of the top weigh in. The descent runs at the first level and moves
/// to the next when an outer step stalls (its objective falls by less than 10⁻⁶): at 10⁻³ only
/// the top of the spectrum pulls on the gradient; where that stalls at a kink, 10⁻¹ smooths it
/// and the decades down to 10⁻⁵ follow. Until 2026-12-24 the levels were the decades from 10⁻¹
/// down, and with the margin's 60 steps the descent never left 10⁻¹, where the whole spectrum
/// pulls and the soft maximum's minimiser is not β's. Starting at 10⁻³, `synth mu --p0 20
/// --points 30` certified k_max ≥ 0.9463 on the flexible model at 55 s (0.8593 before; grid
/// bound 1.0452, 0.8727 before) and 1.0110, 0.9965 and 1.6111 on the rigid ones at 55, 95 and
/// 15 s (0.9214, 0.9783, 1.3443), with the margin's single path of that day. Levels of
/// 3·10⁻³, 2·10⁻³, 5·10⁻⁴ and 3·10⁻⁴, each alone, did worse on at least one of the four; 10⁻³ with no level after it did up to 1.3 % better
/// on the launcher but stalls at kinks (the unit test's random case 2: 16 % above the SDP,
/// 9.7 % with the levels after it; docs/mu.md, "The smoothing level, 10⁻³ first").
const SMOOTHING: [f64; 6] = [1e-3, 1e-1, 1e-2, 1e-3, 1e-4, 1e-5];

/// Pairs kept by the L-BFGS of [`upper_bound_quasi_newton`].
const MEMORY: usize = 12;

/// Inner L-BFGS steps between two re-whitenings.
const INNER_STEPS: usize = 60;

/// Halvings of the step before a direction is given up. A direction that needs more is poor
/// because the frame is: near a kink of the soft maximum or with D' far from I. Giving it up
/// re-whitens at once, which costs one evaluation where 24 more halvings would cost 24; on the
/// launcher's flexible LFTs (61 and 72 Δ rows, six frequencies) this cut the evaluations of
/// 200 steps from 290–2,700 to 280–390 and gave an equal or lower bound at every one
/// (docs/performance.md, µ, 2026-12-23).
const MAX_HALVINGS: usize = 6;

/// The D-G upper bound by limited-memory quasi-Newton descent in a whitened frame.
///
/// Where the optimal D spans many orders of magnitude (the launcher's truncated LFTs near the
/// drift pair's ridge), steepest descent in (D, G) stalls far above the optimum: at
/// (55 s, 20 deg/s), ω = 0.351 rad/s, it stops at 15.8 where this method reaches 1.015 and the
/// SDP 0.48 (docs/mu.md). Each outer step rescales the problem by T = D'^{1/2}, which commutes
/// with Δ and leaves µ and the bound unchanged (M → T M T⁻¹, D → I, G → T⁻¹ G T⁻¹), so that
/// L-BFGS (Nocedal & Wright, 2nd ed., Algorithm 7.4) always starts from D = I, the cone's edge
/// a unit away in every direction, and no ill-conditioned similarity is ever applied at once.
/// The soft maximum's smoothing τ is β² times the levels of [`SMOOTHING`]. Every outer step's
/// (D, G) is mapped back to the original M and certified there ([`certify_upper_bound`]); the
/// best certified one is returned, so the value is always a valid bound for M itself.
/// `settings.max_iterations` caps the L-BFGS steps; with `settings.stop_below` > 0 the descent
/// ends at the first certified bound at or below it (the soft maximum majorises β², so an inner
/// objective under `stop_below²` re-whitens and certifies at once).
pub fn upper_bound_quasi_newton(
    m: MatRef<c64>,
    blocks: &BlockStructure,
    settings: &DescentSettings,
) -> Result<DescentBound, MuError> {
    // The start: Osborne's balancing and one steepest step per smoothing level.
    let start = upper_bound_descent(m, blocks, &DescentSettings { max_iterations: 0, ..settings.clone() })?;
    quasi_newton_from(m, blocks, settings, start)
}

/// [`upper_bound_quasi_newton`] started from given scalings (D block diagonal Hermitian
/// positive definite, G block diagonal Hermitian, both in the structure), typically those of a
/// neighbouring frequency: a frequency sweep's bound at ω started where the bound at ω' ≈ ω
/// ended. The start is certified on M first; the result is never above it.
pub fn upper_bound_quasi_newton_from(
    m: MatRef<c64>,
    blocks: &BlockStructure,
    settings: &DescentSettings,
    d: &Mat<c64>,
    g: &Mat<c64>,
) -> Result<DescentBound, MuError> {
    let n = m.nrows();
    if m.ncols() != n || blocks.blocks().iter().any(|b| b.rows() != b.cols()) {
        return Err(MuError::InvalidStructure("the quasi-Newton bound handles square blocks only".into()));
    }
    if d.nrows() != n || d.ncols() != n || g.nrows() != n || g.ncols() != n {
        return Err(MuError::InvalidStructure(format!(
            "warm start: D is {}×{} and G {}×{} for an M of {n} rows",
            d.nrows(),
            d.ncols(),
            g.nrows(),
            g.ncols()
        )));
    }
    let value = certify_upper_bound(m, d.as_ref(), d.as_ref(), g.as_ref())?;
    quasi_newton_from(m, blocks, settings, DescentBound { value, d: d.clone(), g: g.clone(), iterations: 0 })
}

fn quasi_newton_from(
    m: MatRef<c64>,
    blocks: &BlockStructure,
    settings: &DescentSettings,
    start: DescentBound,
) -> Result<DescentBound, MuError> {
    let n = m.nrows();
    if start.value <= settings.stop_below {
        return Ok(start);
    }
    let stop_f = settings.stop_below * settings.stop_below;
    let (nd, ng) = coordinate_counts(blocks);
    let dim = nd + ng;
    let eye = Mat::<c64>::identity(n, n);
    let (t0, t0i) = block_sqrt(&start.d, blocks)
        .ok_or_else(|| MuError::Linalg { what: "quasi-Newton start", detail: "D not positive definite".into() })?;
    // The working frame: M_w = T M T⁻¹, D = T* T, G = T* G_w T.
    let mut mw = &t0 * m * &t0i;
    let mut gw = &t0i * &start.g * &t0i;
    let mut t_total = t0;
    let mut best = start.clone();
    let mut iterations = start.iterations;
    let mut grad = Vec::with_capacity(dim);
    let mut grad_new = Vec::with_capacity(dim);
    let mut steps = 0;
    let mut level = 0;
    loop {
        let tau = SMOOTHING[level] * best.value * best.value;
        // f_τ at the coordinates x; the gradient is formed by the caller, and only for the
        // trial a line search accepts (`SoftPoint`).
        let eval = |x: &[f64]| -> Option<SoftPoint> {
            let (xd, gx) = unpack(x, blocks, n);
            SoftPoint::new(mw.as_ref(), blocks, &(&eye + &xd), &(&gw + &gx), tau)
        };
        let gradient_into = |point: &SoftPoint, grad: &mut Vec<f64>| {
            let (gd, gg) = point.gradient(blocks);
            pack_gradient(&gd, &gg, blocks, grad);
        };
        let mut x = vec![0.0; dim];
        let Some(start_point) = eval(&x) else { break };
        gradient_into(&start_point, &mut grad);
        let f_start = start_point.f;
        let mut f = f_start;
        let gn = grad.iter().map(|v| v * v).sum::<f64>().sqrt();
        if gn == 0.0 || !gn.is_finite() {
            break;
        }
        let mut memory: std::collections::VecDeque<(Vec<f64>, Vec<f64>, f64)> = Default::default();
        // The first step moves D' by 0.1 (in the Frobenius norm of the coordinates).
        let mut gamma = 0.1 / gn;
        let mut p = vec![0.0; dim];
        for _ in 0..INNER_STEPS {
            if steps >= settings.max_iterations {
                break;
            }
            steps += 1;
            // p = −H ∇f by the two-loop recursion
            p.copy_from_slice(&grad);
            let mut alphas = Vec::with_capacity(memory.len());
            for (sv, yv, rho) in memory.iter().rev() {
                let a: f64 = rho * dot(sv, &p);
                p.iter_mut().zip(yv).for_each(|(q, y)| *q -= a * y);
                alphas.push(a);
            }
            p.iter_mut().for_each(|q| *q *= -gamma);
            for ((sv, yv, rho), a) in memory.iter().zip(alphas.iter().rev()) {
                let b: f64 = -rho * dot(yv, &p);
                p.iter_mut().zip(sv).for_each(|(q, s)| *q -= (a - b) * s);
            }
            let slope = dot(&p, &grad);
            if slope >= 0.0 {
                break;
            }
            // Armijo backtracking; a step out of the positive-definite cone counts as a failure.
            let mut step = 1.0;
            let mut accepted = None;
            for _ in 0..MAX_HALVINGS {
                let xn: Vec<f64> = x.iter().zip(&p).map(|(a, b)| a + step * b).collect();
                if let Some(point) = eval(&xn) {
                    if point.f <= f + 1e-4 * step * slope {
                        gradient_into(&point, &mut grad_new);
                        accepted = Some((xn, point.f));
                        break;
                    }
                }
                step *= 0.5;
            }
            let Some((xn, fnew)) = accepted else { break };
            let s: Vec<f64> = xn.iter().zip(&x).map(|(a, b)| a - b).collect();
            let y: Vec<f64> = grad_new.iter().zip(&grad).map(|(a, b)| a - b).collect();
            let sy = dot(&s, &y);
            if sy > 0.0 {
                gamma = sy / dot(&y, &y);
                memory.push_back((s, y, 1.0 / sy));
                if memory.len() > MEMORY {
                    memory.pop_front();
                }
            }
            x = xn;
            std::mem::swap(&mut grad, &mut grad_new);
            let improvement = (f - fnew) / f.abs().max(1e-300);
            f = fnew;
            if improvement < settings.rel_tol || f < stop_f {
                break;
            }
        }
        // Re-whiten at D' = I + X: M_w ← T M_w T⁻¹, G_w ← T⁻¹ G' T⁻¹, T_total ← T T_total.
        let (xd, gx) = unpack(&x, blocks, n);
        let Some((t, ti)) = block_sqrt(&(&eye + &xd), blocks) else { break };
        mw = &t * &mw * &ti;
        gw = &ti * (&gw + &gx) * &ti;
        t_total = &t * &t_total;
        // Back to M itself, normalised to ‖D‖ = √n, and certified there.
        let d = t_total.adjoint() * &t_total;
        let c = (n as f64).sqrt() / d.norm_l2().max(1e-300);
        let d = d * faer::Scale(c64::new(c, 0.0));
        let g = t_total.adjoint() * &gw * &t_total * faer::Scale(c64::new(c, 0.0));
        if let Ok(value) = certify_upper_bound(m, d.as_ref(), d.as_ref(), g.as_ref()) {
            if value < best.value {
                best = DescentBound { value, d, g, iterations: 0 };
            }
        }
        if steps >= settings.max_iterations || best.value <= settings.stop_below {
            break;
        }
        if (f_start - f) / f_start.abs().max(1e-300) < 1e-6 {
            level += 1;
            if level == SMOOTHING.len() {
                break;
            }
        }
    }
    iterations += steps;
    Ok(DescentBound { iterations, ..best })
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A warm start never loses: from the scalings of a neighbouring matrix the bound is
    /// certified on M itself and at most the certificate of its start; from its own final
    /// scalings it returns at most the cold value. Wrong sizes are refused.
    #[test]
    fn warm_start_is_certified_and_never_above_its_start() {
        let mut rng = crate::test_models::XorShift(57);
        let mut rnd = || rng.centred();
        let bs = BlockStructure::from_mussv(&[[-3, 0], [-2, 0], [1, 1]]).unwrap();
        let n = bs.delta_rows();
        let m = Mat::from_fn(n, n, |_, _| c64::new(rnd(), rnd()));
        let near = Mat::from_fn(n, n, |i, j| m[(i, j)] + c64::new(0.02 * rnd(), 0.02 * rnd()));
        let settings = DescentSettings { max_iterations: 200, ..DescentSettings::default() };
        let cold = upper_bound_quasi_newton(near.as_ref(), &bs, &settings).unwrap();
        let start = certify_upper_bound(m.as_ref(), cold.d.as_ref(), cold.d.as_ref(), cold.g.as_ref()).unwrap();
        let warm = upper_bound_quasi_newton_from(m.as_ref(), &bs, &settings, &cold.d, &cold.g).unwrap();
        let check = certify_upper_bound(m.as_ref(), warm.d.as_ref(), warm.d.as_ref(), warm.g.as_ref()).unwrap();
        assert!((warm.value - check).abs() <= 1e-12 * check, "{} is not its certificate {check}", warm.value);
        assert!(warm.value <= start * (1.0 + 1e-12), "warm {} above its start {start}", warm.value);
        let lower = crate::mu::lower::lower_bound(m.as_ref(), &bs, &crate::mu::MuSettings::default()).unwrap();
        assert!(warm.value >= lower.value * (1.0 - 1e-9), "upper {} below lower {}", warm.value, lower.value);
        let again = upper_bound_quasi_newton_from(near.as_ref(), &bs, &settings, &cold.d, &cold.g).unwrap();
        assert!(again.value <= cold.value * (1.0 + 1e-12));
        let small = Mat::<c64>::identity(n - 1, n - 1);
        assert!(upper_bound_quasi_newton_from(m.as_ref(), &bs, &settings, &small, &small).is_err());
    }

    /// `stop_below`: a target between the bound's start and its end stops the descent at a
    /// certified bound at or below the target, in fewer steps than the full descent; a target
    /// at or above the start returns the start (Osborne's D and its steepest steps) untouched.
    #[test]
    fn descent_stops_at_its_target() {
        let mut rng = crate::test_models::Rng(91);
        let bs = BlockStructure::from_mussv(&[[-3, 0], [-2, 0], [-2, 0]]).unwrap();
        let n = bs.delta_rows();
        let m = Mat::from_fn(n, n, |_, _| c64::new(rng.next(), rng.next()));
        let full = upper_bound_quasi_newton(m.as_ref(), &bs, &DescentSettings::default()).unwrap();
        let start =
            upper_bound_descent(m.as_ref(), &bs, &DescentSettings { max_iterations: 0, ..DescentSettings::default() })
                .unwrap();
        assert!(full.value < 0.9 * start.value, "no room for a target: {} from {}", full.value, start.value);
        let target = 0.5 * (full.value + start.value);
        let stopped = upper_bound_quasi_newton(
            m.as_ref(),
            &bs,
            &DescentSettings { stop_below: target, ..DescentSettings::default() },
        )
        .unwrap();
        let check =
            certify_upper_bound(m.as_ref(), stopped.d.as_ref(), stopped.d.as_ref(), stopped.g.as_ref()).unwrap();
        assert!((stopped.value - check).abs() <= 1e-12 * check);
        assert!(
            stopped.value <= target && stopped.value >= full.value * (1.0 - 1e-9),
            "{} for {target}",
            stopped.value
        );
        assert!(stopped.iterations < full.iterations, "{} steps, full {}", stopped.iterations, full.iterations);
        let above = DescentSettings { stop_below: 2.0 * start.value, ..DescentSettings::default() };
        let none = upper_bound_quasi_newton(m.as_ref(), &bs, &above).unwrap();
        assert_eq!((none.iterations, none.value), (start.iterations, start.value));
    }

    /// The real coordinates of the scalings: `pack_gradient` is the adjoint of `unpack`
    /// (⟨pack(∂D, ∂G), x⟩ = Re tr(∂D* X) + Re tr(∂G* G_x)), which makes the quasi-Newton's
    /// gradient the derivative along its own coordinates; and `block_sqrt` squares back to D.
    #[test]
    fn scaling_coordinates_and_block_square_root() {
        let mut rng = crate::test_models::XorShift(31);
        let mut rnd = || rng.centred();
        let bs = BlockStructure::from_mussv(&[[-3, 0], [2, 0], [2, 2], [-1, 0]]).unwrap();
        let n = bs.delta_rows();
        let (nd, ng) = coordinate_counts(&bs);
        assert_eq!((nd, ng), (9 + 4 + 1 + 1, 9 + 1));
        let x: Vec<f64> = (0..nd + ng).map(|_| rnd()).collect();
        let (xd, gx) = unpack(&x, &bs, n);
        // block-structured Hermitian "gradients": the structure's own shape, random entries
        let y: Vec<f64> = (0..nd + ng).map(|_| rnd()).collect();
        let (gd, gg) = unpack(&y, &bs, n);
        let mut packed = Vec::new();
        pack_gradient(&gd, &gg, &bs, &mut packed);
        let inner = |a: &Mat<c64>, b: &Mat<c64>| -> f64 {
            (0..n).flat_map(|r| (0..n).map(move |c| (r, c))).map(|(r, c)| (a[(r, c)].conj() * b[(r, c)]).re).sum()
        };
        let lhs: f64 = packed.iter().zip(&x).map(|(a, b)| a * b).sum();
        // the full block's D is d·I over 2 rows: its one coordinate carries the trace
        let rhs = inner(&gd, &xd) + inner(&gg, &gx);
        assert!((lhs - rhs).abs() <= 1e-12 * (1.0 + rhs.abs()), "{lhs} vs {rhs}");
        // T = D^{1/2}: T T = D and T T⁻¹ = I for a block-diagonal positive definite D
        let d = &xd * xd.adjoint() + Mat::<c64>::identity(n, n);
        let (t, ti) = block_sqrt(&d, &bs).unwrap();
        assert!((&t * &t - &d).norm_l2() <= 1e-12 * d.norm_l2());
        assert!((&t * &ti - Mat::<c64>::identity(n, n)).norm_l2() <= 1e-12);
    }
}
