//! Angle-varying mesh stiffness of spur gear pairs by the potential energy method
//! (Yang & Lin 1987; Tian 2004; Liang, Zuo & Pandey 2014), with a cracked tooth.
//!
//! [`pair_stiffness`] turns a [`PairSpec`] into a [`PairStiffness`], whose table is
//! indexed by mesh position in tooth cycles (one cycle = one base pitch of travel along
//! the line of action) with position 0 = the reference tooth pair entering contact.
//! Formulas, conventions and the resolution are in `docs/mesh_stiffness.md`.

mod quadrature;
mod tooth;

pub use tooth::ToothCompliance;

use crate::model::{MeshKind, Table};
use quadrature::GaussLegendre;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use tooth::{Tooth, ToothInput, ADDENDUM};

/// Material and tooth geometry of one gear.
#[derive(Clone, Debug, PartialEq)]
pub struct GearSpec {
    /// Number of teeth.
    pub teeth: u32,
    /// Module in m.
    pub module: f64,
    /// Pressure angle in rad.
    pub pressure_angle: f64,
    /// Face width in m.
    pub face_width: f64,
    /// Young's modulus in Pa.
    pub youngs_modulus: f64,
    /// Poisson's ratio.
    pub poisson: f64,
}

/// A straight root crack on one tooth (Liang, Zuo & Pandey 2014).
#[derive(Clone, Debug, PartialEq)]
pub struct Crack {
    /// Which gear of the pair carries the cracked tooth: 0 = `a`, 1 = `b`.
    pub gear: usize,
    /// Crack level as a fraction: crack length q1 = level * 2 h_c / sin(angle), so 0.5
    /// reaches the tooth centreline. Levels in [0, 0.5] are modelled.
    pub level: f64,
    /// Crack angle to the tooth centreline, rad (45 deg in the thesis).
    pub angle: f64,
}

/// A gear pair to compute.
#[derive(Clone, Debug, PartialEq)]
pub struct PairSpec {
    /// External or internal (`a` is the ring when internal).
    pub kind: MeshKind,
    /// First gear: the driver of an external pair (the sun), or the ring of an internal
    /// pair (driven by the planet in the carrier frame).
    pub a: GearSpec,
    /// Second gear (the planet).
    pub b: GearSpec,
    /// The cracked tooth, if any. With a crack on gear g the table spans Z_g cycles.
    pub crack: Option<Crack>,
    /// Include the fillet-foundation stiffness (Sainsot 2004); off to match the thesis.
    /// Not available yet: asking for it is an error.
    pub fillet_foundation: bool,
}

/// The result for one pair.
#[derive(Clone, Debug, PartialEq)]
pub struct PairStiffness {
    /// k (N/m) against mesh position in tooth cycles; position 0 = the reference (cracked)
    /// tooth pair entering contact; period 1, or Z of the cracked gear.
    pub table: Table,
    /// Contact ratio of the pair.
    pub contact_ratio: f64,
    /// Position (cycles from entering contact) where the reference pair passes the
    /// pitch point.
    pub pitch_offset: f64,
}

/// Why a stiffness cannot be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StiffnessError {
    /// The geometry is impossible (too few teeth, interference, non-positive sizes).
    #[error("invalid gear geometry: {0}")]
    Geometry(String),
    /// The crack level is outside [0, 0.5] or its path leaves the tooth.
    #[error("invalid crack: {0}")]
    Crack(String),
    /// A requested model option is not implemented.
    #[error("not available: {0}")]
    Unavailable(String),
}

/// Numerical resolution of the tables: knots per tooth cycle and Gauss-Legendre points
/// per smooth piece of each tooth integral.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Resolution {
    /// Knots per tooth cycle (spread over the double- and single-contact zones in
    /// proportion to their lengths, at least 2 per zone). Default 100: the linear
    /// interpolation error is then about 2e-5 of k.
    pub samples_per_cycle: usize,
    /// Gauss-Legendre points per smooth piece of each tooth integral. Default 16: the
    /// single-pair stiffness then agrees with 64 points to better than 1e-9.
    pub gauss_points: usize,
}

impl Default for Resolution {
    fn default() -> Self {
        Self {
            samples_per_cycle: 100,
            gauss_points: 16,
        }
    }
}

/// The pair prepared for evaluation: both teeth (healthy and, if any, cracked), the
/// Hertzian compliance and where contact runs along the line of action.
struct Pair {
    teeth: [Tooth; 2],
    cracked: Option<(usize, Tooth)>,
    /// 1/k_h (Yang & Sun 1985, generalised to two materials).
    hertz: f64,
    /// Roll length on the driver (gear a when external, the planet b when internal) at
    /// the start of contact.
    s_start: f64,
    /// Base pitch, m.
    base_pitch: f64,
    contact_ratio: f64,
    pitch_offset: f64,
    /// Distance between the two base tangent points along the line of action.
    tangent_gap: f64,
    kind: MeshKind,
    gl: GaussLegendre,
}

