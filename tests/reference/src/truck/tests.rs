//! Checks of the hand-written truck against the spec: closed forms at rest, exact
//! power conservation of the equations, the Jacobian, and the physics of a run.

use super::integrate::{simulate, Options, Run};
use super::*;

fn defaults(truck: &Truck) -> Vec<f64> {
    truck.prepare(&vec![None; truck.info().parameters.len()])
}

fn with(truck: &Truck, sets: &[(&str, f64)]) -> Vec<f64> {
    let info = truck.info();
    let mut o = vec![None; info.parameters.len()];
    for (name, v) in sets {
        o[info.parameter_index(name).expect("parameter")] = Some(*v);
    }
    truck.prepare(&o)
}

/// A small deterministic generator for states away from any special point.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A moving state near equilibrium: speeds, deflections, on the sinusoid.
fn random_state(truck: &Truck, k: &[f64], rng: &mut Lcg) -> Vec<f64> {
    let mut x = truck.static_equilibrium(k).unwrap();
    let m = |i| k[i];
    x[idx::P_X] = derived_mx(k) * (10.0 + 5.0 * rng.next());
    x[idx::P_HEAVE] = m(par::M_F) * 0.3 * rng.next();
    x[idx::P_PITCH] = (k[par::J_F] + k[par::J_E]) * 0.1 * rng.next();
    x[idx::P_CAB] = m(par::M_E) * 0.3 * rng.next();
    x[idx::P_LOAD] = m(par::m_L) * 0.3 * rng.next();
    x[idx::P_AXLE_F] = m(par::m_uf) * 0.5 * rng.next();
    x[idx::P_AXLE_R] = m(par::m_ur) * 0.5 * rng.next();
    x[idx::P_WHEEL_F] = m(par::J_wf) * (25.0 + 3.0 * rng.next());
    x[idx::P_WHEEL_R] = m(par::J_wr) * (25.0 + 3.0 * rng.next());
    for i in [idx::E_MOUNT, idx::E_LOAD, idx::E_SUSP_F, idx::E_SUSP_R] {
        x[i] *= 1.0 + 0.3 * rng.next();
    }
    x[idx::D_TYRE_F] *= 1.0 + 0.5 * rng.next();
    x[idx::D_TYRE_R] *= 1.0 + 0.5 * rng.next();
    x[idx::THETA] = 0.05 * rng.next();
    x[idx::X_F] = 20.0 + 10.0 * rng.next();
    x[idx::X_R] = x[idx::X_F] - 3.73;
    for n in 0..truck.n_flex() {
        x[idx::p_mode(n)] = k[par::M_F] * 0.05 * rng.next();
        x[idx::q_mode(n)] = 0.002 * rng.next();
    }
    x
}

fn derived_mx(k: &[f64]) -> f64 {
    k[derived::M_X]
}

#[test]
fn drive_table_is_the_csv_of_the_spec() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/data/drive_torque.csv"
    );
    let text = std::fs::read_to_string(path).expect("models/data/drive_torque.csv");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t_s,torque_Nm"));
    let rows: Vec<(f64, f64)> = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let (a, b) = l.split_once(',').unwrap();
            (a.parse().unwrap(), b.parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), DRIVE_T.len());
    for (i, (t, q)) in rows.iter().enumerate() {
        assert_eq!(*t, DRIVE_T[i]);
        assert_eq!(*q, DRIVE_TORQUE[i]);
    }
}

#[test]
fn parameters_resolve_like_the_spec() {
    let truck = Truck::flexible();
    let k = defaults(&truck);
    assert_eq!(truck.info().parameters.len(), par::COUNT);
    for (i, (name, _, _)) in PARAMETERS.iter().enumerate() {
        assert_eq!(truck.info().parameter_index(name), Some(i));
    }
    assert!((k[par::rhoA] - 961.57).abs() < 0.01);
    // rhoA follows an overridden M_F unless itself overridden.
    let k2 = with(&truck, &[("M_F", 6000.0)]);
    assert!((k2[par::rhoA] - 6000.0 / 5.283).abs() < 1e-9);
    let k3 = with(&truck, &[("M_F", 6000.0), ("rhoA", 1000.0)]);
    assert_eq!(k3[par::rhoA], 1000.0);
    // First bending mode of the frame: 10.27 Hz (spec).
    let base = derived::MODES;
    let f1 = (k[base + 1] / k[base]).sqrt() / (2.0 * PI);
    assert!((f1 - 10.27).abs() < 0.01, "first mode {f1} Hz");
    // Mode shapes: free ends have Y = 2 (so rear point F near the end is close to it).
    assert!(k[base + 3] > 0.0 && k[base + 3] < 2.0);
}

