//! Free-free lateral bending modes of a slender launcher, modelled as an
//! Euler-Bernoulli beam and discretised by 2-node Hermite cubic finite
//! elements (DOFs per node: lateral displacement w and slope dw/dη).
//!
//! Station coordinate η runs from the nose (η = `eta_m[0]`) rearward to the
//! tail (η = `eta_m.last()`), in metres.
//!
//! Eigensolver: the few lowest modes of K φ = ω² M φ are found by subspace
//! iteration on the shifted, inverted pencil M φ = ν (K + σM) φ,
//! ν = 1/(ω² + σ), with Rayleigh-Ritz projection and a Sturm-sequence count
//! proving that no mode below the last one returned was missed (Bathe,
//! *Finite Element Procedures*, 1996, §11.6). K and M are banded
//! (half-bandwidth 3), so the factorisation and solves cost O(N); faer solves
//! the small dense projected problem (Cholesky, then its self-adjoint
//! eigensolver).
//!
//! Why not the dense reduction L⁻¹ K L⁻ᵀ (M = L Lᵀ) with a full symmetric
//! eigensolver on all N = 2(elements + 1) DOFs: (1) with faer it took ~6 ms
//! for N = 162 (3 ms without vectors) on the 2-core development machine,
//! over the 2 ms budget; (2) its eigenvalues span 0 … ω²_max and the
//! solver's error is absolute, ~ε ω²_max (measured ~1e4 times worse on
//! faer's divide-and-conquer path, used above 128 DOFs): at 160 elements the
//! rigid-body eigenvalues came out at 2 % of ω₁². Inverted, the wanted modes
//! are the *largest* ν, so such an absolute error is a small relative one.
//!
//! Accuracy: cubic elements converge as h⁴ in ω (uniform beam, 60 elements:
//! 3e-8, 2e-7, 8e-7 relative on the first three). A point mass inside an
//! element (a jump in shear there, and in moment if it has pitch inertia)
//! slows this, to between O(h) and O(h²) for a mode dominated by a large
//! pitch inertia. Rounding grows as h⁻⁴: negligible below ~200 elements,
//! ~1e-8 at 320, 1e-7 to 1e-5 at 1000 to 2000, so very fine meshes gain
//! nothing.

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::{Accum, Mat, Par, Side};

/// A rigid mass attached to the beam at one station.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass {
    pub eta_m: f64,
    pub mass_kg: f64,
    /// Pitch moment of inertia about its own centre of mass, kg m².
    pub pitch_inertia_kg_m2: f64,
}

/// Beam property table: `line_mass_kg_m` and `ei_n_m2` are given at the
/// stations `eta_m` and vary linearly in between.
#[derive(Debug, Clone, PartialEq)]
pub struct Beam {
    pub eta_m: Vec<f64>,
    pub line_mass_kg_m: Vec<f64>,
    pub ei_n_m2: Vec<f64>,
    pub point_masses: Vec<PointMass>,
}

/// Uniform finite-element mesh: `n_elements` equal elements from the nose
/// station to the tail station, nodes `0..=n_elements`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamMesh {
    start_m: f64,
    end_m: f64,
    n_elements: usize,
}

impl BeamMesh {
    fn new(start_m: f64, end_m: f64, n_elements: usize) -> Result<Self, BeamError> {
        if n_elements == 0 {
            return Err(BeamError::NoElements);
        }
        Ok(Self { start_m, end_m, n_elements })
    }
    pub fn n_elements(&self) -> usize {
        self.n_elements
    }
    pub fn n_nodes(&self) -> usize {
        self.n_elements + 1
    }
    pub fn element_length_m(&self) -> f64 {
        (self.end_m - self.start_m) / self.n_elements as f64
    }
    /// Station of node `i` (the last node is exactly `end_m`, no rounding).
    pub fn node_eta_m(&self, i: usize) -> f64 {
        if i == self.n_elements {
            self.end_m
        } else {
            self.start_m + i as f64 * self.element_length_m()
        }
    }
    /// Element containing `eta_m` and the local coordinate ξ = (η − η_e)/h.
    /// Outside the mesh the end element is returned with ξ outside [0, 1],
    /// so its cubic is extrapolated.
    fn locate(&self, eta_m: f64) -> (usize, f64) {
        let t = (eta_m - self.start_m) / self.element_length_m();
        // `as usize` saturates (negative and NaN give 0).
        let e = (t.floor().max(0.0) as usize).min(self.n_elements - 1);
        (e, t - e as f64)
    }
}

/// One flexible bending mode.
///
/// Normalisation: max |φ| over the mesh nodes is 1, with the sign chosen so
/// that φ at the nose is positive (if φ(nose) vanishes to 1e-9, the nose
/// slope is made positive instead).
#[derive(Debug, Clone, PartialEq)]
pub struct BendingMode {
    pub omega_rad_s: f64,
    /// ∫ m φ² dη + Σ (m_p φ(η_p)² + J_p φ'(η_p)²), i.e. φᵀ M φ, in kg
    /// (φ is dimensionless with the normalisation above).
    pub generalized_mass_kg: f64,
    mesh: BeamMesh,
    node_phi: Vec<f64>,
    node_dphi_deta: Vec<f64>,
}

