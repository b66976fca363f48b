//! Analytic checks through the whole back end (assembly, symbolic Jacobian, compiled
//! tapes, CVODE): models built directly as instance models, compared with closed forms.

use gearc::assemble::assemble;
use gearc::compile::CompiledModel;
use gearc::model::*;
use gearc::simulate::{simulate, Init, SimOptions, SimResult};
use std::f64::consts::PI;

fn frame(name: &str, speed: f64) -> Frame {
    Frame {
        name: name.into(),
        speed: Expr::Const(speed),
        span: Span::default(),
    }
}

fn body(name: &str, frame: usize, mass: f64, inertia: f64, dofs: Dofs, position: [f64; 2]) -> Body {
    Body {
        name: name.into(),
        frame,
        mass,
        inertia,
        dofs,
        position,
        speed: 0.0,
        speed_from: gearc::model::SpeedFrom::Stated,
        base_radius: None,
        span: Span::default(),
    }
}

fn bearing(name: &str, body: usize, anchor: Anchor, k: f64, c: f64, clearance: f64) -> Bearing {
    Bearing {
        name: name.into(),
        body,
        anchor,
        stiffness: [k, k],
        damping: [c, c],
        torsional_stiffness: 0.0,
        torsional_damping: 0.0,
        clearance,
        span: Span::default(),
    }
}

fn coord_output(name: &str, body: usize, coord: Coord) -> Output {
    Output {
        name: name.into(),
        unit: "m".into(),
        expr: Expr::Signal(Signal::Coord {
            body,
            coord,
            axes: Axes::Body,
            derivative: Derivative::Value,
        }),
        primary: false,
        span: Span::default(),
    }
}

fn run(m: &InstanceModel, opts: &SimOptions) -> SimResult {
    let sys = assemble(m).expect("assembles");
    let bps = sys.breakpoints(opts.t_end);
    let cm = CompiledModel::new(sys);
    let r = simulate(&cm, &bps, opts, |_| {});
    assert!(r.error.is_none(), "{:?}", r.error);
    r
}

const XY: Dofs = Dofs {
    x: true,
    y: true,
    rot: false,
};
const X: Dofs = Dofs {
    x: true,
    y: false,
    rot: false,
};
const ROT: Dofs = Dofs {
    x: false,
    y: false,
    rot: true,
};

fn oscillator(force: f64, clearance: f64) -> InstanceModel {
    InstanceModel {
        name: "oscillator".into(),
        frames: vec![frame("ground", 0.0)],
        bodies: vec![body("mass", 0, 2.0, 0.0, X, [0.0, 0.0])],
        bearings: vec![bearing("spring", 0, Anchor::Ground, 8.0e4, 0.0, clearance)],
        loads: vec![Load {
            name: "push".into(),
            body: 0,
            kind: LoadKind::ForceX,
            value: Expr::Const(force),
            span: Span::default(),
        }],
        outputs: vec![coord_output("x", 0, Coord::X)],
        ..Default::default()
    }
}