/// At rest: every momentum rate vanishes, the tyres carry the whole weight, and the
/// suspension forces are the statics of the frame (two equations, two unknowns).
#[test]
fn static_equilibrium_carries_the_weight() {
    for truck in [Truck::flexible(), Truck::rigid(), Truck::with_modes(4)] {
        for m_l in [10.0, 1000.0, 1500.0] {
            let k = with(&truck, &[("m_L", m_l)]);
            let x = truck.static_equilibrium(&k).unwrap();
            let mut x0 = vec![0.0; x.len()];
            truck.initial_state(&k, &mut x0);
            assert_eq!(x, x0);
            let mut dx = vec![0.0; x.len()];
            truck.derivatives(0.0, &x, &k, &mut dx);
            let weight = k[derived::M_X] * k[par::g];
            for (i, d) in dx.iter().enumerate() {
                assert!(
                    d.abs() < 1e-9 * weight,
                    "{}: {d}",
                    truck.info().states[i].name
                );
            }
            let mut y = vec![0.0; truck.info().outputs.len()];
            truck.outputs(0.0, &x, &k, &mut y);
            let fz = y[3] + y[4];
            assert!((fz - weight).abs() < 1e-9 * weight, "{fz} vs {weight}");
            // Closed form: T_sf + T_sr = -(M_F + M_E + m_L) g and the moment about E.
            let g = k[par::g];
            let sprung = (k[par::M_F] + k[par::M_E] + m_l) * g;
            let moment = k[par::x_G] * k[par::M_E] * g + k[par::x_Ld] * m_l * g;
            // -x_F T_sr - x_G T_sf = moment, T_sr = -sprung - T_sf.
            let t_sf = (k[par::x_F] * sprung - moment) / (k[par::x_G] - k[par::x_F]);
            let t_sr = -sprung - t_sf;
            let e_sf = x[idx::E_SUSP_F] * k[par::k_sf];
            let e_sr = x[idx::E_SUSP_R] * k[par::k_sr];
            assert!((e_sf - t_sf).abs() < 1e-8 * weight, "{e_sf} vs {t_sf}");
            assert!((e_sr - t_sr).abs() < 1e-8 * weight, "{e_sr} vs {t_sr}");
            assert!((y[3] - (k[par::m_uf] * g - t_sf)).abs() < 1e-8 * weight);
            // The mounts hold their bodies: compressed by m g / k.
            let e_m = -k[par::M_E] * g / k[par::k_m];
            assert!((x[idx::E_MOUNT] - e_m).abs() < 1e-12);
            assert!(y[2].abs() < 1e-9, "payload acceleration at rest {}", y[2]);
        }
    }
}

