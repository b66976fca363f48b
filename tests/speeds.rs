//! Kinematics from the constraints: a model states the input's speed, gearc derives the
//! others through meshes (ratio and sign from teeth and kind, in the frame of each mesh's
//! line of centres) and joints, and says where each came from; a stated speed that the
//! train contradicts stays an error (tests/broken: speed_across_joint, wheel_at_rest).

use gearc::lang::{describe, load_str, LoadOptions};
use gearc::model::{InstanceModel, SpeedFrom};
use std::f64::consts::PI;

fn load(text: &str) -> InstanceModel {
    match load_str("speeds.gear", text, &LoadOptions::default()) {
        Ok(l) => l.model,
        Err(f) => panic!("{}", gearc::lang::render(&f.diagnostics, &f.sources)),
    }
}

fn body<'a>(m: &'a InstanceModel, name: &str) -> &'a gearc::model::Body {
    m.bodies.iter().find(|b| b.name == name).unwrap()
}

fn rpm(w: f64) -> f64 {
    w * 30.0 / PI
}

/// A compound train: pinion (20) drives gear1 (60); gear2 (18) on gear1's shaft drives
/// the wheel (54). Only the pinion's speed is stated.
const COMPOUND: &str = r#"
body pinion(mass = 0.5 kg, inertia = 1e-4 kg*m^2, speed = 3000 rpm, base_radius = 18 mm)
body gear1(mass = 2 kg, inertia = 2e-3 kg*m^2, base_radius = 54 mm, position = [80 mm, 0 m])
body gear2(mass = 0.5 kg, inertia = 1e-4 kg*m^2, base_radius = 16 mm, position = [80 mm, 0 m])
body wheel(mass = 2 kg, inertia = 2e-3 kg*m^2, base_radius = 48 mm, position = [80 mm, 72 mm])
bearing b0(body = pinion, stiffness = 1e8 N/m)
bearing b1(body = gear1, stiffness = 1e8 N/m)
bearing b3(body = wheel, stiffness = 1e8 N/m)
mesh m1(a = pinion, b = gear1, teeth = [20, 60], module = 2 mm, stiffness = 1e9 N/m)
joint shaft(a = gear1, b = gear2, dofs = [x, y, rot])
mesh m2(a = gear2, b = wheel, teeth = [18, 54], module = 2 mm, stiffness = 1e9 N/m)
"#;

#[test]
fn a_compound_train_takes_its_speeds_from_the_input() {
    let m = load(COMPOUND);
    let w = |n: &str| rpm(body(&m, n).speed);
    assert!((w("pinion") - 3000.0).abs() < 1e-9);
    assert!((w("gear1") + 1000.0).abs() < 1e-9, "{}", w("gear1"));
    assert!((w("gear2") + 1000.0).abs() < 1e-9, "{}", w("gear2"));
    assert!((w("wheel") - 1000.0 / 3.0).abs() < 1e-9, "{}", w("wheel"));
    assert_eq!(body(&m, "pinion").speed_from, SpeedFrom::Stated);
    assert_eq!(
        body(&m, "gear2").speed_from,
        SpeedFrom::Derived {
            via: "joint `shaft`".into(),
            from: "gear1".into()
        }
    );
    let listing = describe(&m);
    assert!(
        listing.contains("derived from `gear2` through mesh `m2`"),
        "{listing}"
    );
    // The mesh frequencies follow: m1 at 20 x 3000 rpm, m2 at 18 x 1000 rpm.
    let f = |name: &str| {
        let mesh = m.meshes.iter().find(|x| x.name == name).unwrap();
        gearc::model::kinematics::mesh_kinematics(&m, mesh)
            .unwrap()
            .frequency
    };
    assert!((f("m1") - 1000.0).abs() < 1e-9, "{}", f("m1"));
    assert!((f("m2") - 300.0).abs() < 1e-9, "{}", f("m2"));
}

#[test]
fn a_planetary_stage_derives_planet_and_sun_speeds_in_the_carrier_frame() {
    // Ring fixed (stated 0), carrier frame stated; the sun and planets are derived: the
    // planet's relative speed is -(w_r - W) Z_r / Z_p, the sun's from the planet.
    let text = r#"
param zs = 21
param zp = 30
param zr = 81
param m = 2 mm
param wc = 300 rpm
frame carrier(speed = wc)
body ring(mass = 5 kg, inertia = 0.05 kg*m^2, speed = 0 rad/s, frame = carrier,
          base_radius = zr * m / 2 * cos(20 deg))
body sun(mass = 0.5 kg, inertia = 1e-4 kg*m^2, frame = carrier, base_radius = zs * m / 2 * cos(20 deg))
bearing bs(body = sun, stiffness = 1e8 N/m)
body carrier_body(mass = 3 kg, inertia = 0.02 kg*m^2, frame = carrier)
bearing bc(body = carrier_body, stiffness = 1e8 N/m)
bearing br(body = ring, stiffness = 1e8 N/m, torsional_stiffness = 1e9 N*m/rad)
for i in 1:3 {
    body planet[i](mass = 1 kg, inertia = 1e-3 kg*m^2, frame = carrier,
                   position = [(zs + zp) * m / 2 * cos(2 * pi * (i - 1) / 3),
                               (zs + zp) * m / 2 * sin(2 * pi * (i - 1) / 3)],
                   base_radius = zp * m / 2 * cos(20 deg))
    bearing pb[i](body = planet[i], on = carrier_body, stiffness = 1e8 N/m)
    mesh rp[i](a = ring, b = planet[i], kind = internal, teeth = [zr, zp], module = m, stiffness = 1e9 N/m)
    mesh sp[i](a = sun, b = planet[i], teeth = [zs, zp], module = m, stiffness = 1e9 N/m)
}
"#;
    let m = load(text);
    let wc = 300.0;
    let planet = wc + (0.0 - wc) * 81.0 / 30.0;
    let sun = wc + (planet - wc) * 30.0 / -21.0;
    for i in 1..=3 {
        let p = body(&m, &format!("planet[{i}]"));
        assert!((rpm(p.speed) - planet).abs() < 1e-9, "{}", rpm(p.speed));
    }
    let s = body(&m, "sun");
    assert!((rpm(s.speed) - sun).abs() < 1e-9, "{}", rpm(s.speed));
    // Ring fixed: sun / carrier = 1 + Z_r / Z_s.
    assert!((sun / wc - (1.0 + 81.0 / 21.0)).abs() < 1e-12);
}

#[test]
fn a_body_no_relation_reaches_keeps_its_frames_speed() {
    let m = load(
        "frame turning(speed = 10 rad/s)\nbody hub(mass = 1 kg, inertia = 1e-3 kg*m^2, frame = turning)\n",
    );
    assert_eq!(body(&m, "hub").speed, 10.0);
    assert_eq!(body(&m, "hub").speed_from, SpeedFrom::Frame);
}