fn max_error_vs(r: &SimResult, exact: impl Fn(f64) -> f64) -> f64 {
    r.t.iter()
        .zip(&r.columns[0])
        .map(|(&t, &x)| (x - exact(t)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn single_oscillator_step_response_matches_closed_form_and_converges() {
    // m x'' + k x = F from rest: x = F/k (1 - cos(w t)).
    let m = oscillator(100.0, 0.0);
    let (k, mass, f): (f64, f64, f64) = (8.0e4, 2.0, 100.0);
    let w = (k / mass).sqrt();
    let exact = |t: f64| f / k * (1.0 - (w * t).cos());
    let mut errors = Vec::new();
    for rtol in [1e-5, 1e-7, 1e-9] {
        let opts = SimOptions {
            t_end: 0.2,
            rate: 2000.0,
            rtol,
            atol: 1e-14,
            init: Init::Zero,
            ..Default::default()
        };
        let r = run(&m, &opts);
        errors.push(max_error_vs(&r, exact) / (f / k));
    }
    assert!(errors[2] < 1e-6, "{errors:?}");
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
}

#[test]
fn static_equilibrium_of_the_oscillator_is_f_over_k() {
    let m = oscillator(100.0, 0.0);
    let opts = SimOptions {
        t_end: 0.05,
        rate: 1000.0,
        init: Init::Equilibrium,
        ..Default::default()
    };
    let r = run(&m, &opts);
    let expected = 100.0 / 8.0e4;
    for &x in &r.columns[0] {
        assert!((x - expected).abs() < 1e-9 * expected, "{x} vs {expected}");
    }
}

#[test]
fn two_gear_torsional_frequency_matches_k_sum_rb2_over_j() {
    // omega^2 = k (r1^2 / J1 + r2^2 / J2); mesh deflection under a torque step on gear 1
    // is delta = (r1 T / J1) / omega^2 (1 - cos omega t).
    let (z1, z2, module, alpha) = (20u32, 40u32, 3e-3, 20f64.to_radians());
    let (rp1, rp2) = (module * z1 as f64 / 2.0, module * z2 as f64 / 2.0);
    let (rb1, rb2) = (rp1 * alpha.cos(), rp2 * alpha.cos());
    let (j1, j2, k, torque) = (2e-3, 9e-3, 4e8, 10.0);
    let table = Table::new(1.0, vec![0.0, 1.0], vec![k, k]).unwrap();
    let m = InstanceModel {
        name: "pair".into(),
        frames: vec![frame("ground", 0.0)],
        bodies: vec![
            body("pinion", 0, 1.0, j1, ROT, [0.0, 0.0]),
            body("wheel", 0, 1.0, j2, ROT, [rp1 + rp2, 0.0]),
        ],
        meshes: vec![Mesh {
            name: "pair".into(),
            gear_a: 0,
            gear_b: 1,
            kind: MeshKind::External,
            teeth: [z1, z2],
            module,
            pressure_angle: alpha,
            base_radius: [rb1, rb2],
            drive_side: 1.0,
            stiffness: table,
            damping: 0.0,
            phase: None,
            phase_shift: 0.0,
            span: Span::default(),
        }],
        loads: vec![Load {
            name: "drive".into(),
            body: 0,
            kind: LoadKind::Torque,
            value: Expr::Const(torque),
            span: Span::default(),
        }],
        outputs: vec![Output {
            name: "delta".into(),
            unit: "m".into(),
            expr: Expr::Signal(Signal::MeshDeflection { mesh: 0 }),
            primary: false,
            span: Span::default(),
        }],
        ..Default::default()
    };
    let w = (k * (rb1 * rb1 / j1 + rb2 * rb2 / j2)).sqrt();
    let amp = rb1 * torque / j1 / (w * w);
    let opts = SimOptions {
        t_end: 20.0 * 2.0 * PI / w,
        rate: 40.0 * w / (2.0 * PI),
        rtol: 1e-11,
        atol: 1e-18,
        init: Init::Zero,
        ..Default::default()
    };
    let r = run(&m, &opts);
    let err = max_error_vs(&r, |t| amp * (1.0 - (w * t).cos()));
    assert!(err < 1e-5 * amp, "error {err:e} of amplitude {amp:e}");
}

#[test]
fn mass_spring_in_a_rotating_frame_matches_closed_form() {
    // A mass at radius r in a frame rotating at W, tied to the frame by an isotropic
    // spring: z = x + i y obeys z'' + 2 i W z' + (w0^2 - W^2) z = W^2 r.
    let (mass, k, r0, big_w) = (1.5, 6.0e3, 0.1, 20.0);
    let m = InstanceModel {
        name: "rotating".into(),
        frames: vec![frame("ground", 0.0), frame("spin", big_w)],
        bodies: vec![body("puck", 1, mass, 0.0, XY, [r0, 0.0])],
        bearings: vec![bearing("tether", 0, Anchor::Frame(1), k, 0.0, 0.0)],
        outputs: vec![
            coord_output("x", 0, Coord::X),
            coord_output("y", 0, Coord::Y),
        ],
        ..Default::default()
    };
    let w0 = (k / mass).sqrt();
    let zp = big_w * big_w * r0 / (w0 * w0 - big_w * big_w);
    let a = -zp * (1.0 + big_w / w0) / 2.0;
    let b = -zp * (1.0 - big_w / w0) / 2.0;
    let exact = |t: f64| {
        // z = zp + e^{-iWt} (a e^{i w0 t} + b e^{-i w0 t})
        let (p1, p2) = ((w0 - big_w) * t, (-w0 - big_w) * t);
        (
            zp + a * p1.cos() + b * p2.cos(),
            a * p1.sin() + b * p2.sin(),
        )
    };
    let opts = SimOptions {
        t_end: 1.0,
        rate: 1000.0,
        rtol: 1e-10,
        atol: 1e-15,
        init: Init::Zero,
        ..Default::default()
    };
    let r = run(&m, &opts);
    let mut err: f64 = 0.0;
    for (i, &t) in r.t.iter().enumerate() {
        let (x, y) = exact(t);
        err = err
            .max((r.columns[0][i] - x).abs())
            .max((r.columns[1][i] - y).abs());
    }
    assert!(err < 1e-6 * zp.abs(), "error {err:e} vs scale {zp:e}");
    // The static solve finds the closed-form equilibrium too.
    let opts = SimOptions {
        init: Init::Equilibrium,
        t_end: 0.01,
        ..opts
    };
    let r = run(&m, &opts);
    assert!((r.columns[0][0] - zp).abs() < 1e-9 * zp.abs());
}

#[test]
fn clearance_oscillator_period_matches_closed_form() {
    // Constant force F pushes a mass across a gap D into a spring k and back:
    // T = 2 sqrt(2 m D / F) + (pi + 2 asin(F / (k A))) / w, A = sqrt((F/k)^2 + (v1/w)^2).
    let (mass, k, f, gap) = (2.0f64, 8.0e4, 100.0, 1e-3);
    let m = oscillator(-f, gap);
    // Start at rest at x = 0 (centre of the gap); the force pushes towards -x.
    let w = (k / mass).sqrt();
    let t1 = (2.0 * mass * gap / f).sqrt();
    let v1 = f * t1 / mass;
    let amp = ((f / k).powi(2) + (v1 / w).powi(2)).sqrt();
    let period = 2.0 * t1 + (PI + 2.0 * (f / (k * amp)).asin()) / w;
    let opts = SimOptions {
        t_end: 6.0 * period,
        rate: 200_000.0,
        rtol: 1e-10,
        atol: 1e-14,
        init: Init::Zero,
        ..Default::default()
    };
    let r = run(&m, &opts);
    assert!(r.stats.contact_events >= 10, "{:?}", r.stats);
    // Upward crossings of the level x = -D/2 (in free flight), interpolated.
    let x = &r.columns[0];
    let level = -gap / 2.0;
    let mut crossings = Vec::new();
    for i in 1..x.len() {
        if x[i - 1] < level && x[i] >= level {
            let s = (level - x[i - 1]) / (x[i] - x[i - 1]);
            crossings.push(r.t[i - 1] + s * (r.t[i] - r.t[i - 1]));
        }
    }
    assert!(crossings.len() >= 5, "{crossings:?}");
    let measured = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    assert!(
        (measured - period).abs() < 1e-4 * period,
        "period {measured} vs closed form {period}"
    );
}

fn signal_output(name: &str, signal: Signal) -> Output {
    Output {
        name: name.into(),
        unit: "-".into(),
        expr: Expr::Signal(signal),
        primary: false,
        span: Span::default(),
    }
}

/// Two gears on bearings with a constant mesh stiffness, every damper off, driven by
/// constant torques from rest.
fn undamped_pair() -> (InstanceModel, f64, f64) {
    let (z1, z2, module, alpha) = (19u32, 31u32, 3.175e-3, 20f64.to_radians());
    let (rp1, rp2) = (module * z1 as f64 / 2.0, module * z2 as f64 / 2.0);
    let all = Dofs {
        x: true,
        y: true,
        rot: true,
    };
    let (km, kb, t1, t2) = (1.5e9, 1e8, 60.0, 40.0);
    let table = Table::new(1.0, vec![0.0, 1.0], vec![km, km]).unwrap();
    let mut b1 = body("pinion", 0, 0.7, 2.8e-4, all, [0.0, 0.0]);
    b1.speed = 10.0;
    let b2 = body("wheel", 0, 1.8, 1.9e-3, all, [rp1 + rp2, 0.0]);
    let m = InstanceModel {
        name: "undamped".into(),
        frames: vec![frame("ground", 0.0)],
        bodies: vec![b1, b2],
        bearings: vec![
            bearing("b1", 0, Anchor::Ground, kb, 0.0, 0.0),
            bearing("b2", 1, Anchor::Ground, kb, 0.0, 0.0),
        ],
        meshes: vec![Mesh {
            name: "pair".into(),
            gear_a: 0,
            gear_b: 1,
            kind: MeshKind::External,
            teeth: [z1, z2],
            module,
            pressure_angle: alpha,
            base_radius: [rp1 * alpha.cos(), rp2 * alpha.cos()],
            drive_side: 1.0,
            stiffness: table,
            damping: 0.0,
            phase: None,
            phase_shift: 0.0,
            span: Span::default(),
        }],
        loads: vec![
            Load {
                name: "t1".into(),
                body: 0,
                kind: LoadKind::Torque,
                value: Expr::Const(t1),
                span: Span::default(),
            },
            Load {
                name: "t2".into(),
                body: 1,
                kind: LoadKind::Torque,
                value: Expr::Const(t2),
                span: Span::default(),
            },
        ],
        outputs: {
            let mut o = Vec::new();
            for b in 0..2 {
                for (c, nm) in [(Coord::X, "x"), (Coord::Y, "y"), (Coord::Rot, "rot")] {
                    for derivative in [Derivative::Value, Derivative::Velocity] {
                        o.push(signal_output(
                            &format!("{b}{nm}{}", derivative.prefix()),
                            Signal::Coord {
                                body: b,
                                coord: c,
                                axes: Axes::Body,
                                derivative,
                            },
                        ));
                    }
                }
            }
            o.push(signal_output("delta", Signal::MeshDeflection { mesh: 0 }));
            o
        },
        ..Default::default()
    };
    (m, kb, km)
}

#[test]
fn energy_is_conserved_with_damping_off() {
    // Kinetic + elastic energy - work of the torques stays zero from rest.
    let (m, kb, km) = undamped_pair();
    let opts = SimOptions {
        t_end: 0.02,
        rate: 20_000.0,
        rtol: 1e-10,
        atol: 1e-16,
        init: Init::Zero,
        ..Default::default()
    };
    let r = run(&m, &opts);
    let col = |name: &str| &r.columns[r.outputs.iter().position(|(n, _)| n == name).unwrap()];
    let masses = [(0.7, 2.8e-4), (1.8, 1.9e-3)];
    let torques = [60.0, 40.0];
    let mut scale: f64 = 0.0;
    let mut worst: f64 = 0.0;
    for i in 0..r.t.len() {
        let mut kinetic = 0.0;
        let mut elastic = 0.0;
        let mut work = 0.0;
        for (b, (mass, inertia)) in masses.iter().enumerate() {
            let (vx, vy, w) = (
                col(&format!("{b}xv"))[i],
                col(&format!("{b}yv"))[i],
                col(&format!("{b}rotv"))[i],
            );
            kinetic += 0.5 * mass * (vx * vx + vy * vy) + 0.5 * inertia * w * w;
            let (x, y) = (col(&format!("{b}x"))[i], col(&format!("{b}y"))[i]);
            elastic += 0.5 * kb * (x * x + y * y);
            work += torques[b] * col(&format!("{b}rot"))[i];
        }
        elastic += 0.5 * km * col("delta")[i].powi(2);
        scale = scale.max(work.abs());
        worst = worst.max((kinetic + elastic - work).abs());
    }
    assert!(scale > 0.0);
    assert!(worst < 1e-6 * scale, "energy error {worst:e} of {scale:e}");
}

#[test]
fn stiffness_matrix_is_symmetric_for_models_without_clearance() {
    // Virtual work makes K = -dQ/dq symmetric; check on the undamped pair with its
    // rotating-frame-free layout, at a random state.
    let (m, _, _) = undamped_pair();
    let sys = assemble(&m).unwrap();
    let cm = CompiledModel::new(sys);
    let n = cm.n;
    let ns = cm.state_len();
    let mut ev = cm.evaluator();
    let y: Vec<f64> = (0..ns).map(|i| 1e-6 * ((i * 7 + 3) % 11) as f64).collect();
    let mut k = vec![0.0; n * n];
    cm.jacobian(&mut ev, 0.001, &y, &[], false, |r, c, v| {
        if r >= n && c < n {
            k[(r - n) * n + c] = -cm.inertia[r - n] * v;
        }
    });
    let kmax = k.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for i in 0..n {
        for j in 0..n {
            let d = (k[i * n + j] - k[j * n + i]).abs();
            assert!(
                d <= 1e-12 * kmax,
                "K[{i},{j}] = {} but K[{j},{i}] = {}",
                k[i * n + j],
                k[j * n + i]
            );
        }
    }
}

#[test]
fn massless_damped_body_is_solved_as_a_dae_and_relaxes_exponentially() {
    // A massless body on a spring-damper under a constant force: c x' + k x = F, so
    // x = F/k (1 - exp(-k t / c)). Zero inertia makes the velocity algebraic: IDA.
    let (k, c, f) = (2.0e4, 40.0, 10.0);
    let mut m = oscillator(f, 0.0);
    m.bodies[0].mass = 0.0;
    m.bearings[0].stiffness = [k, k];
    m.bearings[0].damping = [c, c];
    let sys = assemble(&m).unwrap();
    let cm = CompiledModel::new(sys);
    assert!(cm.is_dae());
    let tau = c / k;
    let opts = SimOptions {
        t_end: 5.0 * tau,
        rate: 200.0 / tau,
        rtol: 1e-9,
        atol: 1e-14,
        init: Init::Zero,
        ..Default::default()
    };
    let r = simulate(&cm, &[], &opts, |_| {});
    assert!(r.error.is_none(), "{:?}", r.error);
    let err = max_error_vs(&r, |t| f / k * (1.0 - (-t / tau).exp()));
    assert!(err < 1e-6 * f / k, "error {err:e}");
    // Without damping the velocity is undetermined: a clear error, not a wrong answer.
    m.bearings[0].damping = [0.0, 0.0];
    let cm = CompiledModel::new(assemble(&m).unwrap());
    let r = simulate(&cm, &[], &opts, |_| {});
    let e = format!("{}", r.error.expect("an undamped massless body is refused"));
    assert!(e.contains("massless") && e.contains("index-2"), "{e}");
}

#[test]
fn chattering_guard_releases_the_latch_and_the_run_still_settles_correctly() {
    // A damped mass dropped onto a clearance wall by a constant force bounces a few times
    // and comes to rest in contact at D + F / k. With the guard set to trip at the third
    // event within a second, its latch is released (the switch then follows the sign of
    // rho - D directly) and the run must still end at the same rest position.
    let (k, f, gap) = (8.0e4, 100.0, 1e-3);
    let mut m = oscillator(f, gap);
    m.bearings[0].damping = [60.0, 60.0];
    let base = SimOptions {
        t_end: 1.0,
        rate: 2000.0,
        rtol: 1e-8,
        atol: 1e-13,
        init: Init::Zero,
        ..Default::default()
    };
    let rest = gap + f / k;
    let latched = run(&m, &base);
    assert_eq!(latched.stats.chatter_releases, 0);
    assert!(latched.stats.contact_events >= 3, "{:?}", latched.stats);
    let guarded = run(
        &m,
        &SimOptions {
            chatter_events: 2,
            chatter_window: 1.0,
            ..base.clone()
        },
    );
    assert_eq!(guarded.stats.chatter_releases, 1, "{:?}", guarded.stats);
    for r in [&latched, &guarded] {
        let last = *r.columns[0].last().unwrap();
        assert!(
            (last - rest).abs() < 1e-4 * rest,
            "rests at {last}, expected {rest}"
        );
    }
}