impl BendingMode {
    pub fn mesh(&self) -> &BeamMesh {
        &self.mesh
    }
    /// φ at the mesh nodes.
    pub fn node_phi(&self) -> &[f64] {
        &self.node_phi
    }
    /// dφ/dη at the mesh nodes, 1/m.
    pub fn node_dphi_deta(&self) -> &[f64] {
        &self.node_dphi_deta
    }
    /// Nodal DOFs of element `e` in the scaled form (w, h w') used by the
    /// shape functions below.
    fn element_dofs(&self, e: usize) -> [f64; 4] {
        let h = self.mesh.element_length_m();
        [self.node_phi[e], h * self.node_dphi_deta[e], self.node_phi[e + 1], h * self.node_dphi_deta[e + 1]]
    }
    /// Mode shape at `eta_m` by Hermite interpolation inside the element
    /// (cubic extrapolation of the end element outside the beam).
    pub fn phi(&self, eta_m: f64) -> f64 {
        let (e, xi) = self.mesh.locate(eta_m);
        dot4(&shape(xi), &self.element_dofs(e))
    }
    /// Slope dφ/dη at `eta_m`, 1/m.
    pub fn dphi_deta(&self, eta_m: f64) -> f64 {
        let (e, xi) = self.mesh.locate(eta_m);
        dot4(&shape_d1(xi), &self.element_dofs(e)) / self.mesh.element_length_m()
    }
}

#[derive(Debug, thiserror::Error)]
pub enum BeamError {
    #[error("property table lengths differ: eta_m {eta}, line_mass_kg_m {line_mass}, ei_n_m2 {ei}")]
    LengthMismatch { eta: usize, line_mass: usize, ei: usize },
    #[error("property table needs at least 2 stations, got {0}")]
    TooFewStations(usize),
    #[error("{field}[{index}] = {value} is not finite")]
    NotFinite { field: &'static str, index: usize, value: f64 },
    #[error("eta_m[0] = {0} m is negative (stations start at the nose, η >= 0)")]
    NegativeStart(f64),
    #[error("eta_m[{index}] = {value} m does not exceed the previous station {previous} m")]
    NotIncreasing { index: usize, value: f64, previous: f64 },
    #[error("line_mass_kg_m[{index}] = {value} kg/m is negative")]
    NegativeMass { index: usize, value: f64 },
    #[error("ei_n_m2[{index}] = {value} N m^2 is not positive")]
    NonPositiveStiffness { index: usize, value: f64 },
    #[error("point_masses[{index}].eta_m = {value} m is outside the beam [{start}, {end}] m")]
    PointMassOutside { index: usize, value: f64, start: f64, end: f64 },
    #[error("point_masses[{index}].{field} = {value} is negative")]
    NegativePointMass { index: usize, field: &'static str, value: f64 },
    #[error("the mesh needs at least 1 element")]
    NoElements,
    #[error("K + σM is not positive definite: the beam has no mass, or none that the rigid-body modes move")]
    NotPositiveDefinite,
    #[error("eigensolver breakdown on the projected problem")]
    EigenSolverFailed,
    #[error("subspace iteration did not converge in {iterations} iterations")]
    NotConverged { iterations: usize },
    #[error("Sturm check: {counted} eigenvalues below ω² = {omega2:e} (rad/s)², {expected} found: a mode was missed")]
    SturmCheckFailed { expected: usize, counted: usize, omega2: f64 },
    #[error("expected 2 rigid-body modes with ω² ≈ 0, found ω² = {lambda0:e}, {lambda1:e} against first flexible {lambda2:e} (rad/s)²")]
    RigidModesNotFound { lambda0: f64, lambda1: f64, lambda2: f64 },
    #[error("{requested} flexible modes requested, {n_elements} elements give only {available}")]
    TooFewModes { requested: usize, available: usize, n_elements: usize },
}

/// Number of rigid-body modes of a free-free beam (lateral translation and
/// pitch rotation).
const RIGID_MODES: usize = 2;
/// The rigid modes' ω² must be below this fraction of the first flexible ω²;
/// computed, they are rounding noise ~1e-12 ω₁².
const RIGID_TOL: f64 = 1e-3;
/// Subspace iteration stops when no flexible M-normalised Ritz vector moved
/// more than this (M-norm) in the last iteration; the error left in the
/// vectors is then of this order, and in ω² of its square.
const VECTOR_TOL: f64 = 1e-10;
const MAX_ITERATIONS: usize = 100;
/// Stored lower band width: DOF i couples with DOFs i-3 ..= i+3 (two DOFs per
/// node, elements joining neighbouring nodes).
const BAND: usize = 4;

/// Symmetric band matrix, lower band stored by row: `rows[i][d]` = A[i, i-d].
#[derive(Debug, Clone)]
struct BandMatrix {
    rows: Vec<[f64; BAND]>,
}

impl BandMatrix {
    fn zeros(n: usize) -> Self {
        Self { rows: vec![[0.0; BAND]; n] }
    }
    /// A[dof0 + i, dof0 + j] += scale · a_i a_j
    fn add_outer(&mut self, dof0: usize, scale: f64, a: &[f64; 4]) {
        for i in 0..4 {
            for j in 0..=i {
                self.rows[dof0 + i][i - j] += scale * a[i] * a[j];
            }
        }
    }
    /// self + scale · other
    fn plus_scaled(&self, scale: f64, other: &Self) -> Self {
        let rows = self.rows.iter().zip(&other.rows);
        Self { rows: rows.map(|(a, b)| std::array::from_fn(|d| a[d] + scale * b[d])).collect() }
    }
    /// y = A x
    fn mul(&self, x: &[f64], y: &mut [f64]) {
        for (i, row) in self.rows.iter().enumerate() {
            y[i] = row[0] * x[i];
            for d in 1..BAND.min(i + 1) {
                y[i] += row[d] * x[i - d];
                y[i - d] += row[d] * x[i];
            }
        }
    }
    /// Band Cholesky A = L Lᵀ, L in the same storage; None if A is not
    /// positive definite.
    fn cholesky(mut self) -> Option<Self> {
        for i in 0..self.rows.len() {
            let k0 = i.saturating_sub(BAND - 1);
            for j in k0..=i {
                let mut s = self.rows[i][i - j];
                for k in k0..j {
                    s -= self.rows[i][i - k] * self.rows[j][j - k];
                }
                if j < i {
                    self.rows[i][i - j] = s / self.rows[j][0];
                } else if s > 0.0 {
                    self.rows[i][0] = s.sqrt();
                } else {
                    return None;
                }
            }
        }
        Some(self)
    }
    /// x ← (L Lᵀ)⁻¹ x, with self holding the Cholesky factor L.
    fn cholesky_solve(&self, x: &mut [f64]) {
        let n = self.rows.len();
        for i in 0..n {
            let k0 = i.saturating_sub(BAND - 1);
            let s: f64 = (k0..i).map(|k| self.rows[i][i - k] * x[k]).sum();
            x[i] = (x[i] - s) / self.rows[i][0];
        }
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n.min(i + BAND)).map(|k| self.rows[k][k - i] * x[k]).sum();
            x[i] = (x[i] - s) / self.rows[i][0];
        }
    }
    /// Number of negative pivots of A = L D Lᵀ, which by Sylvester's law of
    /// inertia is the number of negative eigenvalues of A. Applied to
    /// A = K − μM it counts the eigenvalues ω² < μ of the pencil: the Sturm
    /// sequence check of Bathe §11.6.
    fn negative_pivots(mut self) -> usize {
        let mut count = 0;
        for i in 0..self.rows.len() {
            let k0 = i.saturating_sub(BAND - 1);
            // u[i - j] = L[i, j] D_j; rows j < i already hold L (off-diagonal) and D.
            let mut u = [0.0; BAND];
            for j in k0..i {
                let s: f64 = (k0..j).map(|k| u[i - k] * self.rows[j][j - k]).sum();
                u[i - j] = self.rows[i][i - j] - s;
            }
            let mut pivot = self.rows[i][0];
            for j in k0..i {
                let l_ij = u[i - j] / self.rows[j][0];
                pivot -= u[i - j] * l_ij;
                self.rows[i][i - j] = l_ij;
            }
            self.rows[i][0] = pivot;
            count += usize::from(pivot < 0.0);
        }
        count
    }
}

