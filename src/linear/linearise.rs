//! Linearisation about the static equilibrium: M q'' + (C + G) q' + K q = 0.
//!
//! From the compiled symbolic Jacobian of the generalised forces Q(t, q, v):
//! K = -dQ/dq (with the rotating-frame centrifugal terms, since they are in Q) and
//! -dQ/dv split into its symmetric part C (damping) and its skew part G (gyroscopic,
//! Coriolis). M is the diagonal of generalised inertias. The equilibrium is the one
//! `gearc simulate` starts from (mean mesh stiffness); contact states are those at it.

use crate::compile::{CompiledModel, Evaluator};
use crate::simulate::equilibrium::static_equilibrium;
use crate::simulate::modes_at;
use nalgebra::DMatrix;

/// The linearised system about the static equilibrium.
#[derive(Clone, Debug)]
pub struct LinearSystem {
    /// Coordinate names, in matrix order.
    pub coordinates: Vec<String>,
    /// The mass matrix (diagonal).
    pub mass: DMatrix<f64>,
    /// The damping matrix C (symmetric part of -dQ/dv).
    pub damping: DMatrix<f64>,
    /// The gyroscopic matrix G (skew part of -dQ/dv).
    pub gyroscopic: DMatrix<f64>,
    /// The stiffness matrix K = -dQ/dq at mean mesh stiffness.
    pub stiffness: DMatrix<f64>,
    /// The equilibrium state y = [q, v, aux].
    pub equilibrium: Vec<f64>,
    /// The contact modes at the equilibrium (1: bearing in contact).
    pub contact_modes: Vec<u8>,
    /// max |K - K^T| / max |K|: how far K is from symmetric (the modes use its
    /// symmetric part).
    pub stiffness_asymmetry: f64,
}

/// -dQ/dq and -dQ/dv at (t, y), n x n each; columns of auxiliary states (angles of
/// frames with time-varying speed) are left out.
pub fn force_jacobian_blocks(
    model: &CompiledModel,
    ev: &mut Evaluator,
    t: f64,
    y: &[f64],
    modes: &[u8],
    mean: bool,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = model.n;
    let mut kq = DMatrix::zeros(n, n);
    let mut kv = DMatrix::zeros(n, n);
    model.force_jacobian(ev, t, y, modes, mean, |r, c, v| {
        if c < n {
            kq[(r, c)] = -v;
        } else if c < 2 * n {
            kv[(r, c - n)] = -v;
        }
    });
    (kq, kv)
}

/// Linearises a compiled model about its static equilibrium; the error says why there
/// is none or why the model cannot be linearised (a massless coordinate).
pub fn linearise(model: &CompiledModel) -> Result<LinearSystem, String> {
    if model.n == 0 {
        return Err("the model has no coordinates: nothing to linearise".into());
    }
    if let Some(i) = model.inertia.iter().position(|&m| m <= 0.0) {
        return Err(format!(
            "coordinate `{}` has no inertia (a massless body); linear analysis needs every coordinate to carry mass",
            model.coord_names[i]
        ));
    }
    let y = static_equilibrium(model)?;
    let modes = modes_at(model, 0.0, &y);
    let mut ev = model.evaluator();
    let (k, d) = force_jacobian_blocks(model, &mut ev, 0.0, &y, &modes, true);
    if !k.iter().chain(d.iter()).all(|v| v.is_finite()) {
        return Err("the Jacobian at the static equilibrium is not finite".into());
    }
    let kt = k.transpose();
    let scale = k.amax();
    let stiffness_asymmetry = if scale > 0.0 {
        (&k - &kt).amax() / scale
    } else {
        0.0
    };
    let dt = d.transpose();
    Ok(LinearSystem {
        coordinates: model.coord_names.clone(),
        mass: DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&model.inertia)),
        damping: (&d + &dt) * 0.5,
        gyroscopic: (&d - &dt) * 0.5,
        stiffness: k,
        equilibrium: y,
        contact_modes: modes,
        stiffness_asymmetry,
    })
}

impl LinearSystem {
    /// Number of coordinates.
    pub fn n(&self) -> usize {
        self.coordinates.len()
    }

    /// The first-order system matrix A = [[0, I], [-M^-1 K, -M^-1 (C + G)]] (2n x 2n)
    /// for given stiffness and velocity blocks.
    pub fn state_matrix(&self, k: &DMatrix<f64>, d: &DMatrix<f64>) -> DMatrix<f64> {
        let n = self.n();
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = 1.0;
            let inv = 1.0 / self.mass[(i, i)];
            for j in 0..n {
                a[(n + i, j)] = -k[(i, j)] * inv;
                a[(n + i, n + j)] = -d[(i, j)] * inv;
            }
        }
        a
    }
}
