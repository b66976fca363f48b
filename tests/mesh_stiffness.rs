//! Mesh stiffness of the thesis gearbox (stage 2: sun 19, planet 31 x4, ring 81) against
//! the numbers in `data/reference.toml`, plus independent checks: monotonicity in crack
//! length, quadrature convergence, and a brute-force re-evaluation of one tooth pair.

use gearc::mesh_stiffness::{
    contact_ratio_closed_form, pair_stiffness, pair_stiffness_with, single_pair_stiffness, Crack,
    GearSpec, PairSpec, Resolution, StiffnessCache, StiffnessError,
};
use gearc::model::MeshKind;
use std::f64::consts::PI;

/// The reference file, parsed.
fn reference() -> toml::Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/reference.toml");
    let text = std::fs::read_to_string(path).expect("data/reference.toml");
    text.parse().expect("valid TOML")
}

/// The `value` field of the [[value]] entry with this id.
fn value(r: &toml::Value, id: &str) -> toml::Value {
    r["value"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["id"].as_str() == Some(id))
        .unwrap_or_else(|| panic!("no value {id}"))["value"]
        .clone()
}

fn num(v: &toml::Value) -> f64 {
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .unwrap()
}

fn nums(v: &toml::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(num).collect()
}

/// The thesis gears: teeth [sun, planet, ring], and the shared gear data.
struct Thesis {
    teeth: [u32; 3],
    module: f64,
    gear: GearSpec,
}

/// Module 3.175 mm, not the printed 3.2 mm: see `known_inconsistencies.module` (checked
/// below against the base radii in the same file).
const MODULE: f64 = 3.175e-3;

fn thesis() -> Thesis {
    let r = reference();
    let t = nums(&value(&r, "input.teeth.stage2"));
    let gear = GearSpec {
        teeth: 0,
        module: MODULE,
        pressure_angle: num(&value(&r, "input.pressure_angle")).to_radians(),
        face_width: num(&value(&r, "input.face_width")),
        youngs_modulus: num(&value(&r, "input.youngs_modulus")),
        poisson: num(&value(&r, "input.poisson")),
    };
    Thesis {
        teeth: [t[0] as u32, t[1] as u32, t[2] as u32],
        module: MODULE,
        gear,
    }
}

impl Thesis {
    fn g(&self, teeth: u32) -> GearSpec {
        GearSpec {
            teeth,
            ..self.gear.clone()
        }
    }

    fn sun_planet(&self, level: Option<f64>) -> PairSpec {
        PairSpec {
            kind: MeshKind::External,
            a: self.g(self.teeth[0]),
            b: self.g(self.teeth[1]),
            crack: level.map(|level| Crack {
                gear: 0,
                level,
                angle: PI / 4.0,
            }),
            fillet_foundation: false,
        }
    }

    fn ring_planet(&self) -> PairSpec {
        PairSpec {
            kind: MeshKind::Internal,
            a: self.g(self.teeth[2]),
            b: self.g(self.teeth[1]),
            crack: None,
            fillet_foundation: false,
        }
    }
}

#[test]
fn module_3_175_reproduces_the_base_radii() {
    let r = reference();
    let th = thesis();
    let printed = num(&value(&r, "input.module"));
    assert_eq!(printed, 3.2, "the file prints 3.2 mm");
    let radii = nums(&value(&r, "input.base_radius"));
    for (z, rb) in th.teeth.iter().zip(radii) {
        let ours = *z as f64 * th.module / 2.0 * th.gear.pressure_angle.cos() * 1e3;
        assert!(
            (ours - rb).abs() < 0.06,
            "{z} teeth: {ours:.2} mm vs {rb} mm"
        );
    }
}

#[test]
fn minimum_sun_planet_stiffness_matches_the_thesis_within_10_percent() {
    let r = reference();
    let th = thesis();
    println!("crack   k_sp1_min computed   thesis      diff");
    for row in value(&r, "result.k_sp1_min").as_array().unwrap() {
        let row = nums(row);
        let (level, k_thesis) = (row[0], row[1]);
        let p = pair_stiffness(&th.sun_planet(Some(level))).unwrap();
        let k = p.table.min();
        let rel = (k - k_thesis) / k_thesis;
        println!(
            "{:>4.0} %  {k:>14.4e}   {k_thesis:>9.2e}  {:>+6.2} %",
            level * 100.0,
            rel * 100.0
        );
        assert!(rel.abs() < 0.10, "level {level}: {k:.4e} vs {k_thesis:.2e}");
    }
}