impl Pair {
    fn new(spec: &PairSpec, res: &Resolution) -> Result<Self, StiffnessError> {
        if spec.fillet_foundation {
            return Err(StiffnessError::Unavailable(
                "the fillet-foundation stiffness (Sainsot 2004) is not implemented".into(),
            ));
        }
        for (name, g) in [("a", &spec.a), ("b", &spec.b)] {
            let ok = g.teeth >= 5
                && g.module > 0.0
                && g.face_width > 0.0
                && g.youngs_modulus > 0.0
                && g.poisson > -1.0
                && g.poisson < 0.5
                && g.pressure_angle > 0.0
                && g.pressure_angle < std::f64::consts::FRAC_PI_4;
            if !(ok && g.module.is_finite() && g.face_width.is_finite()) {
                return Err(StiffnessError::Geometry(format!(
                    "gear {name}: teeth >= 5, positive module, width and modulus, Poisson in (-1, 0.5), pressure angle in (0, 45 deg) required"
                )));
            }
        }
        let (m, a0) = (spec.a.module, spec.a.pressure_angle);
        if (spec.b.module - m).abs() > 1e-12 * m || (spec.b.pressure_angle - a0).abs() > 1e-12 {
            return Err(StiffnessError::Geometry(
                "the two gears must share module and pressure angle".into(),
            ));
        }
        let internal = spec.kind == MeshKind::Internal;
        let input = |g: &GearSpec, internal: bool| ToothInput {
            teeth: g.teeth as f64,
            module: g.module,
            pressure_angle: g.pressure_angle,
            width: g.face_width,
            e: g.youngs_modulus,
            nu: g.poisson,
            internal,
        };
        let ia = input(&spec.a, internal);
        let ib = input(&spec.b, false);
        let teeth = [Tooth::new(&ia, None)?, Tooth::new(&ib, None)?];
        let cracked = match &spec.crack {
            None => None,
            Some(c) => {
                let inp = match c.gear {
                    0 => &ia,
                    1 => &ib,
                    g => {
                        return Err(StiffnessError::Crack(format!(
                            "gear index {g} is not 0 or 1"
                        )))
                    }
                };
                if !(c.level.is_finite() && c.angle.is_finite()) {
                    return Err(StiffnessError::Crack(
                        "level and angle must be finite".into(),
                    ));
                }
                Some((c.gear, Tooth::new(inp, Some((c.level, c.angle)))?))
            }
        };
        let (za, zb) = (spec.a.teeth as f64, spec.b.teeth as f64);
        if internal && za <= zb {
            return Err(StiffnessError::Geometry(
                "internal pair: the internal gear must have more teeth than the gear inside it"
                    .into(),
            ));
        }
        let (ra, rb) = (za * m / 2.0, zb * m / 2.0);
        let (rba, rbb) = (ra * a0.cos(), rb * a0.cos());
        let base_pitch = std::f64::consts::PI * m * a0.cos();
        let compliance_hertz = |g: &GearSpec| (1.0 - g.poisson * g.poisson) / g.youngs_modulus;
        let width = spec.a.face_width.min(spec.b.face_width);
        let hertz = 2.0 * (compliance_hertz(&spec.a) + compliance_hertz(&spec.b))
            / (std::f64::consts::PI * width);
        let roll_tip = |r: f64, rbase: f64, sign: f64| {
            let rt = r + sign * ADDENDUM * m;
            (rt * rt - rbase * rbase).sqrt()
        };
        // s = roll length on gear b for internal pairs, on gear a (the driver) for external.
        let (tangent_gap, s_start, s_end, s_pitch) = if internal {
            let gap = (ra - rb) * a0.sin();
            let start = roll_tip(ra, rba, -1.0) - gap;
            (gap, start, roll_tip(rb, rbb, 1.0), rb * a0.sin())
        } else {
            let gap = (ra + rb) * a0.sin();
            let start = gap - roll_tip(rb, rbb, 1.0);
            let end = roll_tip(ra, rba, 1.0);
            if end >= gap {
                return Err(StiffnessError::Geometry(
                    "interference: contact runs past the driven gear's base tangent point".into(),
                ));
            }
            (gap, start, end, ra * a0.sin())
        };
        if s_start <= 0.0 {
            return Err(StiffnessError::Geometry(
                "interference: contact starts inside the base circle".into(),
            ));
        }
        let contact_ratio = (s_end - s_start) / base_pitch;
        if contact_ratio < 1.0 {
            return Err(StiffnessError::Geometry(format!(
                "contact ratio {contact_ratio} below 1"
            )));
        }
        Ok(Self {
            teeth,
            cracked,
            hertz,
            s_start,
            base_pitch,
            contact_ratio,
            pitch_offset: (s_pitch - s_start) / base_pitch,
            tangent_gap,
            kind: spec.kind,
            gl: GaussLegendre::new(res.gauss_points),
        })
    }

