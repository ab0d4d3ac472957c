//! Uncertain real parameters, parametric state-space models, and their linear fractional
//! (M–Δ) form with repeated real scalars.
//!
//! A parameter p ∈ [lo, hi] is normalised to δ ∈ [−1, 1] about the centre of its range,
//! p = c + h δ with c = (lo + hi)/2, h = (hi − lo)/2. An asymmetric range (a bending frequency
//! that can only drop by 15 %, say) is thus handled exactly: its nominal value sits at
//! δ_nom = (p_nom − c)/h ≠ 0, and the box δ ∈ [−1, 1] is the whole range, no more. Robust
//! stability margins k scale that box about its centre (Zhou, Doyle & Glover, *Robust and
//! Optimal Control*, 1996, §10.1; Skogestad & Postlethwaite, *Multivariable Feedback Control*,
//! 2nd ed., 2005, §7.4 and §8.2).
//!
//! A parametric model is a polynomial in δ,
//!
//! ```text
//! S(δ) = [A B; C D](δ) = S₀ + Σ_k δ^{e_k} S_k,      δ^{e} = Π_i δ_i^{e_i},
//! ```
//!
//! and its LFT is built term by term: each S_k is factored S_k = U_k V_k with the rank r_k of an
//! SVD (the low-rank factorisation that keeps the Δ blocks small: Morton & McAfoos 1985; Belcastro
//! 1998), and the monomial δ^{e_k} is realised by a chain of r_k-dimensional signals, one
//! multiplication by a δ_i per factor: z₁ = V_k [x; u], z_{j+1} = w_j = δ_{i_j} z_j, and
//! U_k w_{last} added to [ẋ; y]. Every occurrence of δ_i joins δ_i's repeated block, so
//!
//! ```text
//! [ẋ; z; y] = M [x; w; u],   w = Δ z,   Δ = diag(δ₁ I_{n₁}, …, δ_q I_{n_q}),
//! ```
//!
//! reproduces S(δ) exactly (the chains make M₂₂ nilpotent, so I − M₂₂Δ is invertible for every
//! δ and the LFT is well posed). Products of affine terms are monomials; the construction is the
//! star product of the elementary LFTs δ_i I, written out.

use faer::linalg::solvers::Solve;
use faer::Mat;

use crate::StateSpace;

/// Failures of an uncertain model.
#[derive(Debug, thiserror::Error)]
pub enum UncertainError {
    #[error("parameter `{name}`: {problem}")]
    Parameter { name: String, problem: String },
    #[error("term {term}: {problem}")]
    Term { term: usize, problem: String },
    #[error("{0}")]
    Dimension(String),
}

/// A real parameter with its nominal value and range.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertainParameter {
    pub name: String,
    pub nominal: f64,
    pub lo: f64,
    pub hi: f64,
}

impl UncertainParameter {
    /// A parameter in [lo, hi] (lo < hi, finite) with its nominal value inside the range.
    pub fn new(name: &str, nominal: f64, lo: f64, hi: f64) -> Result<Self, UncertainError> {
        let bad = |problem: String| UncertainError::Parameter { name: name.to_string(), problem };
        if !(nominal.is_finite() && lo.is_finite() && hi.is_finite()) {
            return Err(bad(format!("nominal {nominal}, range [{lo}, {hi}] must be finite")));
        }
        if lo >= hi {
            return Err(bad(format!("range [{lo}, {hi}] is empty: lo must be below hi")));
        }
        if nominal < lo || nominal > hi {
            return Err(bad(format!("nominal {nominal} outside its range [{lo}, {hi}]")));
        }
        Ok(Self { name: name.to_string(), nominal, lo, hi })
    }