#[test]
fn contact_ratios_match_the_closed_form() {
    let th = thesis();
    let [zs, zp, zr] = th.teeth;
    let a0 = th.gear.pressure_angle;
    let sp = pair_stiffness(&th.sun_planet(None)).unwrap();
    let rp = pair_stiffness(&th.ring_planet()).unwrap();
    let cf_sp = contact_ratio_closed_form(MeshKind::External, zs, zp, th.module, a0);
    let cf_rp = contact_ratio_closed_form(MeshKind::Internal, zr, zp, th.module, a0);
    println!(
        "contact ratio sun-planet {:.5} (closed form {cf_sp:.5})",
        sp.contact_ratio
    );
    println!(
        "contact ratio ring-planet {:.5} (closed form {cf_rp:.5})",
        rp.contact_ratio
    );
    assert!((sp.contact_ratio - cf_sp).abs() < 1e-9);
    assert!((rp.contact_ratio - cf_rp).abs() < 1e-9);
    // physics.md (an independent implementation): 1.6022 and 1.9397.
    assert!((sp.contact_ratio - 1.6022).abs() < 5e-5);
    assert!((rp.contact_ratio - 1.9397).abs() < 5e-5);
    // The table's zone change is at contact ratio - 1.
    assert_eq!(sp.table.jumps().len(), 2);
    assert!((sp.table.jumps()[1] - (sp.contact_ratio - 1.0)).abs() < 1e-12);
    assert!((rp.table.jumps()[1] - (rp.contact_ratio - 1.0)).abs() < 1e-12);
}

#[test]
fn double_contact_duration_is_theta_d() {
    // physics.md: theta_D from the sun's rotation angles (law of cosines, units of m/2).
    let th = thesis();
    let (zs, zp) = (th.teeth[0] as f64, th.teeth[1] as f64);
    let a0 = th.gear.pressure_angle;
    let loa = ((zp + 2.0).powi(2) + (zs + zp).powi(2)
        - 2.0 * (zp + 2.0) * (zs + zp) * ((zp * a0.cos() / (zp + 2.0)).acos() - a0).cos())
    .sqrt();
    let theta_d = (zs * a0.cos() / (zs + 2.0)).acos().tan()
        - 2.0 * PI / zs
        - (zs * a0.cos() / loa).acos().tan();
    assert!((theta_d - 0.19916).abs() < 5e-5, "theta_D = {theta_d}");
    let sp = pair_stiffness(&th.sun_planet(None)).unwrap();
    // The double-contact zone [0, jump] in sun rotation: one cycle = 2 pi / Zs.
    let from_table = sp.table.jumps()[1] * 2.0 * PI / zs;
    println!("theta_D: table {from_table:.5} rad, angle formula {theta_d:.5} rad");
    assert!((from_table - theta_d).abs() < 1e-9);
}

#[test]
fn healthy_tables_repeat_every_tooth_cycle() {
    let r = reference();
    let th = thesis();
    let fm = num(&value(&r, "derived.mesh_frequency"));
    for spec in [th.sun_planet(None), th.ring_planet()] {
        let p = pair_stiffness(&spec).unwrap();
        assert_eq!(p.table.period, 1.0);
        // In time: one cycle = one mesh period 1/f_m.
        let period_s = p.table.period / fm;
        assert!((period_s - 1.0 / 11.970).abs() < 1e-9);
        for i in 0..200 {
            let x = i as f64 * 0.00731;
            // Equal up to the rounding of x + n reduced back into [0, 1).
            let k = p.table.eval(x);
            assert!((k - p.table.eval(x + 1.0)).abs() < 1e-9 * k);
            assert!((k - p.table.eval(x + 7.0)).abs() < 1e-9 * k);
        }
        // Double contact is stiffer than single contact.
        let jump = p.table.jumps()[1];
        assert!(p.table.eval(jump - 1e-9) > p.table.eval(jump) * 1.2);
    }
}

