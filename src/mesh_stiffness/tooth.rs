//! Compliance of one tooth as a non-uniform cantilever (potential energy method).
//!
//! External teeth: Yang & Lin (1987) bending and axial terms, Tian (2004) shear term, in
//! the involute-angle form of Tian (2004); where the root circle lies inside the base
//! circle, the piece between them is Liang, Zuo & Pandey's (2014) rectangle of
//! half-thickness R_b sin(alpha_2). Internal (ring) teeth: the same energies over the
//! internal involute (Liang, Zuo & Pandey 2014, Sec. 2.2). Cracked section: Chen & Shao
//! (2011) / Liang et al. (2014): wherever the healthy half-thickness exceeds h_q, the
//! section is h_x + h_q wide instead of 2 h_x.

use super::quadrature::GaussLegendre;
use super::StiffnessError;

/// Standard full-depth tooth: addendum 1 m.
pub(crate) const ADDENDUM: f64 = 1.0;
/// Standard full-depth tooth: dedendum 1.25 m.
pub(crate) const DEDENDUM: f64 = 1.25;

/// Involute function inv(a) = tan(a) - a.
pub(crate) fn inv(a: f64) -> f64 {
    a.tan() - a
}

/// The three flexibility terms (m/N) of one tooth at one contact position.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ToothCompliance {
    /// 1/k_b.
    pub bending: f64,
    /// 1/k_s.
    pub shear: f64,
    /// 1/k_a.
    pub axial: f64,
}

impl ToothCompliance {
    /// 1/k_b + 1/k_s + 1/k_a.
    pub fn total(&self) -> f64 {
        self.bending + self.shear + self.axial
    }

    fn add(&mut self, o: ToothCompliance) {
        self.bending += o.bending;
        self.shear += o.shear;
        self.axial += o.axial;
    }
}

/// How the crack weakens a tooth (Liang, Zuo & Pandey 2014, with the strip below the root
/// circle down to the crack-tip depth; see docs/mesh_stiffness.md).
#[derive(Clone, Debug)]
struct CrackSection {
    /// Distance of the crack tip from the tooth centreline, h_q = h_c - q1 sin(nu).
    hq: f64,
    /// Involute angle where the healthy half-thickness equals h_q: between it and the
    /// root the section is cracked (h_x + h_q), towards the tip it is healthy.
    alpha_g: f64,
    /// Centreline coordinates of the strip from the crack-tip depth to the root chord.
    strip: (f64, f64),
    /// Root radius R_r, which bounds the strip's section on the cracked side.
    r_root: f64,
    /// Half-thickness at the root, h_c.
    hc: f64,
    /// Lateral extent of the crack, q1 sin(nu).
    q_lat: f64,
}

/// External or internal tooth flank.
#[derive(Clone, Debug)]
enum Flank {
    /// External involute, alpha_2 = pi/(2Z) + inv(alpha_0); alpha runs from the contact
    /// point (-alpha_1) to `alpha_end` (the base circle, or the root circle when that lies
    /// outside the base circle).
    External {
        alpha2: f64,
        alpha_end: f64,
        /// Liang's rectangle between the root chord and the base circle, as centreline
        /// coordinates (lo, hi) and its half-thickness; None when R_r >= R_b.
        rect: Option<(f64, f64, f64)>,
    },
    /// Internal involute, alpha_2 = pi/(2Z) - inv(alpha_0); alpha runs from the contact
    /// point (alpha_1) out to the root circle.
    Internal { alpha2: f64, alpha_root: f64 },
}

/// One gear's tooth, ready to give its compliance at any contact position.
#[derive(Clone, Debug)]
pub(crate) struct Tooth {
    rb: f64,
    e: f64,
    nu: f64,
    width: f64,
    flank: Flank,
    /// Smallest and largest roll length (distance from the base tangent point along the
    /// line of action) the flank covers: contact must lie within.
    roll_range: (f64, f64),
    crack: Option<CrackSection>,
}

/// Geometry and material of one gear as the tooth model needs them.
pub(crate) struct ToothInput {
    pub teeth: f64,
    pub module: f64,
    pub pressure_angle: f64,
    pub width: f64,
    pub e: f64,
    pub nu: f64,
    pub internal: bool,
}