/// The equations conserve power: at any state, the sources' power equals the rate of
/// change of stored energy plus the dissipation, and every dissipator dissipates.
#[test]
fn equations_are_power_conserving() {
    let mut rng = Lcg(7);
    for truck in [Truck::flexible(), Truck::rigid()] {
        let info = truck.info().clone();
        let k = with(&truck, &[("zeta_flex", 0.02), ("c1", 50.0), ("c4", 1e-3)]);
        for case in 0..200 {
            let mut x = random_state(&truck, &k, &mut rng);
            if case % 5 == 0 {
                // One tyre in the air; another with its damper pulling (clipped).
                x[idx::D_TYRE_F] = -0.01;
                x[idx::P_AXLE_R] = -k[par::m_ur] * 3.0;
            }
            let n = x.len();
            let mut dx = vec![0.0; n];
            let mut e = vec![0.0; info.bonds.len()];
            let mut f = vec![0.0; info.bonds.len()];
            truck.instrumented(1.7, &x, &k, &mut dx, &mut e, &mut f);
            let mut dx2 = vec![0.0; n];
            truck.derivatives(1.7, &x, &k, &mut dx2);
            assert_eq!(dx, dx2);
            let (mut source, mut storage, mut dissipation, mut scale) = (0.0, 0.0, 0.0, 0.0);
            for (b, bond) in info.bonds.iter().enumerate() {
                let p = e[b] * f[b];
                scale += p.abs();
                let from = info.elements[bond.from].kind;
                let to = info.elements[bond.to].kind;
                if from.is_source() {
                    source += p;
                } else if to.is_storage() {
                    storage += p;
                } else {
                    assert_eq!(to, ElementKind::R);
                    assert!(p >= -1e-9 * scale.max(1.0), "{}: {p}", bond.name);
                    dissipation += p;
                }
            }
            let residual = source - storage - dissipation;
            assert!(
                residual.abs() < 1e-11 * scale,
                "case {case}: {residual} of {scale}"
            );
            // Storage power is the rate of the stored energy (by the chain rule).
            let mut en = vec![0.0; n];
            let h = 1e-7;
            let mut xp = x.clone();
            for (i, d) in dx.iter().enumerate() {
                xp[i] += h * d;
            }
            let mut enp = vec![0.0; n];
            truck.stored_energy(&x, &k, &mut en);
            truck.stored_energy(&xp, &k, &mut enp);
            let rate: f64 = (0..n)
                .filter(|&i| en[i].is_finite())
                .map(|i| (enp[i] - en[i]) / h)
                .sum();
            assert!((rate - storage).abs() < 1e-5 * scale, "{rate} vs {storage}");
        }
    }
}

#[test]
fn jacobian_matches_central_differences() {
    let mut rng = Lcg(11);
    let truck = Truck::flexible();
    let k = defaults(&truck);
    let x = random_state(&truck, &k, &mut rng);
    let n = x.len();
    let mut jac = vec![0.0; n * n];
    truck.jacobian(2.0, &x, &k, &mut jac);
    for j in 0..n {
        // Large enough that rounding (|f| eps / h) stays far below the tolerance.
        let h = 1e-5 * x[j].abs().max(1e-2);
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[j] += h;
        xm[j] -= h;
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        truck.derivatives(2.0, &xp, &k, &mut fp);
        truck.derivatives(2.0, &xm, &k, &mut fm);
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let exact = jac[i * n + j];
            // Central differences carry rounding of order |f| eps / h.
            let rounding = 1e3 * f64::EPSILON * fp[i].abs().max(fm[i].abs()) / h;
            assert!(
                (fd - exact).abs() <= 1e-6 * exact.abs() + rounding + 1e-9,
                "d{}/d{}: {exact} vs {fd}",
                truck.info().states[i].name,
                truck.info().states[j].name
            );
        }
    }
}

/// Tight tolerances for the physics runs.
fn tight() -> Options {
    Options {
        rtol: 1e-9,
        atol: 1e-11,
        h_max: 0.01,
        ..Options::default()
    }
}

fn run(truck: &Truck, k: &[f64], t_end: f64) -> Run {
    let x0 = truck.static_equilibrium(k).unwrap();
    simulate(truck, k, &x0, t_end, 0.01, tight()).unwrap()
}

fn at(run: &Run, t: f64) -> usize {
    run.t.iter().position(|&s| (s - t).abs() < 1e-9).unwrap()
}