#[test]
fn cracked_table_spans_the_sun_and_differs_only_while_the_cracked_tooth_meshes() {
    let th = thesis();
    let healthy = pair_stiffness(&th.sun_planet(None)).unwrap();
    let cracked = pair_stiffness(&th.sun_planet(Some(0.5))).unwrap();
    let eps = cracked.contact_ratio;
    assert_eq!(cracked.table.period, th.teeth[0] as f64);
    for i in 0..4000 {
        let x = i as f64 * 19.0 / 4000.0 + 1e-7;
        let (h, c) = (healthy.table.eval(x), cracked.table.eval(x));
        if x < eps {
            assert!(c < h, "x = {x}: cracked {c} vs healthy {h}");
        } else {
            assert!((c - h).abs() <= 1e-9 * h, "x = {x}");
        }
    }
}

#[test]
fn crack_drop_intervals_match_the_thesis_within_0_02_s() {
    let r = reference();
    let th = thesis();
    let zs = th.teeth[0] as f64;
    let fm = num(&value(&r, "derived.mesh_frequency"));
    let healthy = pair_stiffness(&th.sun_planet(None)).unwrap();
    let cracked = pair_stiffness(&th.sun_planet(Some(0.5))).unwrap();
    // Where the cracked table lies below the healthy one, within one period (cycles).
    let n = 190_000;
    let below: Vec<f64> = (0..n)
        .map(|i| i as f64 * zs / n as f64)
        .filter(|&x| cracked.table.eval(x) < healthy.table.eval(x) * (1.0 - 1e-9))
        .collect();
    let (start, end) = (below[0], *below.last().unwrap());
    assert!(start < 1e-3 && (end - cracked.contact_ratio).abs() < 1e-3);
    // Planet n's sun mesh lags planet 1's by (n - 1) Zs / 4 cycles (physics.md: the sun
    // turns at 0.63 Hz relative to the carrier, f_m = 11.970 Hz); the fractional part of
    // the lag is the Parker-Lin phase (tests/regress_mesh_phasing.rs checks the model's).
    println!("planet  start s (thesis)   end s (thesis)");
    for row in value(&r, "derived.crack_drop_intervals")
        .as_array()
        .unwrap()
    {
        let row = nums(row);
        let (planet, t0, t1) = (row[0] as usize, row[1], row[2]);
        let lag = (planet - 1) as f64 * zs / 4.0;
        // The occurrence nearest the thesis window: lag + k Zs cycles.
        let k = ((t0 * fm - lag) / zs).round();
        let s0 = (start + lag + k * zs) / fm;
        let s1 = (end + lag + k * zs) / fm;
        println!("{planet}       {s0:.3} ({t0:.2})      {s1:.3} ({t1:.2})");
        assert!(
            (s0 - t0).abs() < 0.02 && (s1 - t1).abs() < 0.02,
            "planet {planet}"
        );
    }
}

#[test]
fn pitch_offsets_lie_where_the_geometry_puts_them() {
    let th = thesis();
    let sp = pair_stiffness(&th.sun_planet(None)).unwrap();
    let rp = pair_stiffness(&th.ring_planet()).unwrap();
    println!(
        "pitch offset sun-planet {:.5}, ring-planet {:.5}",
        sp.pitch_offset, rp.pitch_offset
    );
    assert!(sp.pitch_offset > 0.0 && sp.pitch_offset < sp.contact_ratio);
    assert!(rp.pitch_offset > 0.0 && rp.pitch_offset < rp.contact_ratio);
    // Contact starts where the driven gear's tip circle crosses the line of action, so
    // the path from there to the pitch point is that gear's addendum path.
    let (m, a0) = (th.module, th.gear.pressure_angle);
    let pb = PI * m * a0.cos();
    let addendum_path = |z: f64, tip: f64| {
        let (r, rb) = (z * m / 2.0, z * m / 2.0 * a0.cos());
        let ra = r + tip * m;
        ((ra * ra - rb * rb).sqrt() - r * a0.sin()).abs() / pb
    };
    assert!((sp.pitch_offset - addendum_path(31.0, 1.0)).abs() < 1e-9);
    assert!((rp.pitch_offset - addendum_path(81.0, -1.0)).abs() < 1e-9);
}