    /// Roll lengths of the contact on gear a and gear b, `q` cycles after entering contact.
    fn rolls(&self, q: f64) -> (f64, f64) {
        let s = self.s_start + q * self.base_pitch;
        match self.kind {
            MeshKind::External => (s, self.tangent_gap - s),
            MeshKind::Internal => (s + self.tangent_gap, s),
        }
    }

    /// One tooth pair's compliances (gear a, gear b) at `q` cycles after entering
    /// contact; `cracked` selects the cracked tooth on the cracked gear.
    fn teeth_compliance(
        &self,
        q: f64,
        cracked: bool,
    ) -> Result<(ToothCompliance, ToothCompliance), StiffnessError> {
        let (sa, sb) = self.rolls(q);
        let pick = |g: usize| match (&self.cracked, cracked) {
            (Some((cg, t)), true) if *cg == g => t,
            _ => &self.teeth[g],
        };
        Ok((
            pick(0).compliance(sa, &self.gl)?,
            pick(1).compliance(sb, &self.gl)?,
        ))
    }

    /// One tooth pair's stiffness, eq. 2.13 of the thesis (Tian 2004).
    fn single(&self, q: f64, cracked: bool) -> Result<f64, StiffnessError> {
        let (ca, cb) = self.teeth_compliance(q, cracked)?;
        Ok(1.0 / (self.hertz + ca.total() + cb.total()))
    }
}

/// Computes the mesh stiffness table of a pair at the default [`Resolution`].
pub fn pair_stiffness(spec: &PairSpec) -> Result<PairStiffness, StiffnessError> {
    pair_stiffness_with(spec, &Resolution::default())
}

/// Computes the mesh stiffness table of a pair at a chosen resolution.
///
/// In each tooth cycle [m, m + 1) the zone [m, m + f] (f = frac(contact ratio)) has one
/// more pair in contact than (m + f, m + 1); both zone changes are exact jumps (two knots
/// at one x). The pair entering at position m is tooth m of the cracked gear; tooth 0 is
/// the cracked one, so the drop begins at 0 and lasts one contact ratio.
pub fn pair_stiffness_with(
    spec: &PairSpec,
    res: &Resolution,
) -> Result<PairStiffness, StiffnessError> {
    let pair = Pair::new(spec, res)?;
    let eps = pair.contact_ratio;
    let n_full = eps.floor();
    let f = eps - n_full;
    let n_full = n_full as usize;
    let period = match &spec.crack {
        Some(c) if c.gear == 0 => spec.a.teeth as usize,
        Some(_) => spec.b.teeth as usize,
        None => 1,
    };
    let per = res.samples_per_cycle.max(4) as f64;
    let n_a = ((per * f).ceil() as usize).max(2);
    let n_b = ((per * (1.0 - f)).ceil() as usize).max(2);
    // (t, pairs in contact) for every knot of one cycle; zone A then zone B.
    let mut knots: Vec<(f64, usize)> = Vec::with_capacity(n_a + n_b + 2);
    for i in 0..=n_a {
        knots.push((f * i as f64 / n_a as f64, n_full + 1));
    }
    for j in 0..=n_b {
        knots.push((f + (1.0 - f) * j as f64 / n_b as f64, n_full));
    }
    // Pair stiffness at q = t + j: healthy, and cracked if a crack is given.
    let eval = |cracked: bool| -> Result<Vec<Vec<f64>>, StiffnessError> {
        knots
            .iter()
            .map(|&(t, cnt)| {
                (0..cnt)
                    .map(|j| pair.single(t + j as f64, cracked))
                    .collect()
            })
            .collect()
    };
    let healthy = eval(false)?;
    let cracked = if spec.crack.is_some() {
        Some(eval(true)?)
    } else {
        None
    };
    let mut xs = Vec::with_capacity(period * knots.len());
    let mut ys = Vec::with_capacity(period * knots.len());
    for m in 0..period {
        for (k, &(t, cnt)) in knots.iter().enumerate() {
            let mut y = 0.0;
            for j in 0..cnt {
                // The pair j cycles into its contact is tooth m - j of the cracked gear.
                let tooth = (m + period - j % period) % period;
                y += match &cracked {
                    Some(c) if tooth == 0 => c[k][j],
                    _ => healthy[k][j],
                };
            }
            xs.push(m as f64 + t);
            ys.push(y);
        }
    }
    let table = Table::new(period as f64, xs, ys)
        .map_err(|e| StiffnessError::Geometry(format!("table: {e}")))?;
    Ok(PairStiffness {
        table,
        contact_ratio: eps,
        pitch_offset: pair.pitch_offset,
    })
}

