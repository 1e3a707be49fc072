//! Integration methods behind one trait: the simulator asks a [`Method`] for one attempt of a
//! step and controls the step size; the method sees the model only through [`StageSystem`]
//! (right-hand side, and the solve with the stage matrix `M + γh C + γ²h² K` built from the
//! model's mass, damping and stiffness). A new method is a new implementation of [`Method`];
//! the model is not touched.
//!
//! Shipped: [`Rosenbrock`] with the tableaus ROS34PW2 (the default: 4 stages, order 3) and
//! ROS2 (2 stages, order 2), both linearly-implicit W-methods whose order holds for any
//! approximation of the Jacobian, so only the stiff part (springs, servos, damping) is in the
//! stage matrix; and [`BogackiShampine`], an explicit Runge–Kutta 3(2) pair for non-stiff
//! models (no factorisation at all).

use super::SimError;

/// What a method may ask of the model.
pub trait StageSystem {
    /// Length of the state vector.
    fn len(&self) -> usize;
    /// Whether the state is empty.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The first this-many state entries count in the error norm (the quadratures do not).
    fn err_len(&self) -> usize;
    /// Evaluate `F(t, y)`; with `prepare = Some(γh)` also factorise the stage matrix at
    /// `(t, y)` for the following [`StageSystem::stage_solve`] calls.
    fn eval(&mut self, t: f64, y: &[f64], prepare: Option<f64>) -> Result<(), SimError>;
    /// `F` of the last evaluation.
    fn f(&self) -> &[f64];
    /// Solve `(I − γh W) k = r` in place (`r` in `k`) with the last prepared stage matrix.
    fn stage_solve(&mut self, k: &mut [f64], gh: f64);
}

/// Error tolerances of a step: `sc = atol + rtol · max(|y|, |y₁|)`, RMS over `err_len`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Absolute tolerance.
    pub atol: f64,
    /// Relative tolerance.
    pub rtol: f64,
}

impl Tolerance {
    /// Scaled RMS norm of the error estimate `w` between `y` and `y1` over the first `n`
    /// entries (0 for a model with nothing to integrate).
    pub fn norm(&self, w: &[f64], y: &[f64], y1: &[f64], n: usize) -> f64 {
        let mut e = 0.0;
        for i in 0..n {
            let sc = self.atol + self.rtol * y1[i].abs().max(y[i].abs());
            e += (w[i] / sc).powi(2);
        }
        (e / n.max(1) as f64).sqrt()
    }
}

/// One integration method.
pub trait Method: Send + Sync {
    /// Short name (`"ros34pw2"`).
    fn name(&self) -> &'static str;
    /// Order of the solution.
    fn order(&self) -> u32;
    /// The local error estimate scales as `h^error_order` (step-size controller exponent).
    fn error_order(&self) -> u32;
    /// The first evaluation of a step prepares the stage matrix with `γh` for this `γ`
    /// (`None`: an explicit method, no stage matrix).
    fn stage_gamma(&self) -> Option<f64>;
    /// Size the workspace for a state of length `n`.
    fn resize(&mut self, n: usize);
    /// One attempt of a step `h` from `(t, y)` into `y1`. On entry `sys` holds `F(t, y)`
    /// (prepared with `stage_gamma · h`). Returns the scaled error norm (≤ 1: accept).
    fn attempt(
        &mut self,
        sys: &mut dyn StageSystem,
        t: f64,
        h: f64,
        y: &[f64],
        y1: &mut [f64],
        tol: Tolerance,
    ) -> Result<f64, SimError>;
}

/// The methods shipped, by name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum MethodKind {
    /// ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3 for any W, embedded order 2,
    /// L-stable, stiffly accurate.
    #[default]
    Ros34pw2,
    /// ROS2 (Verwer et al. 1999): 2 stages, order 2 for any W, embedded order 1, L-stable.
    Ros2,
    /// Bogacki–Shampine 3(2): explicit, 4 stages, for non-stiff models only.
    BogackiShampine,
}

impl MethodKind {
    /// A fresh method of this kind.
    pub fn build(self) -> Box<dyn Method> {
        match self {
            MethodKind::Ros34pw2 => Box::new(Rosenbrock::ros34pw2()),
            MethodKind::Ros2 => Box::new(Rosenbrock::ros2()),
            MethodKind::BogackiShampine => Box::new(BogackiShampine::default()),
        }
    }
    /// Parse a name (`"ros34pw2"`, `"ros2"`, `"bs32"`).
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "ros34pw2" => Some(Self::Ros34pw2),
            "ros2" => Some(Self::Ros2),
            "bs32" | "bogacki-shampine" => Some(Self::BogackiShampine),
            _ => None,
        }
    }
}