#[test]
fn stiffness_falls_monotonically_with_crack_length() {
    let th = thesis();
    let tables: Vec<_> = (0..=10)
        .map(|i| {
            pair_stiffness(&th.sun_planet(Some(i as f64 * 0.05)))
                .unwrap()
                .table
        })
        .collect();
    for w in tables.windows(2) {
        assert!(w[1].min() < w[0].min());
        assert!(w[1].mean() < w[0].mean());
        for i in 0..=320 {
            let x = i as f64 * 1.6 / 320.0;
            assert!(w[1].eval(x) <= w[0].eval(x), "x = {x}");
        }
    }
}

#[test]
fn quadrature_converges_geometrically() {
    // Gauss-Legendre per smooth piece: the error of n points against 64 points.
    let th = thesis();
    let spec = th.sun_planet(Some(0.3));
    let at = |n: usize, q: f64| {
        let res = Resolution {
            gauss_points: n,
            ..Resolution::default()
        };
        single_pair_stiffness(&spec, q, true, &res).unwrap()
    };
    for q in [0.05, 0.8, 1.55] {
        let exact = at(64, q);
        let errs: Vec<f64> = [2, 4, 8, 16]
            .iter()
            .map(|&n| ((at(n, q) - exact) / exact).abs())
            .collect();
        println!("q = {q}: relative error with 2/4/8/16 points {errs:?}");
        assert!(errs[1] < errs[0] && errs[2] < errs[1]);
        assert!(errs[2] < 1e-4 && errs[3] < 1e-9);
    }
}

#[test]
fn table_resolution_interpolates_within_5e_5() {
    let th = thesis();
    for spec in [th.sun_planet(None), th.ring_planet()] {
        let fine = pair_stiffness_with(
            &spec,
            &Resolution {
                samples_per_cycle: 2000,
                ..Resolution::default()
            },
        )
        .unwrap();
        let p = pair_stiffness(&spec).unwrap();
        let mut worst: f64 = 0.0;
        for i in 0..997 {
            let x = i as f64 / 997.0;
            let (a, b) = (p.table.eval(x), fine.table.eval(x));
            worst = worst.max(((a - b) / b).abs());
        }
        println!("worst relative interpolation error at 100 knots/cycle: {worst:.2e}");
        assert!(worst < 5e-5);
    }
}