/// Stiffness of one tooth pair (N/m), `q` cycles after it entered contact (q in [0,
/// contact ratio]); with `cracked` the pair includes the spec's cracked tooth. For tests
/// and for comparisons with published single-pair values.
pub fn single_pair_stiffness(
    spec: &PairSpec,
    q: f64,
    cracked: bool,
    res: &Resolution,
) -> Result<f64, StiffnessError> {
    Pair::new(spec, res)?.single(q, cracked)
}

/// The bending, shear and axial compliances of the two teeth (gear a, gear b) and the
/// Hertzian compliance 1/k_h of one pair, `q` cycles after it entered contact.
pub fn pair_compliances(
    spec: &PairSpec,
    q: f64,
    cracked: bool,
    res: &Resolution,
) -> Result<(ToothCompliance, ToothCompliance, f64), StiffnessError> {
    let pair = Pair::new(spec, res)?;
    let (a, b) = pair.teeth_compliance(q, cracked)?;
    Ok((a, b, pair.hertz))
}

/// Textbook contact ratio of a standard full-depth pair at standard centre distance
/// (e.g. Shigley; Litvin): external
/// [sqrt(ra1^2 - rb1^2) + sqrt(ra2^2 - rb2^2) - a sin(alpha)] / (pi m cos(alpha)),
/// internal [sqrt(ra_p^2 - rb_p^2) - sqrt(ra_r^2 - rb_r^2) + a sin(alpha)] / (pi m cos(alpha)).
/// `z_a` is the ring for an internal pair.
pub fn contact_ratio_closed_form(
    kind: MeshKind,
    z_a: u32,
    z_b: u32,
    module: f64,
    pressure_angle: f64,
) -> f64 {
    let (za, zb) = (z_a as f64, z_b as f64);
    let (c, s) = (pressure_angle.cos(), pressure_angle.sin());
    let path = |z: f64, tip: f64| {
        let ra = (z + 2.0 * tip) * module / 2.0;
        let rb = z * module * c / 2.0;
        (ra * ra - rb * rb).sqrt()
    };
    let len = match kind {
        MeshKind::External => path(za, 1.0) + path(zb, 1.0) - (za + zb) * module / 2.0 * s,
        MeshKind::Internal => path(zb, 1.0) - path(za, -1.0) + (za - zb) * module / 2.0 * s,
    };
    len / (std::f64::consts::PI * module * c)
}

/// A thread-safe in-memory cache of computed pairs, keyed by the exact bits of the
/// [`PairSpec`], so that a crack sweep reuses the healthy ring-planet tables.
#[derive(Debug, Default)]
pub struct StiffnessCache {
    map: Mutex<HashMap<Vec<u64>, Arc<PairStiffness>>>,
}

impl StiffnessCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The pair's stiffness, computed on first use (at the default resolution).
    pub fn get(&self, spec: &PairSpec) -> Result<Arc<PairStiffness>, StiffnessError> {
        let key = spec_key(spec);
        if let Some(hit) = self.lock().get(&key) {
            return Ok(hit.clone());
        }
        // Computed outside the lock so that other threads are not held up.
        let value = Arc::new(pair_stiffness(spec)?);
        Ok(self.lock().entry(key).or_insert(value).clone())
    }

    /// Number of cached pairs.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether the cache is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<Vec<u64>, Arc<PairStiffness>>> {
        // A panic while holding the lock cannot leave the map half-written.
        self.map.lock().unwrap_or_else(|e| e.into_inner())
    }
}

fn spec_key(spec: &PairSpec) -> Vec<u64> {
    let gear = |g: &GearSpec| {
        [
            g.teeth as u64,
            g.module.to_bits(),
            g.pressure_angle.to_bits(),
            g.face_width.to_bits(),
            g.youngs_modulus.to_bits(),
            g.poisson.to_bits(),
        ]
    };
    let mut key = vec![
        match spec.kind {
            MeshKind::External => 0,
            MeshKind::Internal => 1,
        },
        spec.fillet_foundation as u64,
    ];
    key.extend(gear(&spec.a));
    key.extend(gear(&spec.b));
    if let Some(c) = &spec.crack {
        key.extend([c.gear as u64, c.level.to_bits(), c.angle.to_bits()]);
    }
    key
}

#[cfg(test)]
mod tests;