/// Energy account of a run: sources' work - change of stored energy - dissipation,
/// relative to the drive's work.
fn power_balance(truck: &Truck, k: &[f64], run: &Run) -> (f64, f64, f64, f64, f64) {
    let info = truck.info();
    let last = run.t.len() - 1;
    let (mut work, mut drive, mut dissipated) = (0.0, 0.0, 0.0);
    for (b, bond) in info.bonds.iter().enumerate() {
        let w = run.bond_energy[last][b];
        if info.elements[bond.from].kind.is_source() {
            work += w;
            if bond.name == "drive" {
                drive = w;
            }
        } else if info.elements[bond.to].kind == ElementKind::R {
            dissipated += w;
        }
    }
    let n = run.x[0].len();
    let mut e0 = vec![0.0; n];
    let mut e1 = vec![0.0; n];
    truck.stored_energy(&run.x[0], k, &mut e0);
    truck.stored_energy(&run.x[last], k, &mut e1);
    let stored: f64 = (0..n)
        .filter(|&i| e0[i].is_finite())
        .map(|i| e1[i] - e0[i])
        .sum();
    (work - stored - dissipated, work, drive, stored, dissipated)
}

#[test]
fn flat_road_reaches_top_speed_squats_and_balances_power() {
    let truck = Truck::flexible();
    let k = with(&truck, &[("A", 0.0)]);
    let r = run(&truck, &k, 60.0);
    let v = |t: f64| r.y[at(&r, t)][0];
    let x0 = &r.x[0];
    let theta_max = r.y.iter().map(|y| y[1].abs()).fold(0.0, f64::max);
    let (residual, work, drive, stored, dissipated) = power_balance(&truck, &k, &r);
    println!(
        "flat road: v(10) = {:.3}, v(20) = {:.3}, v(38) = {:.3}, v(40) = {:.3}, v(60) = {:.3} m/s, \
         max |theta| = {theta_max:.5} rad, steps {:?}",
        v(10.0),
        v(20.0),
        v(38.0),
        v(40.0),
        v(60.0),
        r.stats
    );
    println!(
        "energy: work {work:.6e} (drive {drive:.6e}), stored {stored:.6e}, dissipated \
         {dissipated:.6e}, residual {residual:.3e}"
    );
    assert!((v(40.0) - 27.5).abs() < 0.5, "v(40) = {}", v(40.0));
    assert!((v(60.0) - v(40.0)).abs() < 0.3, "v(60) = {}", v(60.0));
    // Holds: after the last shift the speed relaxes towards the balance of drive,
    // rolling resistance and drag, with the deceleration that this force deficit
    // gives the truck and its wheels (time constant about a minute).
    let drag = |v: f64| 0.5 * k[par::rho_air] * k[par::A_f] * k[par::C_d] * v * v;
    let rolling = k[par::c2] * k[derived::M_X] * k[par::g];
    let traction = 1450.0 / k[par::r];
    let v_bal = ((traction - rolling) / (0.5 * k[par::rho_air] * k[par::A_f] * k[par::C_d])).sqrt();
    let mass = k[derived::M_X] + (k[par::J_wf] + k[par::J_wr]) / (k[par::r] * k[par::r]);
    let accel = (v(60.0) - v(59.0)) / 1.0;
    let expected = (traction - rolling - drag(v(59.5))) / mass;
    println!("balance speed {v_bal:.3} m/s, dv/dt near 60 s {accel:.5} (forces say {expected:.5})");
    assert!(v(60.0) > v_bal && v(60.0) - v_bal < 0.3);
    assert!(
        (accel - expected).abs() < 0.02 * expected.abs(),
        "{accel} vs {expected}"
    );
    // Squat: under the first gear's traction the rear suspension is more compressed
    // than at rest and the front less, the nose up.
    let i = at(&r, 2.0);
    assert!(r.x[i][idx::E_SUSP_R] < x0[idx::E_SUSP_R] - 1e-3);
    assert!(r.x[i][idx::E_SUSP_F] > x0[idx::E_SUSP_F] + 1e-3);
    assert!(r.x[i][idx::THETA] > 1e-3);
    assert!(theta_max < 0.01);
    assert!(
        residual.abs() < 1e-6 * drive,
        "power balance residual {residual}"
    );
}