/// A brute-force re-evaluation of one external tooth, independent of the library's
/// involute-angle form: the flank in polar form (half-angle
/// psi(r) = pi/(2Z) + inv(a0) - inv(phi(r))), the force vector from the contact point to
/// the base tangent point, and composite Simpson in r (and in x over Liang's rectangle).
fn brute_force_tooth(z: f64, m: f64, a0: f64, e: f64, nu: f64, width: f64, roll: f64) -> f64 {
    let inv = |a: f64| a.tan() - a;
    let rb = z * m / 2.0 * a0.cos();
    let rr = (z - 2.5) * m / 2.0;
    let psi0 = PI / (2.0 * z) + inv(a0);
    let psi = |r: f64| psi0 - inv((rb / r).min(1.0).acos());
    // Contact point and the unit force (towards the base tangent point).
    let rc = (rb * rb + roll * roll).sqrt();
    let (pc, phic) = (psi(rc), (rb / rc).acos());
    let p = (rc * pc.sin(), rc * pc.cos());
    let t = (rb * (pc - phic).sin(), rb * (pc - phic).cos());
    let len = ((t.0 - p.0).powi(2) + (t.1 - p.1).powi(2)).sqrt();
    let f = ((t.0 - p.0) / len, (t.1 - p.1) / len);
    let g = e / (2.0 * (1.0 + nu));
    // Strain energy per unit force squared, per unit height, at a section at height y
    // with half-width h: bending, shear (factor 1.2) and axial.
    let density = |y: f64, h: f64| {
        let moment = p.0 * f.1 - (p.1 - y) * f.0;
        let area = 2.0 * h * width;
        let inertia = (2.0 * h).powi(3) * width / 12.0;
        moment * moment / (e * inertia) + 1.2 * f.0 * f.0 / (g * area) + f.1 * f.1 / (e * area)
    };
    let simpson = |a: f64, b: f64, n: usize, fun: &dyn Fn(f64) -> f64| {
        let h = (b - a) / n as f64;
        let mut s = fun(a) + fun(b);
        for i in 1..n {
            s += fun(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    };
    // Involute part, in r from the base circle to the contact radius.
    let involute = simpson(rb, rc, 20_000, &|r: f64| {
        let dr = 1e-7 * rb;
        let y = |r: f64| r * psi(r).cos();
        let dy = if r - dr < rb {
            (y(r + dr) - y(r)) / dr
        } else {
            (y(r + dr) - y(r - dr)) / (2.0 * dr)
        };
        density(y(r), r * psi(r).sin()) * dy
    });
    // Liang's rectangle between the root chord and the base circle.
    let hc = rb * psi0.sin();
    let rect = simpson((rr * rr - hc * hc).sqrt(), rb * psi0.cos(), 2_000, &|y| {
        density(y, hc)
    });
    involute + rect
}

#[test]
fn one_tooth_pair_agrees_with_an_independent_evaluation() {
    let th = thesis();
    let (zs, zp) = (th.teeth[0] as f64, th.teeth[1] as f64);
    let (m, a0) = (th.module, th.gear.pressure_angle);
    let (e, nu, w) = (th.gear.youngs_modulus, th.gear.poisson, th.gear.face_width);
    let spec = th.sun_planet(None);
    let res = Resolution::default();
    // At the pitch point: both roll lengths are r sin(a0).
    let q = pair_stiffness(&spec).unwrap().pitch_offset;
    let ours = single_pair_stiffness(&spec, q, false, &res).unwrap();
    let hertz = 4.0 * (1.0 - nu * nu) / (PI * e * w);
    let brute = 1.0
        / (hertz
            + brute_force_tooth(zs, m, a0, e, nu, w, zs * m / 2.0 * a0.sin())
            + brute_force_tooth(zp, m, a0, e, nu, w, zp * m / 2.0 * a0.sin()));
    println!("single pair at the pitch point: {ours:.6e} N/m, brute force {brute:.6e} N/m");
    assert!(((ours - brute) / brute).abs() < 1e-5);
    // Published value: the thesis (journal version Chen, Yang, Zuo & Tian, Sensors 21(8)
    // 2638, 2021, Fig. 4.3(a)) gives 1.1e9 N/m as the minimum healthy sun-planet
    // stiffness, which lies in the single-contact zone, i.e. one tooth pair.
    let single_min = pair_stiffness(&spec).unwrap().table.min();
    assert!(((single_min - 1.1e9) / 1.1e9).abs() < 0.05);
}

#[test]
fn cache_reuses_tables() {
    let th = thesis();
    let cache = StiffnessCache::new();
    let a = cache.get(&th.ring_planet()).unwrap();
    for level in [0.1, 0.2] {
        cache.get(&th.sun_planet(Some(level))).unwrap();
        let b = cache.get(&th.ring_planet()).unwrap();
        assert!(std::sync::Arc::ptr_eq(&a, &b));
    }
    assert_eq!(cache.len(), 3);
}

#[test]
fn rejects_what_is_not_modelled() {
    let th = thesis();
    let mut s = th.sun_planet(Some(0.6));
    assert!(matches!(pair_stiffness(&s), Err(StiffnessError::Crack(_))));
    s.crack = None;
    s.fillet_foundation = true;
    assert!(matches!(
        pair_stiffness(&s),
        Err(StiffnessError::Unavailable(_))
    ));
    let mut r = th.ring_planet();
    r.crack = Some(Crack {
        gear: 0,
        level: 0.1,
        angle: PI / 4.0,
    });
    assert!(matches!(pair_stiffness(&r), Err(StiffnessError::Crack(_))));
    let mut bad = th.sun_planet(None);
    bad.b.module = 2e-3;
    assert!(matches!(
        pair_stiffness(&bad),
        Err(StiffnessError::Geometry(_))
    ));
}