impl Tooth {
    /// Builds a tooth; `crack` = (level, angle) for a cracked tooth.
    pub(crate) fn new(g: &ToothInput, crack: Option<(f64, f64)>) -> Result<Self, StiffnessError> {
        let z = g.teeth;
        let a0 = g.pressure_angle;
        let r = z * g.module / 2.0;
        let rb = r * a0.cos();
        if g.internal {
            if crack.is_some() {
                return Err(StiffnessError::Crack(
                    "a crack on an internal gear is not modelled".into(),
                ));
            }
            let alpha2 = std::f64::consts::PI / (2.0 * z) - inv(a0);
            let r_tip = r - ADDENDUM * g.module;
            let r_root = r + DEDENDUM * g.module;
            if r_tip <= rb {
                return Err(StiffnessError::Geometry(format!(
                    "internal gear with {z} teeth: tip circle {r_tip} m inside the base circle {rb} m"
                )));
            }
            let roll_tip = (r_tip * r_tip - rb * rb).sqrt();
            let roll_root = (r_root * r_root - rb * rb).sqrt();
            return Ok(Self {
                rb,
                e: g.e,
                nu: g.nu,
                width: g.width,
                flank: Flank::Internal {
                    alpha2,
                    alpha_root: alpha2 + roll_root / rb,
                },
                roll_range: (roll_tip, roll_root),
                crack: None,
            });
        }
        let alpha2 = std::f64::consts::PI / (2.0 * z) + inv(a0);
        let r_tip = r + ADDENDUM * g.module;
        let r_root = r - DEDENDUM * g.module;
        let roll_tip = (r_tip * r_tip - rb * rb).sqrt();
        let alpha_tip = alpha2 - roll_tip / rb;
        // Half-thickness and centreline coordinate of the external involute at alpha.
        let h = |a: f64| rb * (a.sin() + (alpha2 - a) * a.cos());
        let x = |a: f64| rb * (a.cos() - (alpha2 - a) * a.sin());
        let (alpha_end, rect, hc, u_root, roll_min) = if r_root < rb {
            let hc = rb * alpha2.sin();
            if hc >= r_root {
                return Err(StiffnessError::Geometry(format!(
                    "gear with {z} teeth: root half-thickness exceeds the root radius"
                )));
            }
            let u_root = (r_root * r_root - hc * hc).sqrt();
            let u_base = rb * alpha2.cos();
            (alpha2, Some((u_root, u_base, hc)), hc, u_root, 0.0)
        } else {
            let roll_root = (r_root * r_root - rb * rb).sqrt();
            let a_end = alpha2 - roll_root / rb;
            (a_end, None, h(a_end), x(a_end), roll_root)
        };
        if h(alpha_tip) <= 0.0 {
            return Err(StiffnessError::Geometry(format!(
                "gear with {z} teeth: pointed tooth (no thickness at the tip circle)"
            )));
        }
        let crack = match crack {
            None => None,
            Some((level, nu_c)) => {
                if !(0.0..=0.5).contains(&level) {
                    return Err(StiffnessError::Crack(format!(
                        "crack level {level} outside [0, 0.5]: a crack past the tooth centreline is not modelled"
                    )));
                }
                if !(nu_c > 0.0 && nu_c < std::f64::consts::FRAC_PI_2) {
                    return Err(StiffnessError::Crack(format!(
                        "crack angle {nu_c} rad must lie in (0, pi/2)"
                    )));
                }
                let q1 = level * 2.0 * hc / nu_c.sin();
                let hq = hc - q1 * nu_c.sin();
                let depth = q1 * nu_c.cos();
                if depth >= u_root {
                    return Err(StiffnessError::Crack(
                        "the crack reaches the gear centre".into(),
                    ));
                }
                let hi = alpha_end.min(0.0);
                let alpha_g = if h(alpha_tip) >= hq {
                    alpha_tip
                } else {
                    // h increases monotonically with alpha on [alpha_tip, min(0, alpha_end)].
                    let (mut lo, mut up) = (alpha_tip, hi);
                    for _ in 0..80 {
                        let mid = 0.5 * (lo + up);
                        if h(mid) < hq {
                            lo = mid;
                        } else {
                            up = mid;
                        }
                    }
                    0.5 * (lo + up)
                };
                Some(CrackSection {
                    hq,
                    alpha_g,
                    strip: (u_root - depth, u_root),
                    r_root,
                    hc,
                    q_lat: q1 * nu_c.sin(),
                })
            }
        };
        Ok(Self {
            rb,
            e: g.e,
            nu: g.nu,
            width: g.width,
            flank: Flank::External {
                alpha2,
                alpha_end,
                rect,
            },
            roll_range: (roll_min, roll_tip),
            crack,
        })
    }