#[test]
fn default_road_run_ends_slower_and_balances_power() {
    for truck in [Truck::flexible(), Truck::rigid()] {
        let k = defaults(&truck);
        let r = run(&truck, &k, 60.0);
        let v = |t: f64| r.y[at(&r, t)][0];
        let theta_max = r.y.iter().map(|y| y[1].abs()).fold(0.0, f64::max);
        let acc_max = r.y.iter().map(|y| y[2]).fold(0.0, f64::max);
        let fz_min =
            r.y.iter()
                .map(|y| y[3].min(y[4]))
                .fold(f64::INFINITY, f64::min);
        let q_max =
            r.y.iter()
                .map(|y| y[7..].iter().fold(0.0f64, |a, b| a.max(b.abs())))
                .fold(0.0, f64::max);
        let (residual, work, drive, stored, dissipated) = power_balance(&truck, &k, &r);
        println!(
            "{}: v(40) = {:.3}, v(60) = {:.3} m/s, max |theta| = {theta_max:.5} rad, \
             max payload acc {acc_max:.3} m/s^2, min Fz {fz_min:.1} N, max |q| {q_max:.3e}, \
             steps {:?}",
            truck.info().name,
            v(40.0),
            v(60.0),
            r.stats
        );
        println!(
            "energy: work {work:.6e} (drive {drive:.6e}), stored {stored:.6e}, dissipated \
             {dissipated:.6e}, residual {residual:.3e}"
        );
        assert!(v(60.0) < 27.0 && v(60.0) > 15.0, "v(60) = {}", v(60.0));
        let i_theta = r.y.iter().position(|y| y[1].abs() == theta_max).unwrap();
        let lift_f = r.y.iter().filter(|y| y[3] == 0.0).count();
        let lift_r = r.y.iter().filter(|y| y[4] == 0.0).count();
        println!(
            "theta max at t = {}, samples airborne front {lift_f} rear {lift_r}",
            r.t[i_theta]
        );
        // The road excites the pitch-bounce resonance near 13 m/s (1.3 Hz at
        // lambda = 10 m) and the stiff rear tyres leave the road: a few degrees.
        assert!(theta_max < 0.1);
        assert!(
            residual.abs() < 1e-6 * drive,
            "power balance residual {residual}"
        );
    }
}

/// A very stiff frame behaves like the rigid truck: the flexible modes' static
/// deflection and their coupling vanish as `1/EI`.
#[test]
fn stiff_frame_tends_to_the_rigid_truck() {
    let flexible = Truck::flexible();
    let rigid = Truck::rigid();
    let kf = with(&flexible, &[("EI", 1e11)]);
    let kr = defaults(&rigid);
    let opts = Options {
        rtol: 1e-9,
        atol: 1e-11,
        h_max: 0.01,
        ..Options::default()
    };
    let xf = flexible.static_equilibrium(&kf).unwrap();
    let xr = rigid.static_equilibrium(&kr).unwrap();
    let rf = simulate(&flexible, &kf, &xf, 8.0, 0.01, opts).unwrap();
    let rr = simulate(&rigid, &kr, &xr, 8.0, 0.01, opts).unwrap();
    let mut worst: f64 = 0.0;
    for i in 0..idx::MODES {
        let range =
            rr.x.iter()
                .map(|x| x[i].abs())
                .fold(0.0, f64::max)
                .max(1e-9);
        for (a, b) in rf.x.iter().zip(&rr.x) {
            worst = worst.max((a[i] - b[i]).abs() / range);
        }
    }
    println!("stiff frame vs rigid over 8 s: largest state difference {worst:.2e} of its range");
    assert!(worst < 1e-4, "{worst}");
    // And the default frame is visibly different (the check can fail).
    let kd = defaults(&flexible);
    let rd = simulate(
        &flexible,
        &kd,
        &flexible.static_equilibrium(&kd).unwrap(),
        8.0,
        0.01,
        opts,
    )
    .unwrap();
    let i = idx::E_LOAD;
    let range = rr.x.iter().map(|x| x[i].abs()).fold(0.0, f64::max);
    let diff =
        rd.x.iter()
            .zip(&rr.x)
            .map(|(a, b)| (a[i] - b[i]).abs())
            .fold(0.0, f64::max);
    assert!(diff > 10.0 * worst * range, "{diff}");
}