    /// A relative range: nominal·(1 + rel_lo) to nominal·(1 + rel_hi), e.g. (−0.15, 0).
    pub fn relative(name: &str, nominal: f64, rel_lo: f64, rel_hi: f64) -> Result<Self, UncertainError> {
        let (a, b) = (nominal * (1.0 + rel_lo), nominal * (1.0 + rel_hi));
        Self::new(name, nominal, a.min(b), a.max(b))
    }

    pub fn centre(&self) -> f64 {
        0.5 * (self.lo + self.hi)
    }

    pub fn half_width(&self) -> f64 {
        0.5 * (self.hi - self.lo)
    }

    /// p(δ) = c + h δ.
    pub fn value(&self, delta: f64) -> f64 {
        self.centre() + self.half_width() * delta
    }

    /// δ(p), the inverse of [`value`](Self::value).
    pub fn delta_of(&self, value: f64) -> f64 {
        (value - self.centre()) / self.half_width()
    }

    /// δ of the nominal value (0 only for a range centred on it).
    pub fn nominal_delta(&self) -> f64 {
        self.delta_of(self.nominal)
    }
}

/// One term δ^{exponents} · matrix of a parametric model.
#[derive(Debug, Clone)]
pub struct Monomial {
    /// One exponent per parameter.
    pub exponents: Vec<u32>,
    /// (n + p) × (n + m), the layout of S₀.
    pub matrix: Mat<f64>,
}

/// S(δ) = [A B; C D](δ) = S₀ + Σ_k δ^{e_k} S_k.
#[derive(Debug, Clone)]
pub struct ParametricModel {
    pub parameters: Vec<UncertainParameter>,
    pub n_states: usize,
    pub n_inputs: usize,
    pub n_outputs: usize,
    /// (n + p) × (n + m): [A B; C D] at δ = 0 (the centre of every range).
    pub s0: Mat<f64>,
    pub terms: Vec<Monomial>,
}

impl ParametricModel {
    /// Checks the shapes of S₀ and every term.
    pub fn new(
        parameters: Vec<UncertainParameter>,
        n_states: usize,
        s0: Mat<f64>,
        terms: Vec<Monomial>,
    ) -> Result<Self, UncertainError> {
        if s0.nrows() < n_states || s0.ncols() < n_states {
            return Err(UncertainError::Dimension(format!(
                "S0 is {}x{}, smaller than the {n_states} states",
                s0.nrows(),
                s0.ncols()
            )));
        }
        for (k, t) in terms.iter().enumerate() {
            if t.exponents.len() != parameters.len() {
                return Err(UncertainError::Term {
                    term: k,
                    problem: format!("{} exponents for {} parameters", t.exponents.len(), parameters.len()),
                });
            }
            if t.matrix.nrows() != s0.nrows() || t.matrix.ncols() != s0.ncols() {
                return Err(UncertainError::Term {
                    term: k,
                    problem: format!(
                        "matrix is {}x{}, S0 is {}x{}",
                        t.matrix.nrows(),
                        t.matrix.ncols(),
                        s0.nrows(),
                        s0.ncols()
                    ),
                });
            }
            if t.exponents.iter().all(|&e| e == 0) {
                return Err(UncertainError::Term { term: k, problem: "a constant term belongs in S0".into() });
            }
        }
        let (n_outputs, n_inputs) = (s0.nrows() - n_states, s0.ncols() - n_states);
        Ok(Self { parameters, n_states, n_inputs, n_outputs, s0, terms })
    }

    /// S(δ), directly from the polynomial.
    pub fn eval(&self, delta: &[f64]) -> Mat<f64> {
        let mut s = self.s0.clone();
        for t in &self.terms {
            let c: f64 = t.exponents.iter().zip(delta).map(|(&e, &d)| d.powi(e as i32)).product();
            s += &t.matrix * faer::Scale(c);
        }
        s
    }