/// `y += a x`.
#[inline]
pub(crate) fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// A Rosenbrock-W method in the transformed form of Hairer & Wanner (IV.7.25):
/// `(1/(γh) − W) uᵢ = F(t + cᵢh, y + Σ aᵢⱼ uⱼ) + Σ (cᵢⱼ/h) uⱼ`, `y₁ = y + Σ mᵢ uᵢ`.
#[derive(Clone, Debug)]
pub struct Rosenbrock {
    name: &'static str,
    order: u32,
    stages: usize,
    gamma: f64,
    a: [[f64; 4]; 4],
    cm: [[f64; 4]; 4],
    c: [f64; 4],
    m: [f64; 4],
    /// Error weights `m − m̂`.
    e: [f64; 4],
    /// Stage increments.
    u: Vec<Vec<f64>>,
    /// Stage state.
    ys: Vec<f64>,
    /// Error estimate.
    w: Vec<f64>,
}

impl Rosenbrock {
    /// ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3 for any W, embedded order 2,
    /// L-stable and stiffly accurate.
    pub fn ros34pw2() -> Self {
        let g = 4.358_665_215_084_59e-1;
        let alpha = [
            [0.0, 0.0, 0.0, 0.0],
            [8.717_330_430_169_18e-1, 0.0, 0.0, 0.0],
            [
                8.445_706_001_536_942e-1,
                -1.129_906_423_648_418_5e-1,
                0.0,
                0.0,
            ],
            [0.0, 0.0, 1.0, 0.0],
        ];
        let gam = [
            [g, 0.0, 0.0, 0.0],
            [-8.717_330_430_169_18e-1, g, 0.0, 0.0],
            [-9.033_805_701_304_408e-1, 5.418_067_238_809_533e-2, g, 0.0],
            [
                2.421_238_070_609_535e-1,
                -1.223_250_583_904_514_7,
                5.452_602_553_351_021e-1,
                g,
            ],
        ];
        let b = [
            2.421_238_070_609_535e-1,
            -1.223_250_583_904_514_7,
            1.545_260_255_335_102,
            4.358_665_215_084_59e-1,
        ];
        let bhat = [
            3.781_090_314_581_937e-1,
            -9.604_229_221_242_318e-2,
            0.5,
            2.179_332_607_542_295e-1,
        ];
        Self::from_standard("ros34pw2", 3, 4, g, alpha, gam, b, bhat)
    }

    /// ROS2 (Verwer, Spee, Blom & Hundsdorfer 1999): `γ = 1 + 1/√2`, 2 stages, order 2 for
    /// any W, L-stable; the embedded solution is the first-order `y + u₁` of the first stage.
    pub fn ros2() -> Self {
        let g = 1.0 + std::f64::consts::FRAC_1_SQRT_2;
        // Standard form: k₁ = h F(y) + γh W k₁ ... α₂₁ = 1, γ₂₁ = −2γ, b = (½, ½).
        let alpha = [[0.0; 4], [1.0, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 4]];
        let gam = [
            [g, 0.0, 0.0, 0.0],
            [-2.0 * g, g, 0.0, 0.0],
            [0.0; 4],
            [0.0; 4],
        ];
        let b = [0.5, 0.5, 0.0, 0.0];
        let bhat = [1.0, 0.0, 0.0, 0.0];
        Self::from_standard("ros2", 2, 2, g, alpha, gam, b, bhat)
    }

    /// Transform `(α, Γ, b, b̂)` into `(a, c, m, m − m̂)`.
    #[allow(clippy::too_many_arguments)]
    fn from_standard(
        name: &'static str,
        order: u32,
        s: usize,
        gamma: f64,
        alpha: [[f64; 4]; 4],
        gam: [[f64; 4]; 4],
        b: [f64; 4],
        bhat: [f64; 4],
    ) -> Self {
        // Inverse of the lower-triangular Γ by forward substitution.
        let mut gi = [[0.0; 4]; 4];
        for col in 0..s {
            for i in 0..s {
                let mut v = if i == col { 1.0 } else { 0.0 };
                for k in 0..i {
                    v -= gam[i][k] * gi[k][col];
                }
                gi[i][col] = v / gam[i][i];
            }
        }
        let mut a = [[0.0; 4]; 4];
        let mut cm = [[0.0; 4]; 4];
        let mut c = [0.0; 4];
        for i in 0..s {
            c[i] = alpha[i].iter().sum();
            for j in 0..s {
                a[i][j] = (0..s).map(|k| alpha[i][k] * gi[k][j]).sum();
                cm[i][j] = if i == j { 1.0 / gamma } else { 0.0 } - gi[i][j];
            }
        }
        let mut m = [0.0; 4];
        let mut e = [0.0; 4];
        for j in 0..s {
            m[j] = (0..s).map(|i| b[i] * gi[i][j]).sum();
            e[j] = m[j] - (0..s).map(|i| bhat[i] * gi[i][j]).sum::<f64>();
        }
        Self {
            name,
            order,
            stages: s,
            gamma,
            a,
            cm,
            c,
            m,
            e,
            u: Vec::new(),
            ys: Vec::new(),
            w: Vec::new(),
        }
    }
}