/// 4-point Gauss-Legendre rule on [-1, 1] (Abramowitz & Stegun, Table 25.4,
/// p. 916): exact to degree 7, i.e. for the consistent-mass integrand
/// (cubic × cubic × linear m) on each sub-interval where m is linear.
pub(crate) const GAUSS4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

// Hermite cubic shape functions on ξ ∈ [0, 1] for the DOFs (w₁, h w'₁, w₂, h w'₂).
// The slope DOF is carried as h·w' so that all four DOFs have the dimension of
// length and the shape functions do not depend on h.
fn shape(xi: f64) -> [f64; 4] {
    let (x2, x3) = (xi * xi, xi * xi * xi);
    [1.0 - 3.0 * x2 + 2.0 * x3, xi - 2.0 * x2 + x3, 3.0 * x2 - 2.0 * x3, x3 - x2]
}
fn shape_d1(xi: f64) -> [f64; 4] {
    let x2 = xi * xi;
    [6.0 * (x2 - xi), 1.0 - 4.0 * xi + 3.0 * x2, 6.0 * (xi - x2), 3.0 * x2 - 2.0 * xi]
}
fn shape_d2(xi: f64) -> [f64; 4] {
    [12.0 * xi - 6.0, 6.0 * xi - 4.0, 6.0 - 12.0 * xi, 6.0 * xi - 2.0]
}
fn dot4(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
impl Beam {
    /// Checks the property table (equal lengths, >= 2 stations, finite,
    /// stations strictly increasing from >= 0, line mass >= 0, EI > 0) and the
    /// point masses (finite, on the beam, mass and inertia >= 0). The error
    /// names the first offending field, index and value.
    pub fn validate(&self) -> Result<(), BeamError> {
        let n = self.eta_m.len();
        if self.line_mass_kg_m.len() != n || self.ei_n_m2.len() != n {
            return Err(BeamError::LengthMismatch {
                eta: n,
                line_mass: self.line_mass_kg_m.len(),
                ei: self.ei_n_m2.len(),
            });
        }
        if n < 2 {
            return Err(BeamError::TooFewStations(n));
        }
        let columns: [(&'static str, &[f64]); 3] =
            [("eta_m", &self.eta_m), ("line_mass_kg_m", &self.line_mass_kg_m), ("ei_n_m2", &self.ei_n_m2)];
        for (field, values) in columns {
            if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(BeamError::NotFinite { field, index, value });
            }
        }
        if self.eta_m[0] < 0.0 {
            return Err(BeamError::NegativeStart(self.eta_m[0]));
        }
        for index in 1..n {
            let (previous, value) = (self.eta_m[index - 1], self.eta_m[index]);
            if value <= previous {
                return Err(BeamError::NotIncreasing { index, value, previous });
            }
        }
        for (index, &value) in self.line_mass_kg_m.iter().enumerate() {
            if value < 0.0 {
                return Err(BeamError::NegativeMass { index, value });
            }
        }
        for (index, &value) in self.ei_n_m2.iter().enumerate() {
            if value <= 0.0 {
                return Err(BeamError::NonPositiveStiffness { index, value });
            }
        }
        let (start, end) = (self.eta_m[0], self.eta_m[n - 1]);
        for (index, p) in self.point_masses.iter().enumerate() {
            let fields = [("eta_m", p.eta_m), ("mass_kg", p.mass_kg), ("pitch_inertia_kg_m2", p.pitch_inertia_kg_m2)];
            for (field, value) in fields {
                if !value.is_finite() {
                    return Err(BeamError::NotFinite { field, index, value });
                }
            }
            if !(start..=end).contains(&p.eta_m) {
                return Err(BeamError::PointMassOutside { index, value: p.eta_m, start, end });
            }
            for (field, value) in &fields[1..] {
                if *value < 0.0 {
                    return Err(BeamError::NegativePointMass { index, field, value: *value });
                }
            }
        }
        Ok(())
    }

    /// The first `n` flexible modes, in increasing ω, on `n_elements` equal
    /// elements over [`eta_m[0]`, `eta_m.last()`].
    ///
    /// The free-free beam has exactly two rigid-body modes (translation and
    /// pitch, ω = 0). They are skipped by count: the two lowest eigenvalues
    /// are dropped after checking that both are below 1e-3 of the third
    /// (otherwise [`BeamError::RigidModesNotFound`]). See [`BendingMode`] for
    /// the normalisation, and the module doc for accuracy. Validates first.
    pub fn bending_modes(&self, n: usize, n_elements: usize) -> Result<Vec<BendingMode>, BeamError> {
        self.validate()?;
        self.modes_with_shift(n, n_elements, self.shift_estimate())
    }

    /// ω₁² of a uniform free-free beam (Blevins, Table 8-1, β₁L = 4.730)
    /// with the mean EI and the total mass spread over the length: the shift
    /// σ. Any σ > 0 gives the same modes; σ ≈ ω₁² keeps the rigid modes
    /// (ν = 1/σ) and the first flexible one well separated and the
    /// convergence fast.
    fn shift_estimate(&self) -> f64 {
        let n = self.eta_m.len();
        let length = self.eta_m[n - 1] - self.eta_m[0];
        let trapezoid =
            |p: &[f64]| (1..n).map(|i| 0.5 * (p[i] + p[i - 1]) * (self.eta_m[i] - self.eta_m[i - 1])).sum::<f64>();
        let total_mass = trapezoid(&self.line_mass_kg_m) + self.point_masses.iter().map(|p| p.mass_kg).sum::<f64>();
        4.730_040_745_f64.powi(4) * trapezoid(&self.ei_n_m2) / (total_mass * length.powi(4))
    }

    fn modes_with_shift(&self, n: usize, n_elements: usize, sigma: f64) -> Result<Vec<BendingMode>, BeamError> {
        let mesh = BeamMesh::new(self.eta_m[0], self.eta_m[self.eta_m.len() - 1], n_elements)?;
        let n_dofs = 2 * mesh.n_nodes();
        let available = n_dofs - RIGID_MODES;
        if n > available {
            return Err(BeamError::TooFewModes { requested: n, available, n_elements });
        }
        if n == 0 {
            return Ok(Vec::new());
        }
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(BeamError::NotPositiveDefinite); // no mass at all
        }
        let (k, m) = self.assemble(&mesh);
        let shifted = k.plus_scaled(sigma, &m).cholesky().ok_or(BeamError::NotPositiveDefinite)?;

        // Subspace of q vectors for p wanted modes, q = min(2p, p + 8) (Bathe
        // §11.6): the guard vectors speed up convergence of the p-th mode.
        let p = RIGID_MODES + n;
        // Near the full space the cosines below alias on the nodes: take it all.
        let q = match (2 * p).min(p + 8) {
            q if q + 1 >= n_dofs => n_dofs,
            q => q,
        };
        let mut x = Mat::<f64>::zeros(n_dofs, q);
        self.start_vectors(&mesh, &mut x);
        let mut y = Mat::<f64>::zeros(n_dofs, q); // M X
        for j in 0..q {
            m.mul(x.col_as_slice(j), y.col_as_slice_mut(j));
        }
        let mut x_bar = Mat::<f64>::zeros(n_dofs, q);
        let mut y_bar = Mat::<f64>::zeros(n_dofs, q);
        let mut x_new = Mat::<f64>::zeros(n_dofs, q);
        let mut y_new = Mat::<f64>::zeros(n_dofs, q);
        let mut k_ritz = Mat::<f64>::zeros(q, q);
        let mut m_ritz = Mat::<f64>::zeros(q, q);
        let mut ritz_vectors = Mat::<f64>::zeros(q, q);
        let mut big_lambda = vec![0.0; q]; // Ritz values of K + σM, i.e. ω² + σ
        let mut converged = false;
        for _ in 0..MAX_ITERATIONS {
            // X̄ = (K + σM)⁻¹ M X, Ȳ = M X̄.
            x_bar.copy_from(&y);
            for j in 0..q {
                shifted.cholesky_solve(x_bar.col_as_slice_mut(j));
                m.mul(x_bar.col_as_slice(j), y_bar.col_as_slice_mut(j));
            }
            // Projections: X̄ᵀ(K + σM)X̄ = X̄ᵀ Y, X̄ᵀ M X̄.
            matmul(&mut k_ritz, Accum::Replace, x_bar.transpose(), &y, 1.0, Par::Seq);
            matmul(&mut m_ritz, Accum::Replace, x_bar.transpose(), &y_bar, 1.0, Par::Seq);
            // Projected M̄ v = ν K̄ v through K̄ = G Gᵀ: C = G⁻¹ M̄ G⁻ᵀ has the
            // wanted modes as its largest eigenvalues (see module doc).
            let g = k_ritz.llt(Side::Lower).map_err(|_| BeamError::EigenSolverFailed)?;
            solve_lower_triangular_in_place(g.L(), m_ritz.as_mut(), Par::Seq);
            let mut c = m_ritz.transpose().to_owned();
            solve_lower_triangular_in_place(g.L(), c.as_mut(), Par::Seq);
            let evd = c.self_adjoint_eigen(Side::Lower).map_err(|_| BeamError::EigenSolverFailed)?;
            // Ascending ω: Ritz pair i is eigenpair q-1-i of C.
            for i in 0..q {
                ritz_vectors.col_mut(i).copy_from(evd.U().col(q - 1 - i));
            }
            solve_upper_triangular_in_place(g.L().transpose(), ritz_vectors.as_mut(), Par::Seq);
            for (i, lambda) in big_lambda.iter_mut().enumerate() {
                let nu = evd.S()[q - 1 - i];
                *lambda = 1.0 / nu;
                // Wanted vectors M-normalised (then xᵀMx = 1); guard vectors
                // stay (K + σM)-normalised, safe if ν ≈ 0 (massless DOFs).
                if i < p {
                    if nu.is_nan() || nu <= 0.0 {
                        return Err(BeamError::EigenSolverFailed);
                    }
                    ritz_vectors.col_mut(i).iter_mut().for_each(|v| *v /= nu.sqrt());
                }
            }
            // New X = X̄ Q and M X = Ȳ Q; converged when no flexible vector moved
            // (the rigid pair is exact from the start, and being degenerate its
            // vectors may rotate within their plane).
            matmul(&mut x_new, Accum::Replace, &x_bar, &ritz_vectors, 1.0, Par::Seq);
            matmul(&mut y_new, Accum::Replace, &y_bar, &ritz_vectors, 1.0, Par::Seq);
            let moved = (RIGID_MODES..p)
                .map(|i| {
                    let (xn, yn, xo, yo) =
                        (x_new.col_as_slice(i), y_new.col_as_slice(i), x.col_as_slice(i), y.col_as_slice(i));
                    let sign = xn.iter().zip(yo).map(|(a, b)| a * b).sum::<f64>().signum();
                    let d2: f64 = (0..n_dofs).map(|r| (xn[r] - sign * xo[r]) * (yn[r] - sign * yo[r])).sum();
                    d2.abs().sqrt()
                })
                .fold(0.0, f64::max);
            std::mem::swap(&mut x, &mut x_new);
            std::mem::swap(&mut y, &mut y_new);
            if moved < VECTOR_TOL {
                converged = true;
                break;
            }
        }
        if !converged {
            return Err(BeamError::NotConverged { iterations: MAX_ITERATIONS });
        }

        let omega2 = |i: usize| big_lambda[i] - sigma;
        let (lambda0, lambda1, lambda2) = (omega2(0), omega2(1), omega2(RIGID_MODES));
        if !(lambda2 > 0.0 && lambda0.abs().max(lambda1.abs()) <= RIGID_TOL * lambda2) {
            return Err(BeamError::RigidModesNotFound { lambda0, lambda1, lambda2 });
        }
        // Sturm check: exactly p eigenvalues below a bound just above the last
        // wanted one (a quarter of the way to the next Ritz value, itself an
        // upper bound of the next eigenvalue).
        if q > p {
            let bound = omega2(p - 1) + 0.25 * (omega2(p) - omega2(p - 1));
            let counted = k.plus_scaled(-bound, &m).negative_pivots();
            if counted != p {
                return Err(BeamError::SturmCheckFailed { expected: p, counted, omega2: bound });
            }
        }

        let h = mesh.element_length_m();
        let modes = (RIGID_MODES..p)
            .map(|j| {
                let col = x.col_as_slice(j);
                let w = |i: usize| col[2 * i];
                let w_max = (0..mesh.n_nodes()).map(|i| w(i).abs()).fold(0.0, f64::max);
                let nose = if w(0).abs() > 1e-9 * w_max { w(0) } else { col[1] };
                let scale = nose.signum() / w_max;
                BendingMode {
                    omega_rad_s: omega2(j).max(0.0).sqrt(),
                    generalized_mass_kg: scale * scale, // xᵀ M x = 1
                    mesh,
                    node_phi: (0..mesh.n_nodes()).map(|i| scale * w(i)).collect(),
                    node_dphi_deta: (0..mesh.n_nodes()).map(|i| scale * col[2 * i + 1] / h).collect(),
                }
            })
            .collect();
        Ok(modes)
    }

    /// Starting subspace: the two exact rigid modes (1 and η), then
    /// cos(jπξ), ξ = (η − η₀)/L, j = 2, 3, …, which resemble the successive
    /// free-free modes, so few iterations are needed. The whole space (unit
    /// vectors) if the subspace is that large.
    fn start_vectors(&self, mesh: &BeamMesh, x: &mut Mat<f64>) {
        if x.ncols() == x.nrows() {
            (0..x.ncols()).for_each(|j| x[(j, j)] = 1.0);
            return;
        }
        let (start, h) = (mesh.node_eta_m(0), mesh.element_length_m());
        let length = mesh.node_eta_m(mesh.n_elements()) - start;
        for i in 0..mesh.n_nodes() {
            let xi = (mesh.node_eta_m(i) - start) / length;
            for j in 0..x.ncols() {
                let (w, slope) = match j {
                    0 => (1.0, 0.0),
                    1 => (xi - 0.5, 1.0 / length),
                    _ => {
                        let k = j as f64 * std::f64::consts::PI;
                        ((k * xi).cos(), -k / length * (k * xi).sin())
                    }
                };
                x[(2 * i, j)] = w;
                x[(2 * i + 1, j)] = h * slope;
            }
        }
    }

    /// Assembled stiffness and consistent mass matrices (K, M), banded, in the
    /// scaled DOFs (w_i, h w'_i), node-major. Each element is integrated piecewise
    /// between the property-table stations that fall inside it, so that m and
    /// EI are linear on every piece and the 4-point rule is exact even when
    /// table stations and mesh nodes do not coincide.
    fn assemble(&self, mesh: &BeamMesh) -> (BandMatrix, BandMatrix) {
        let n_dofs = 2 * mesh.n_nodes();
        let mut k = BandMatrix::zeros(n_dofs);
        let mut m = BandMatrix::zeros(n_dofs);
        let h = mesh.element_length_m();
        let last_interval = self.eta_m.len() - 2;
        let mut interval = 0; // property interval [eta_m[interval], eta_m[interval + 1]]
        for e in 0..mesh.n_elements() {
            let (x0, x1) = (mesh.node_eta_m(e), mesh.node_eta_m(e + 1));
            let mut a = x0;
            loop {
                while interval < last_interval && self.eta_m[interval + 1] <= a {
                    interval += 1;
                }
                let (s0, s1) = (self.eta_m[interval], self.eta_m[interval + 1]);
                let b = x1.min(s1);
                let (half, mid) = (0.5 * (b - a), 0.5 * (a + b));
                for (t, weight) in GAUSS4 {
                    let eta = mid + half * t;
                    let f = (eta - s0) / (s1 - s0);
                    let lerp = |p: &[f64]| p[interval] + f * (p[interval + 1] - p[interval]);
                    let xi = (eta - x0) / h;
                    let n = shape(xi);
                    let d2 = shape_d2(xi);
                    // ∫ m NᵀN dη and ∫ EI N''ᵀN'' dη, with d²/dη² = h⁻² d²/dξ².
                    m.add_outer(2 * e, weight * half * lerp(&self.line_mass_kg_m), &n);
                    k.add_outer(2 * e, weight * half * lerp(&self.ei_n_m2) / h.powi(4), &d2);
                }
                if b >= x1 {
                    break;
                }
                a = b;
            }
        }
        // A rigid point mass at η_p moves with w(η_p) and rotates with w'(η_p):
        // kinetic energy ½(m_p ẇ² + J_p ẇ'²) with w, w' from the element's own
        // shape functions at η_p, exact at any station (no lumping to a node).
        for p in &self.point_masses {
            let (e, xi) = mesh.locate(p.eta_m);
            let n = shape(xi);
            let d1 = shape_d1(xi);
            m.add_outer(2 * e, p.mass_kg, &n);
            m.add_outer(2 * e, p.pitch_inertia_kg_m2 / (h * h), &d1);
        }
        (k, m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: f64 = 40.0;
    const MASS: f64 = 800.0;
    const EI: f64 = 5.0e9;

    fn uniform(point_masses: Vec<PointMass>) -> Beam {
        Beam { eta_m: vec![0.0, L], line_mass_kg_m: vec![MASS; 2], ei_n_m2: vec![EI; 2], point_masses }
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    /// Mode as a vector in the scaled DOFs of `Beam::assemble`.
    fn dof_vector(mode: &BendingMode) -> Vec<f64> {
        let h = mode.mesh().element_length_m();
        mode.node_phi().iter().zip(mode.node_dphi_deta()).flat_map(|(w, s)| [*w, h * s]).collect()
    }

    fn quadratic_form(m: &BandMatrix, a: &[f64], b: &[f64]) -> f64 {
        let mut mb = vec![0.0; b.len()];
        m.mul(b, &mut mb);
        a.iter().zip(&mb).map(|(x, y)| x * y).sum()
    }

    #[test]
    fn uniform_free_free_frequencies() {
        // Blevins, Formulas for Natural Frequency and Mode Shape, Table 8-1, free-free.
        let beta_l = [4.730_040_745, 7.853_204_624, 10.995_607_84];
        // Measured at 60 elements: 2.7e-8, 2.0e-7, 7.8e-7 (discretisation:
        // they fall ~16x at 120 elements, the h⁴ rate of cubic elements).
        let tolerance = [5e-8, 4e-7, 1e-6];
        let errors = |n_elements| -> Vec<f64> {
            let modes = uniform(vec![]).bending_modes(3, n_elements).unwrap();
            let scale = (EI / (MASS * L.powi(4))).sqrt();
            modes.iter().zip(beta_l).map(|(mode, bl)| rel(mode.omega_rad_s, bl * bl * scale)).collect()
        };
        let (e60, e120) = (errors(60), errors(120));
        println!("uniform rel errors 60: {e60:?} 120: {e120:?}");
        for i in 0..3 {
            assert!(e60[i] < tolerance[i], "mode {i}: {:e}", e60[i]);
            assert!((10.0..25.0).contains(&(e60[i] / e120[i])), "mode {i}: rate {}", e60[i] / e120[i]);
        }
    }

    /// Any shift σ > 0 gives the same modes; the estimate is only for speed.
    #[test]
    fn shift_independence() {
        let beam = tapered();
        let sigma = beam.shift_estimate();
        let reference = beam.modes_with_shift(4, 80, sigma).unwrap();
        for factor in [1e-2, 1e2] {
            let modes = beam.modes_with_shift(4, 80, factor * sigma).unwrap();
            for (a, b) in modes.iter().zip(&reference) {
                let shape = a.node_phi().iter().zip(b.node_phi()).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max);
                println!("shift x{factor}: omega rel {:e}, shape {shape:e}", rel(a.omega_rad_s, b.omega_rad_s));
                assert!(rel(a.omega_rad_s, b.omega_rad_s) < 1e-11 && shape < 1e-9);
            }
        }
    }

    /// A segment without distributed mass makes M singular (infinite
    /// frequencies); the inverted pencil handles it, and the result converges.
    /// (Pitch inertias are left out: a point mass's J inside an element puts a
    /// jump in moment there, which slows the convergence to about O(h).)
    #[test]
    fn massless_segment() {
        let mut beam = tapered();
        beam.eta_m = vec![0.0, 10.0, 10.5, 29.5, 30.0, 40.0];
        beam.line_mass_kg_m = vec![1000.0, 1000.0, 0.0, 0.0, 1000.0, 1000.0];
        beam.ei_n_m2 = vec![5e9; 6];
        beam.point_masses.iter_mut().for_each(|p| p.pitch_inertia_kg_m2 = 0.0);
        let coarse = beam.bending_modes(3, 40).unwrap();
        let fine = beam.bending_modes(3, 160).unwrap();
        // Measured 7.4e-7, 2.8e-6, 3.4e-5.
        for ((c, f), tolerance) in coarse.iter().zip(&fine).zip([2e-6, 1e-5, 1e-4]) {
            let err = rel(c.omega_rad_s, f.omega_rad_s);
            println!("massless segment: omega {} {} rel {err:e}", c.omega_rad_s, f.omega_rad_s);
            assert!(err < tolerance);
        }
    }

    /// Smallest meshes: one element has exactly 2 flexible modes (the whole
    /// space is the subspace); zero modes requested gives none.
    #[test]
    fn small_cases() {
        assert_eq!(uniform(vec![]).bending_modes(2, 1).unwrap().len(), 2);
        assert!(uniform(vec![]).bending_modes(0, 10).unwrap().is_empty());
        // One cubic element: ω₁ = sqrt(720 EI / (m L⁴)) (the 4x4 problem by hand).
        let one = &uniform(vec![]).bending_modes(1, 1).unwrap()[0];
        assert!(rel(one.omega_rad_s, (720.0 * EI / (MASS * L.powi(4))).sqrt()) < 1e-12);
    }

    #[test]
    fn uniform_first_mode_shape() {
        let bl: f64 = 4.730_040_745;
        let sigma = (bl.cosh() - bl.cos()) / (bl.sinh() - bl.sin());
        let beta = bl / L;
        // φ(0) = 2 is the maximum |φ| (both free ends), hence the division by 2.
        let exact = |x: f64| {
            let bx = beta * x;
            (bx.cosh() + bx.cos() - sigma * (bx.sinh() + bx.sin())) / 2.0
        };
        let mode = &uniform(vec![]).bending_modes(1, 60).unwrap()[0];
        let mut worst: f64 = 0.0;
        for i in 0..20 {
            let x = L * (i as f64 + 0.5) / 20.0;
            worst = worst.max((mode.phi(x) - exact(x)).abs());
        }
        println!("mode-shape max abs err {worst:e}");
        assert!(worst < 1e-6, "{worst:e}"); // measured 8.9e-8
    }

    /// M-orthogonality via the assembled M, and zero momentum/angular
    /// momentum via an independent composite-Simpson quadrature of phi().
    fn check_orthogonality(beam: &Beam, n_elements: usize, tol: f64) {
        let modes = beam.bending_modes(4, n_elements).unwrap();
        let mesh = *modes[0].mesh();
        let (_, m) = beam.assemble(&mesh);
        let vectors: Vec<Vec<f64>> = modes.iter().map(dof_vector).collect();
        for i in 0..modes.len() {
            let gm = quadratic_form(&m, &vectors[i], &vectors[i]);
            assert!(rel(modes[i].generalized_mass_kg, gm) < 1e-10);
            for j in 0..i {
                let c = quadratic_form(&m, &vectors[i], &vectors[j]);
                let norm = (gm * quadratic_form(&m, &vectors[j], &vectors[j])).sqrt();
                println!("modes {i},{j}: phi_i M phi_j / norm = {:e}", c / norm);
                assert!((c / norm).abs() < 1e-10);
            }
        }
        let (start, end) = (beam.eta_m[0], *beam.eta_m.last().unwrap());
        let line_mass = |x: f64| {
            let k = beam.eta_m.partition_point(|s| *s <= x).clamp(1, beam.eta_m.len() - 1);
            let f = (x - beam.eta_m[k - 1]) / (beam.eta_m[k] - beam.eta_m[k - 1]);
            beam.line_mass_kg_m[k - 1] + f * (beam.line_mass_kg_m[k] - beam.line_mass_kg_m[k - 1])
        };
        let steps = 20_000;
        let dx = (end - start) / steps as f64;
        let simpson = |s: usize| if s == 0 || s == steps { 1.0 } else { [2.0, 4.0][s % 2] } * dx / 3.0;
        let total_mass: f64 = beam.point_masses.iter().map(|p| p.mass_kg).sum::<f64>()
            + (0..=steps).map(|s| simpson(s) * line_mass(start + s as f64 * dx)).sum::<f64>();
        for mode in &modes {
            let (mut momentum, mut moment) = (0.0, 0.0);
            for s in 0..=steps {
                let x = start + s as f64 * dx;
                let dm = simpson(s) * line_mass(x) * mode.phi(x);
                momentum += dm;
                moment += dm * x;
            }
            for p in &beam.point_masses {
                momentum += p.mass_kg * mode.phi(p.eta_m);
                moment += p.mass_kg * mode.phi(p.eta_m) * p.eta_m + p.pitch_inertia_kg_m2 * mode.dphi_deta(p.eta_m);
            }
            let (a, b) = (momentum / total_mass, moment / (total_mass * (end - start)));
            println!("rigid-mode projections {a:e} {b:e}");
            assert!(a.abs() < tol && b.abs() < tol, "{a:e} {b:e}");
        }
    }

    #[test]
    fn uniform_orthogonality() {
        check_orthogonality(&uniform(vec![]), 60, 1e-9);
    }

    #[test]
    fn tapered_with_point_masses_orthogonality() {
        check_orthogonality(&tapered(), 70, 1e-9);
    }

    /// Exact frequency equation of a uniform free-free beam with a tip mass
    /// m_t and pitch inertia J at η = L, from W = A(cosh βx + cos βx) +
    /// B(sinh βx + sin βx) (free at 0) and the tip conditions
    /// EI W'' = ω² J W', EI W''' = −ω² m_t W; with μ = m_t/(mL), j = J/(mL³),
    /// u = βL. Reduces to cos u cosh u = 1 for μ = j = 0.
    fn tip_mass_determinant(u: f64, mu: f64, j: f64) -> f64 {
        let (ch, sh, c, s) = (u.cosh(), u.sinh(), u.cos(), u.sin());
        let a11 = (ch - c) - j * u.powi(3) * (sh - s);
        let a12 = (sh - s) - j * u.powi(3) * (ch + c);
        let a21 = (sh + s) + mu * u * (ch + c);
        let a22 = (ch - c) + mu * u * (sh + s);
        a11 * a22 - a12 * a21
    }

    #[test]
    fn tip_point_mass_against_exact() {
        let (mu, j) = (0.5, 0.01);
        let tip = PointMass { eta_m: L, mass_kg: mu * MASS * L, pitch_inertia_kg_m2: j * MASS * L.powi(3) };
        let modes = uniform(vec![tip]).bending_modes(3, 60).unwrap();
        let mut roots = Vec::new();
        let mut u = 1.0;
        while roots.len() < 3 {
            let (mut lo, mut hi) = (u, u + 0.01);
            if tip_mass_determinant(lo, mu, j).signum() != tip_mass_determinant(hi, mu, j).signum() {
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if tip_mass_determinant(lo, mu, j).signum() == tip_mass_determinant(mid, mu, j).signum() {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                roots.push(0.5 * (lo + hi));
            }
            u += 0.01;
        }
        // Measured 5.7e-9, 3.1e-8, 2.1e-7 at 60 elements.
        for ((mode, u), tolerance) in modes.iter().zip(roots).zip([2e-8, 1e-7, 5e-7]) {
            let exact = u * u * (EI / (MASS * L.powi(4))).sqrt();
            let err = rel(mode.omega_rad_s, exact);
            println!("tip mass: omega {} exact {} rel err {err:e}", mode.omega_rad_s, exact);
            assert!(err < tolerance, "{err:e}");
        }
    }

    /// Irregular property table (stations off the mesh nodes), tapered mass
    /// and stiffness, and two point masses off the nodes.
    fn tapered() -> Beam {
        Beam {
            eta_m: vec![0.0, 3.3, 11.7, 26.1, 40.0],
            line_mass_kg_m: vec![150.0, 400.0, 1200.0, 1500.0, 2000.0],
            ei_n_m2: vec![1.0e9, 3.0e9, 6.0e9, 7.0e9, 8.0e9],
            point_masses: vec![
                PointMass { eta_m: 7.77, mass_kg: 2000.0, pitch_inertia_kg_m2: 3000.0 },
                PointMass { eta_m: 38.2, mass_kg: 5000.0, pitch_inertia_kg_m2: 8000.0 },
            ],
        }
    }

    #[test]
    fn tapered_convergence() {
        let coarse = tapered().bending_modes(3, 40).unwrap();
        let fine = tapered().bending_modes(3, 160).unwrap();
        for (c, f) in coarse.iter().zip(&fine) {
            let err = rel(c.omega_rad_s, f.omega_rad_s);
            let mut shape_err: f64 = 0.0;
            for i in 0..=40 {
                let x = 40.0 * i as f64 / 40.0;
                shape_err = shape_err.max((c.phi(x) - f.phi(x)).abs());
            }
            println!("tapered 40 vs 160: omega {} {} rel {err:e}, shape {shape_err:e}", c.omega_rad_s, f.omega_rad_s);
            // Measured 8.9e-7/9.5e-6/4.1e-5 (ω), 3.7e-7/5.8e-6/3.9e-5 (φ): the
            // point masses inside elements slow convergence below h⁴.
            assert!(err < 1e-4 && shape_err < 1e-4, "{err:e} {shape_err:e}");
        }
    }

    #[test]
    fn normalisation() {
        for mode in tapered().bending_modes(4, 50).unwrap() {
            let max = mode.node_phi().iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            assert!((max - 1.0).abs() < 1e-15);
            assert!(mode.phi(0.0) > 0.0);
            assert_eq!(mode.phi(0.0), mode.node_phi()[0]);
        }
    }

    #[test]
    fn validation_errors() {
        let mut b = tapered();
        b.eta_m[3] = 11.7;
        let err = b.validate().unwrap_err();
        assert!(matches!(err, BeamError::NotIncreasing { index: 3, value, .. } if value == 11.7));
        assert_eq!(err.to_string(), "eta_m[3] = 11.7 m does not exceed the previous station 11.7 m");
        let mut b = tapered();
        b.line_mass_kg_m[2] = -1.0;
        assert!(matches!(b.validate(), Err(BeamError::NegativeMass { index: 2, value }) if value == -1.0));
        let mut b = tapered();
        b.ei_n_m2[4] = 0.0;
        assert!(matches!(b.validate(), Err(BeamError::NonPositiveStiffness { index: 4, value }) if value == 0.0));
        let mut b = tapered();
        b.ei_n_m2[1] = f64::NAN;
        let err = b.validate().unwrap_err();
        assert!(matches!(err, BeamError::NotFinite { field: "ei_n_m2", index: 1, value } if value.is_nan()));
        assert_eq!(err.to_string(), "ei_n_m2[1] = NaN is not finite");
        let mut b = tapered();
        b.point_masses[1].eta_m = 41.0;
        assert!(matches!(b.validate(), Err(BeamError::PointMassOutside { index: 1, .. })));
        let mut b = tapered();
        b.point_masses[0].pitch_inertia_kg_m2 = -2.0;
        let err = b.validate().unwrap_err();
        assert_eq!(err.to_string(), "point_masses[0].pitch_inertia_kg_m2 = -2 is negative");
        let mut b = tapered();
        b.line_mass_kg_m.pop();
        assert!(matches!(b.validate(), Err(BeamError::LengthMismatch { eta: 5, line_mass: 4, ei: 5 })));
        assert!(matches!(tapered().bending_modes(1, 0), Err(BeamError::NoElements)));
        assert!(matches!(tapered().bending_modes(21, 10), Err(BeamError::TooFewModes { available: 20, .. })));
        let mut b = tapered();
        b.line_mass_kg_m = vec![0.0; 5];
        b.point_masses.clear();
        assert!(matches!(b.bending_modes(1, 10), Err(BeamError::NotPositiveDefinite)));
    }
}