    /// A model quadratic in each parameter, with bilinear cross terms when `cross`, fitted to
    /// `sample(δ)` through the points δ = 0, ±e_i (and ±e_i ± e_j): exact for any model of that
    /// form, an interpolation otherwise (whose error at other δ the caller should measure).
    pub fn fit_quadratic(
        parameters: Vec<UncertainParameter>,
        n_states: usize,
        cross: bool,
        mut sample: impl FnMut(&[f64]) -> Result<Mat<f64>, UncertainError>,
    ) -> Result<Self, UncertainError> {
        let q = parameters.len();
        let at = |i: usize, v: f64| -> Vec<f64> { (0..q).map(|k| if k == i { v } else { 0.0 }).collect() };
        let s0 = sample(&vec![0.0; q])?;
        let mut terms = Vec::new();
        let unit = |i: usize, e: u32| -> Vec<u32> { (0..q).map(|k| if k == i { e } else { 0 }).collect() };
        for i in 0..q {
            let (plus, minus) = (sample(&at(i, 1.0))?, sample(&at(i, -1.0))?);
            let linear = (&plus - &minus) * faer::Scale(0.5);
            let quadratic = (&plus + &minus - &s0 * faer::Scale(2.0)) * faer::Scale(0.5);
            terms.push(Monomial { exponents: unit(i, 1), matrix: linear });
            terms.push(Monomial { exponents: unit(i, 2), matrix: quadratic });
        }
        if cross {
            for i in 0..q {
                for j in i + 1..q {
                    let pt = |a: f64, b: f64| -> Vec<f64> {
                        (0..q)
                            .map(|k| {
                                if k == i {
                                    a
                                } else if k == j {
                                    b
                                } else {
                                    0.0
                                }
                            })
                            .collect()
                    };
                    let (pp, pm, mp, mm) = (
                        sample(&pt(1.0, 1.0))?,
                        sample(&pt(1.0, -1.0))?,
                        sample(&pt(-1.0, 1.0))?,
                        sample(&pt(-1.0, -1.0))?,
                    );
                    let bilinear = (&pp - &pm - &mp + &mm) * faer::Scale(0.25);
                    let exponents = (0..q).map(|k| u32::from(k == i || k == j)).collect();
                    terms.push(Monomial { exponents, matrix: bilinear });
                }
            }
        }
        // Terms that vanish (a parameter that does not enter) are dropped.
        let scale = s0.norm_l2().max(f64::MIN_POSITIVE);
        terms.retain(|t| t.matrix.norm_l2() > 1e-14 * scale);
        Self::new(parameters, n_states, s0, terms)
    }