impl Method for Rosenbrock {
    fn name(&self) -> &'static str {
        self.name
    }
    fn order(&self) -> u32 {
        self.order
    }
    fn error_order(&self) -> u32 {
        // The embedded solution has order p − 1: its local error is O(hᵖ).
        self.order
    }
    fn stage_gamma(&self) -> Option<f64> {
        Some(self.gamma)
    }
    fn resize(&mut self, n: usize) {
        self.u = vec![vec![0.0; n]; self.stages];
        self.ys = vec![0.0; n];
        self.w = vec![0.0; n];
    }
    fn attempt(
        &mut self,
        sys: &mut dyn StageSystem,
        t: f64,
        h: f64,
        y: &[f64],
        y1: &mut [f64],
        tol: Tolerance,
    ) -> Result<f64, SimError> {
        let gh = self.gamma * h;
        for st in 0..self.stages {
            if st > 0 {
                self.ys.copy_from_slice(y);
                for j in 0..st {
                    axpy(self.a[st][j], &self.u[j], &mut self.ys);
                }
                sys.eval(t + self.c[st] * h, &self.ys, None)?;
            }
            // r = F + Σ (c_ij / h) u_j, then u_i = γh (I − γhW)⁻¹ r.
            let (done, rest) = self.u.split_at_mut(st);
            let ui = &mut rest[0];
            for (u, f) in ui.iter_mut().zip(sys.f()) {
                *u = gh * f;
            }
            for (j, uj) in done.iter().enumerate() {
                axpy(gh * self.cm[st][j] / h, uj, ui);
            }
            sys.stage_solve(ui, gh);
        }
        // New state and embedded error estimate. A raw estimate within tolerance is accepted
        // as it is; otherwise it is filtered through the stage matrix (Shampine), so that
        // stiff, strongly damped fin modes do not dominate it.
        y1.copy_from_slice(y);
        self.w.fill(0.0);
        for j in 0..self.stages {
            axpy(self.m[j], &self.u[j], y1);
            axpy(self.e[j], &self.u[j], &mut self.w);
        }
        let n = sys.err_len();
        let mut err = tol.norm(&self.w, y, y1, n);
        if err > 1.0 {
            sys.stage_solve(&mut self.w, gh);
            err = tol.norm(&self.w, y, y1, n);
        }
        Ok(err)
    }
}

/// The explicit Bogacki–Shampine 3(2) pair (1989): order 3 with an embedded order-2 estimate.
/// Only for non-stiff models: the fin springs of the bundled robots need steps of ~10 µs.
#[derive(Clone, Debug, Default)]
pub struct BogackiShampine {
    k: [Vec<f64>; 4],
    ys: Vec<f64>,
    w: Vec<f64>,
}

impl Method for BogackiShampine {
    fn name(&self) -> &'static str {
        "bs32"
    }
    fn order(&self) -> u32 {
        3
    }
    fn error_order(&self) -> u32 {
        3
    }
    fn stage_gamma(&self) -> Option<f64> {
        None
    }
    fn resize(&mut self, n: usize) {
        self.k = std::array::from_fn(|_| vec![0.0; n]);
        self.ys = vec![0.0; n];
        self.w = vec![0.0; n];
    }
    fn attempt(
        &mut self,
        sys: &mut dyn StageSystem,
        t: f64,
        h: f64,
        y: &[f64],
        y1: &mut [f64],
        tol: Tolerance,
    ) -> Result<f64, SimError> {
        const A: [[f64; 3]; 3] = [
            [0.5, 0.0, 0.0],
            [0.0, 0.75, 0.0],
            [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
        ];
        const C: [f64; 3] = [0.5, 0.75, 1.0];
        // Error weights b − b̂ with b̂ = (7/24, 1/4, 1/3, 1/8).
        const E: [f64; 4] = [
            2.0 / 9.0 - 7.0 / 24.0,
            1.0 / 3.0 - 0.25,
            4.0 / 9.0 - 1.0 / 3.0,
            -0.125,
        ];
        self.k[0].copy_from_slice(sys.f());
        for st in 0..3 {
            self.ys.copy_from_slice(y);
            for j in 0..=st {
                axpy(h * A[st][j], &self.k[j], &mut self.ys);
            }
            sys.eval(t + C[st] * h, &self.ys, None)?;
            self.k[st + 1].copy_from_slice(sys.f());
        }
        // The last stage is at y₁ itself (FSAL form of the third-order solution).
        y1.copy_from_slice(&self.ys);
        self.w.fill(0.0);
        for j in 0..4 {
            axpy(h * E[j], &self.k[j], &mut self.w);
        }
        Ok(tol.norm(&self.w, y, y1, sys.err_len()))
    }
}