    /// Compliance with the contact at roll length `roll` (distance from this gear's base
    /// tangent point along the line of action), by `gl` on each smooth piece.
    pub(crate) fn compliance(
        &self,
        roll: f64,
        gl: &GaussLegendre,
    ) -> Result<ToothCompliance, StiffnessError> {
        let tol = 1e-9 * self.rb;
        if roll < self.roll_range.0 - tol || roll > self.roll_range.1 + tol {
            return Err(StiffnessError::Geometry(format!(
                "contact at roll length {roll} m is off the flank [{}, {}] m",
                self.roll_range.0, self.roll_range.1
            )));
        }
        let rb = self.rb;
        let el = self.e * self.width;
        let shear_k = 2.4 * (1.0 + self.nu);
        let mut out = ToothCompliance::default();
        match &self.flank {
            Flank::External {
                alpha2,
                alpha_end,
                rect,
            } => {
                let alpha2 = *alpha2;
                let alpha1 = roll / rb - alpha2;
                let (c, s) = (alpha1.cos(), alpha1.sin());
                let a_c = (-alpha1).clamp(alpha2 - self.roll_range.1 / rb, *alpha_end);
                // One smooth piece of the involute: bending and shear over the section
                // 2h (healthy) or h + h_q (cracked); axial always over the healthy
                // section, as in the thesis (eqs. 2.16-2.19 change only k_b and k_s).
                let mut add_piece = |lo: f64, hi: f64, hq: Option<f64>| {
                    if hi <= lo {
                        return;
                    }
                    let [b, w_inv, a_inv] = gl.integrate_n(lo, hi, |a| {
                        let (sa, ca) = a.sin_cos();
                        let h = rb * (sa + (alpha2 - a) * ca);
                        let x = rb * (ca - (alpha2 - a) * sa);
                        let dx = rb * (alpha2 - a) * ca;
                        let w = hq.map_or(2.0 * h, |q| h + q);
                        let arm = rb - c * x;
                        [12.0 * arm * arm / (w * w * w) * dx, dx / w, dx / (2.0 * h)]
                    });
                    out.add(ToothCompliance {
                        bending: b / el,
                        shear: shear_k * c * c * w_inv / el,
                        axial: s * s * a_inv / el,
                    });
                };
                match &self.crack {
                    None => add_piece(a_c, *alpha_end, None),
                    Some(cr) => {
                        let split = cr.alpha_g.max(a_c);
                        add_piece(a_c, split, None);
                        add_piece(split, *alpha_end, Some(cr.hq));
                    }
                }
                if let Some((lo, hi, hc)) = rect {
                    // Liang's rectangle, integrated in closed form (constant section).
                    let (lo, hi, hc) = (*lo, *hi, *hc);
                    let w = self.crack.as_ref().map_or(2.0 * hc, |cr| hc + cr.hq);
                    let len = hi - lo;
                    let cubes = (rb - c * lo).powi(3) - (rb - c * hi).powi(3);
                    out.add(ToothCompliance {
                        bending: 12.0 * cubes / (3.0 * c * el * w * w * w),
                        shear: shear_k * c * c * len / (el * w),
                        axial: s * s * len / (el * 2.0 * hc),
                    });
                }
                if let Some(cr) = &self.crack {
                    // The strip from the crack-tip depth up to the root chord (thesis eqs.
                    // 2.16-2.19, first integrals): section h_c + sqrt(R_r^2 - x^2) - q1 sin(nu).
                    let (lo, hi) = cr.strip;
                    if hi > lo {
                        let [b, w_inv] = gl.integrate_n(lo, hi, |x| {
                            let w = cr.hc + (cr.r_root * cr.r_root - x * x).sqrt() - cr.q_lat;
                            let arm = rb - c * x;
                            [12.0 * arm * arm / (w * w * w), 1.0 / w]
                        });
                        out.add(ToothCompliance {
                            bending: b / el,
                            shear: shear_k * c * c * w_inv / el,
                            axial: 0.0,
                        });
                    }
                }
            }
            Flank::Internal { alpha2, alpha_root } => {
                let alpha2 = *alpha2;
                let alpha1 = alpha2 + roll / rb;
                let (c, s) = (alpha1.cos(), alpha1.sin());
                let [b, w_inv] = gl.integrate_n(alpha1, *alpha_root, |a| {
                    let (sa, ca) = a.sin_cos();
                    let w = 2.0 * rb * (sa - (a - alpha2) * ca);
                    let x = rb * (ca + (a - alpha2) * sa);
                    let dx = rb * (a - alpha2) * ca;
                    let arm = rb - c * x;
                    [12.0 * arm * arm / (w * w * w) * dx, dx / w]
                });
                out.add(ToothCompliance {
                    bending: b / el,
                    shear: shear_k * c * c * w_inv / el,
                    axial: s * s * w_inv / el,
                });
            }
        }
        Ok(out)
    }
}