    /// The LFT of the model (module comment). A term that involves parameters I keeps the
    /// singular values above `rank_tol` times the largest singular value of all the terms that
    /// involve any parameter of I: with 0 the LFT is exact; a model sampled from numerical
    /// linearisations carries full-rank noise in every term, and quadratic or cross terms can be
    /// negligible beside the linear one of the same parameter, which a small threshold removes
    /// (the caller measures what the truncation costs: [`Lft::close`] against
    /// [`ParametricModel::eval`]). Measuring each term against its own parameters, not against
    /// ‖S₀‖, keeps a parameter whose effect is small in norm but decisive (the roll rate's
    /// gyroscopic coupling beside the bending stiffness).
    pub fn to_lft(&self, rank_tol: f64) -> Result<Lft, UncertainError> {
        let (rows, cols) = (self.s0.nrows(), self.s0.ncols());
        let mut svds = Vec::with_capacity(self.terms.len());
        for (k, t) in self.terms.iter().enumerate() {
            let svd =
                t.matrix.thin_svd().map_err(|e| UncertainError::Term { term: k, problem: format!("SVD: {e:?}") })?;
            let s = svd.S().column_vector();
            let s_max = (0..s.nrows()).map(|i| s[i]).fold(0.0_f64, f64::max);
            svds.push((svd, s_max));
        }
        let q = self.parameters.len();
        let mut parameter_scale = vec![0.0_f64; q];
        for (t, (_, s_max)) in self.terms.iter().zip(&svds) {
            for (i, &e) in t.exponents.iter().enumerate() {
                if e > 0 {
                    parameter_scale[i] = parameter_scale[i].max(*s_max);
                }
            }
        }
        // Chains: the parameter of each occurrence, and U, V with S_k ≈ U V.
        struct Chain {
            params: Vec<usize>,
            u: Mat<f64>,
            v: Mat<f64>,
        }
        let mut chains = Vec::new();
        for (t, (svd, _)) in self.terms.iter().zip(&svds) {
            let s = svd.S().column_vector();
            let reference = t
                .exponents
                .iter()
                .enumerate()
                .filter(|(_, &e)| e > 0)
                .map(|(i, _)| parameter_scale[i])
                .fold(0.0_f64, f64::max);
            let threshold = rank_tol * reference;
            let r = (0..s.nrows()).filter(|&i| s[i] > threshold).count();
            if r == 0 {
                continue;
            }
            let (uu, vv) = (svd.U(), svd.V());
            let u = Mat::from_fn(rows, r, |i, j| uu[(i, j)] * s[j].sqrt());
            let v = Mat::from_fn(r, cols, |i, j| vv[(j, i)] * s[i].sqrt());
            let params: Vec<usize> =
                t.exponents.iter().enumerate().flat_map(|(i, &e)| std::iter::repeat_n(i, e as usize)).collect();
            chains.push(Chain { params, u, v });
        }
        // Slots in Δ, grouped by parameter: block sizes, then each occurrence's offset.
        let mut sizes = vec![0usize; q];
        for c in &chains {
            for &p in &c.params {
                sizes[p] += c.u.ncols();
            }
        }
        let mut start = vec![0usize; q];
        for i in 1..q {
            start[i] = start[i - 1] + sizes[i - 1];
        }
        let nw: usize = sizes.iter().sum();
        let mut fill = start.clone();
        let (n, m, p) = (self.n_states, self.n_inputs, self.n_outputs);
        // M partitioned [x; w; u] → [ẋ; z; y]; S₀'s rows and columns are split around the Δ channel.
        let mut mm = Mat::<f64>::zeros(n + nw + p, n + nw + m);
        let row_of = |r: usize| if r < n { r } else { r + nw };
        let col_of = |c: usize| if c < n { c } else { c + nw };
        for i in 0..rows {
            for j in 0..cols {
                mm[(row_of(i), col_of(j))] = self.s0[(i, j)];
            }
        }
        for c in &chains {
            let r = c.u.ncols();
            let slots: Vec<usize> = c
                .params
                .iter()
                .map(|&pi| {
                    let s = fill[pi];
                    fill[pi] += r;
                    s
                })
                .collect();
            // z of the first occurrence = V [x; u]
            for a in 0..r {
                for j in 0..cols {
                    mm[(n + slots[0] + a, col_of(j))] = c.v[(a, j)];
                }
            }
            // z of occurrence j+1 = w of occurrence j
            for pair in slots.windows(2) {
                for a in 0..r {
                    mm[(n + pair[1] + a, n + pair[0] + a)] = 1.0;
                }
            }
            // [ẋ; y] += U w of the last occurrence
            let last = *slots.last().expect("a monomial has a factor");
            for i in 0..rows {
                for a in 0..r {
                    mm[(row_of(i), n + last + a)] += c.u[(i, a)];
                }
            }
        }
        let blocks = (0..q).filter(|&i| sizes[i] > 0).map(|i| (i, sizes[i])).collect();
        Ok(Lft {
            m: mm,
            n_states: n,
            n_inputs: m,
            n_outputs: p,
            n_delta: nw,
            blocks,
            parameters: self.parameters.clone(),
        })
    }
}

/// [ẋ; z; y] = M [x; w; u] with w = Δ z, Δ = diag(δ_i I_{size}) over `blocks`, in that order.
#[derive(Debug, Clone)]
pub struct Lft {
    pub m: Mat<f64>,
    pub n_states: usize,
    pub n_inputs: usize,
    pub n_outputs: usize,
    pub n_delta: usize,
    /// (parameter index, repetition) in the order of Δ's diagonal.
    pub blocks: Vec<(usize, usize)>,
    pub parameters: Vec<UncertainParameter>,
}

impl Lft {
    /// Δ for the normalised parameters δ.
    pub fn delta_matrix(&self, delta: &[f64]) -> Mat<f64> {
        let mut d = Mat::<f64>::zeros(self.n_delta, self.n_delta);
        let mut k = 0;
        for &(p, size) in &self.blocks {
            for _ in 0..size {
                d[(k, k)] = delta[p];
                k += 1;
            }
        }
        d
    }

    /// The upper LFT F_u(M, Δ): [A B; C D] with the loop through Δ closed.
    pub fn close(&self, delta: &[f64]) -> Result<Mat<f64>, UncertainError> {
        let (n, nw) = (self.n_states, self.n_delta);
        let (rows, cols) = (self.m.nrows(), self.m.ncols());
        let keep_r: Vec<usize> = (0..rows).filter(|&i| i < n || i >= n + nw).collect();
        let keep_c: Vec<usize> = (0..cols).filter(|&j| j < n || j >= n + nw).collect();
        let m11 = Mat::from_fn(keep_r.len(), keep_c.len(), |i, j| self.m[(keep_r[i], keep_c[j])]);
        if nw == 0 {
            return Ok(m11);
        }
        let m12 = Mat::from_fn(keep_r.len(), nw, |i, j| self.m[(keep_r[i], n + j)]);
        let m21 = Mat::from_fn(nw, keep_c.len(), |i, j| self.m[(n + i, keep_c[j])]);
        let m22 = Mat::from_fn(nw, nw, |i, j| self.m[(n + i, n + j)]);
        let d = self.delta_matrix(delta);
        // (I − M₂₂Δ)⁻¹ M₂₁
        let lhs = Mat::<f64>::identity(nw, nw) - &m22 * &d;
        let x = lhs.partial_piv_lu().solve(&m21);
        if !x.norm_l2().is_finite() {
            return Err(UncertainError::Dimension("I − M22 Δ is singular: the LFT is not well posed".into()));
        }
        Ok(&m11 + &m12 * &d * &x)
    }

    /// The system Δ sees when only the state equation is uncertain (stability analysis):
    /// M(s) = C_z (sI − A)⁻¹ B_w + D_zw, with ẋ = A x + B_w w, z = C_z x + D_zw w. A(δ) is
    /// stable for all δ in the box scaled by k exactly when µ_Δ(M(jω)) < 1/k for every ω
    /// (Zhou, Doyle & Glover 1996, Thm 11.8, with the nominal A stable).
    pub fn stability_system(&self) -> Result<StateSpace, UncertainError> {
        let (n, nw) = (self.n_states, self.n_delta);
        let a = Mat::from_fn(n, n, |i, j| self.m[(i, j)]);
        let b = Mat::from_fn(n, nw, |i, j| self.m[(i, n + j)]);
        let c = Mat::from_fn(nw, n, |i, j| self.m[(n + i, j)]);
        let d = Mat::from_fn(nw, nw, |i, j| self.m[(n + i, n + j)]);
        StateSpace::unnamed(a, b, c, d).map_err(|e| UncertainError::Dimension(e.to_string()))
    }

    /// The structure of Δ as MATLAB's mussv writes it: [−size, 0] per repeated real block.
    pub fn mussv_blocks(&self) -> Vec<[i64; 2]> {
        self.blocks.iter().map(|&(_, s)| [-(s as i64), 0]).collect()
    }
}

/// ẋ = A(δ) x for the damped oscillator ẍ + (2ζω − c δ₂) ẋ + ω²(1 + a δ₁) x = 0: δ₁ moves the
/// stiffness (which cannot destabilise it), δ₂ the damping (which can, at δ₂ = 2ζω/c). The
/// closed-form test case of the robust-margin and crossing tests.
#[cfg(test)]
pub(crate) fn damped_oscillator(w: f64, z: f64, a: f64, c: f64) -> ParametricModel {
    let params = vec![
        UncertainParameter::new("stiffness", 0.0, -1.0, 1.0).expect("valid range"),
        UncertainParameter::new("damping", 0.0, -1.0, 1.0).expect("valid range"),
    ];
    let a0 = Mat::from_fn(2, 2, |i, j| [[0.0, 1.0], [-w * w, -2.0 * z * w]][i][j]);
    let a1 = Mat::from_fn(2, 2, |i, j| if (i, j) == (1, 0) { -w * w * a } else { 0.0 });
    let a2 = Mat::from_fn(2, 2, |i, j| if (i, j) == (1, 1) { c } else { 0.0 });
    ParametricModel::new(
        params,
        2,
        a0,
        vec![Monomial { exponents: vec![1, 0], matrix: a1 }, Monomial { exponents: vec![0, 1], matrix: a2 }],
    )
    .expect("consistent terms")
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::DenseSolveCore;

    /// Deterministic pseudo-random numbers in [−1, 1) (the shared xorshift), so failures
    /// reproduce.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            let mut x = crate::test_models::XorShift(self.0);
            let value = x.uniform();
            self.0 = x.0;
            value
        }
        fn mat(&mut self, r: usize, c: usize) -> Mat<f64> {
            Mat::from_fn(r, c, |_, _| self.next())
        }
    }

    fn params(q: usize) -> Vec<UncertainParameter> {
        (0..q).map(|i| UncertainParameter::new(&format!("p{i}"), 0.0, -1.0, 1.0).unwrap()).collect()
    }

    /// A rank-deficient random matrix (rank r).
    fn low_rank(rng: &mut Rng, rows: usize, cols: usize, r: usize) -> Mat<f64> {
        &rng.mat(rows, r) * &rng.mat(r, cols)
    }

    #[test]
    fn asymmetric_ranges_normalise_about_their_centre() {
        // A bending frequency of 20 rad/s that may drop by 15 %: [17, 20], nominal at δ = +1.
        let w = UncertainParameter::relative("omega", 20.0, -0.15, 0.0).unwrap();
        assert_eq!((w.lo, w.hi), (17.0, 20.0));
        assert!((w.nominal_delta() - 1.0).abs() < 1e-15);
        assert!((w.value(-1.0) - 17.0).abs() < 1e-12 && (w.value(0.0) - 18.5).abs() < 1e-12);
        assert!((w.delta_of(w.value(0.37)) - 0.37).abs() < 1e-15);
        assert!(UncertainParameter::new("x", 2.0, 0.0, 1.0).unwrap_err().to_string().contains("outside"));
        assert!(UncertainParameter::new("x", 0.0, 1.0, 1.0).unwrap_err().to_string().contains("empty"));
        assert!(UncertainParameter::new("x", f64::NAN, 0.0, 1.0).is_err());
    }

    /// The LFT reproduces a polynomial model (affine, quadratic, bilinear and cubic terms, low
    /// rank) at random δ to 1e-9, with Δ blocks of the sizes the ranks predict.
    #[test]
    fn lft_reproduces_the_parametric_model() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let (n, m, p) = (5, 2, 3);
        let s0 = rng.mat(n + p, n + m);
        let terms = vec![
            Monomial { exponents: vec![1, 0, 0], matrix: low_rank(&mut rng, n + p, n + m, 2) },
            Monomial { exponents: vec![0, 1, 0], matrix: low_rank(&mut rng, n + p, n + m, 1) },
            Monomial { exponents: vec![2, 0, 0], matrix: low_rank(&mut rng, n + p, n + m, 1) },
            Monomial { exponents: vec![1, 1, 0], matrix: low_rank(&mut rng, n + p, n + m, 2) },
            Monomial { exponents: vec![0, 0, 3], matrix: low_rank(&mut rng, n + p, n + m, 1) },
        ];
        let model = ParametricModel::new(params(3), n, s0, terms).unwrap();
        let lft = model.to_lft(1e-12).unwrap();
        // δ0 occurs in terms 0 (rank 2), 2 (twice, rank 1), 3 (rank 2): 6; δ1 in 1 and 3: 3; δ2: 3.
        assert_eq!(lft.blocks, vec![(0, 6), (1, 3), (2, 3)]);
        assert_eq!(lft.mussv_blocks(), vec![[-6, 0], [-3, 0], [-3, 0]]);
        for _ in 0..50 {
            let delta: Vec<f64> = (0..3).map(|_| 1.5 * rng.next()).collect();
            let direct = model.eval(&delta);
            let via_lft = lft.close(&delta).unwrap();
            let err = (&direct - &via_lft).norm_l2() / direct.norm_l2();
            assert!(err <= 1e-9, "δ = {delta:?}: relative error {err:e}");
        }
    }

    /// Fitting is exact on a model that is quadratic with bilinear cross terms.
    #[test]
    fn quadratic_fit_is_exact_on_quadratic_models() {
        let mut rng = Rng(12345);
        let (n, m, p) = (3, 1, 1);
        let truth = ParametricModel::new(
            params(2),
            n,
            rng.mat(n + p, n + m),
            vec![
                Monomial { exponents: vec![1, 0], matrix: rng.mat(n + p, n + m) },
                Monomial { exponents: vec![0, 2], matrix: rng.mat(n + p, n + m) },
                Monomial { exponents: vec![1, 1], matrix: rng.mat(n + p, n + m) },
            ],
        )
        .unwrap();
        let fitted = ParametricModel::fit_quadratic(params(2), n, true, |d| Ok(truth.eval(d))).unwrap();
        for _ in 0..20 {
            let d = [rng.next(), rng.next()];
            let err = (&truth.eval(&d) - &fitted.eval(&d)).norm_l2() / truth.eval(&d).norm_l2();
            assert!(err < 1e-12, "{err:e}");
        }
        // Without cross terms the bilinear part is missed, and the error shows it.
        let separable = ParametricModel::fit_quadratic(params(2), n, false, |d| Ok(truth.eval(d))).unwrap();
        let d = [0.7, -0.6];
        assert!((&truth.eval(&d) - &separable.eval(&d)).norm_l2() > 1e-3);
    }

    /// The stability system's loop closed with Δ gives back A(δ): eigenvalues of A(δ) computed
    /// two ways.
    #[test]
    fn stability_system_closes_to_the_state_matrix() {
        let mut rng = Rng(777);
        let n = 4;
        let model = ParametricModel::new(
            params(2),
            n,
            rng.mat(n, n),
            vec![
                Monomial { exponents: vec![1, 0], matrix: low_rank(&mut rng, n, n, 1) },
                Monomial { exponents: vec![1, 1], matrix: low_rank(&mut rng, n, n, 1) },
            ],
        )
        .unwrap();
        let lft = model.to_lft(0.0).unwrap();
        let sys = lft.stability_system().unwrap();
        let delta = [0.4, -0.8];
        let d = lft.delta_matrix(&delta);
        // A + B_w Δ (I − D Δ)⁻¹ C_z
        let inv = (Mat::<f64>::identity(lft.n_delta, lft.n_delta) - &sys.d * &d).partial_piv_lu().inverse();
        let closed = &sys.a + &sys.b * &d * &inv * &sys.c;
        let err = (&closed - &model.eval(&delta)).norm_l2();
        assert!(err < 1e-12, "{err:e}");
    }
}
