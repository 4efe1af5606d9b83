//! Model 1 of `shared/docs/models.md`, the free-free beam vehicle, written out as
//! equations of motion in modal coordinates directly from the specification (not from
//! a bond graph).
//!
//! With `eta_0` the heave of the reference point `E` (`s_E`), `eta_00` the pitch angle,
//! `eta_n` the flexible modal coordinates with shapes `Y_n` (`Y_n(0) = 2`,
//! `integral Y_n^2 = L`), and `F_i` the vertical force on the beam at point `i` (rear
//! mount `F`, front mount `G`, payload point `load`), Lagrange's equations of the
//! free-free beam are
//!
//! ```text
//! M eta_0''   = sum_i F_i
//! J eta_00''  = sum_i (s_i - s_E) F_i
//! m eta_n''   + c_n eta_n' + k_n eta_n = sum_i Y_n(s_i) F_i        (m = rhoA L)
//! v_i         = eta_0' + (s_i - s_E) eta_00' + sum_n Y_n(s_i) eta_n'
//! ```
//!
//! and the suspensions and payload add
//!
//! ```text
//! F_r = k_sr q_r + c_sr (v_road,r - v_F),   q_r'  = v_road,r - v_F   (compression)
//! F_f = k_sf q_f + c_sf (v_road,f - v_G),   q_f'  = v_road,f - v_G
//! F_L = k_L q_L + c_L (v_m - v_load),       q_L'  = v_m - v_load,   m_L v_m' = -F_L
//! ```
//!
//! with the road velocity `A omega sin(omega tau)` for `tau >= 0` (zero before), `tau = t`
//! at the front wheel and `tau = t - (s_G - s_F) / U` at the rear.
//!
//! Guarantees:
//! - Parameters have the spec's names and defaults ([`PARAMETERS`]); `s_E` defaults
//!   to `L / 2` evaluated after the overrides.
//! - States are momenta `p = mass x velocity` and spring displacements, named like the
//!   elements of `models/beam.bg` (`frame.mode_mass[1].p`, `rear_spring.q`, ...).
//! - The bond list mirrors `models/beam.bg`'s graph (same element names, same
//!   directions), and the instrumented efforts and flows satisfy every junction and TF
//!   law exactly (tested): power is conserved at every node.
//! - The Jacobian is exact (the same generic evaluator over [`Dual`]).
//! - No evaluation allocates.

use bgc_runtime::beam::{free_free_root, mode_shape};
use bgc_runtime::{
    BondInfo, Dual, ElementInfo, ElementKind, GroupInfo, Model, ModelInfo, ParameterInfo, Scalar,
    StateInfo, StateKind,
};

/// Parameter names, defaults and units. `s_E`'s default is `L / 2` (recomputed by
/// [`BeamVehicle::prepare`] from an overridden `L` unless `s_E` is overridden).
pub const PARAMETERS: &[(&str, f64, &str)] = &[
    ("L", 5.283, "m"),
    ("rhoA", 255.516, "kg/m"),
    ("EI", 5.519e5, "N*m^2"),
    ("zeta_flex", 0.0, "1"),
    ("s_E", 5.283 / 2.0, "m"),
    ("s_F", 1.0265, "m"),
    ("s_G", 4.7565, "m"),
    ("s_L", 2.0, "m"),
    ("k_sf", 2.0e5, "N/m"),
    ("c_sf", 6.0e3, "N*s/m"),
    ("k_sr", 3.0e5, "N/m"),
    ("c_sr", 8.0e3, "N*s/m"),
    ("m_L", 100.0, "kg"),
    ("k_L", 1.0e6, "N/m"),
    ("c_L", 2.3e3, "N*s/m"),
    ("U", 10.0, "m/s"),
    ("A", 0.05, "m"),
    ("omega", 6.0, "rad/s"),
];

/// Indices of the parameters in `k`.
#[allow(non_upper_case_globals)]
pub mod par {
    pub const L: usize = 0;
    pub const rhoA: usize = 1;
    pub const EI: usize = 2;
    pub const zeta_flex: usize = 3;
    pub const s_E: usize = 4;
    pub const s_F: usize = 5;
    pub const s_G: usize = 6;
    pub const s_L: usize = 7;
    pub const k_sf: usize = 8;
    pub const c_sf: usize = 9;
    pub const k_sr: usize = 10;
    pub const c_sr: usize = 11;
    pub const m_L: usize = 12;
    pub const k_L: usize = 13;
    pub const c_L: usize = 14;
    pub const U: usize = 15;
    pub const A: usize = 16;
    pub const omega: usize = 17;
    pub const COUNT: usize = 18;
}

/// The force points in bond order: rear mount, front mount, payload.
pub const POINTS: [&str; 3] = ["F", "G", "load"];

/// Largest number of flexible modes supported (the spec uses 3).
pub const MAX_MODES: usize = 8;
const MAX_STATES: usize = 6 + 2 * MAX_MODES;

/// Derived constants after the parameters in `k`.
mod derived {
    use super::par;
    /// Heave mass `rhoA L`.
    pub const M: usize = par::COUNT;
    /// Pitch inertia about `s_E`.
    pub const J: usize = par::COUNT + 1;
    /// Modal mass `rhoA L`.
    pub const MODAL_MASS: usize = par::COUNT + 2;
    /// Rear-wheel delay `(s_G - s_F) / U`.
    pub const DELAY: usize = par::COUNT + 3;
    /// Lever arms `s_i - s_E` of the three points.
    pub const ARMS: usize = par::COUNT + 4;
    /// Per flexible mode `n` (0-based), from `MODES + PER_MODE n`: stiffness, damping,
    /// then `Y_n` at the three points.
    pub const MODES: usize = par::COUNT + 7;
    pub const PER_MODE: usize = 5;
}

/// State layout.
pub mod idx {
    pub const P_HEAVE: usize = 0;
    pub const P_PITCH: usize = 1;
    /// Spring compressions: rear, front, payload.
    pub const Q_REAR: usize = 2;
    pub const Q_FRONT: usize = 3;
    pub const Q_LOAD: usize = 4;
    pub const P_PAYLOAD: usize = 5;
    /// Momentum of flexible mode `n` (0-based).
    pub const fn p_mode(n: usize) -> usize {
        6 + 2 * n
    }
    /// Modal displacement of flexible mode `n` (0-based).
    pub const fn q_mode(n: usize) -> usize {
        7 + 2 * n
    }
}

/// Model 1 with a given number of flexible modes.
pub struct BeamVehicle {
    modes: usize,
    info: ModelInfo,
}

impl Default for BeamVehicle {
    fn default() -> Self {
        BeamVehicle::new(3)
    }
}

/// Everything the bond list needs at one instant.
struct Quantities<T> {
    v_heave: T,
    w_pitch: T,
    v_mode: [T; MAX_MODES],
    /// Point velocities F, G, load.
    v_point: [T; 3],
    /// Point forces on the beam F, G, load.
    f_point: [T; 3],
    v_road_rear: T,
    v_road_front: T,
    v_payload: T,
    /// Spring and damper forces: rear, front, payload.
    spring: [T; 3],
    damper: [T; 3],
    /// Relative (compression) velocities: rear, front, payload.
    rel: [T; 3],
    /// Modal spring and damper forces.
    mode_spring: [T; MAX_MODES],
    mode_damper: [T; MAX_MODES],
}

fn road_velocity(a: f64, omega: f64, tau: f64) -> f64 {
    if tau >= 0.0 {
        a * omega * (omega * tau).sin()
    } else {
        0.0
    }
}

impl BeamVehicle {
    /// Model 1 with `modes` flexible modes (1..=[`MAX_MODES`]).
    pub fn new(modes: usize) -> Self {
        assert!(
            (1..=MAX_MODES).contains(&modes),
            "1..={MAX_MODES} flexible modes"
        );
        BeamVehicle {
            modes,
            info: build_info(modes),
        }
    }

    pub fn modes(&self) -> usize {
        self.modes
    }

    fn quantities<T: Scalar>(&self, t: f64, x: &[T], k: &[f64]) -> Quantities<T> {
        let n_modes = self.modes;
        let v_heave = x[idx::P_HEAVE] / k[derived::M];
        let w_pitch = x[idx::P_PITCH] / k[derived::J];
        let mut v_mode = [T::from(0.0); MAX_MODES];
        let mut mode_spring = [T::from(0.0); MAX_MODES];
        let mut mode_damper = [T::from(0.0); MAX_MODES];
        let mut v_point = [T::from(0.0); 3];
        for (i, v) in v_point.iter_mut().enumerate() {
            *v = v_heave + w_pitch * k[derived::ARMS + i];
        }
        for n in 0..n_modes {
            let base = derived::MODES + derived::PER_MODE * n;
            v_mode[n] = x[idx::p_mode(n)] / k[derived::MODAL_MASS];
            mode_spring[n] = x[idx::q_mode(n)] * k[base];
            mode_damper[n] = v_mode[n] * k[base + 1];
            for (i, v) in v_point.iter_mut().enumerate() {
                *v = *v + v_mode[n] * k[base + 2 + i];
            }
        }
        let v_road_front = T::from(road_velocity(k[par::A], k[par::omega], t));
        let v_road_rear = T::from(road_velocity(
            k[par::A],
            k[par::omega],
            t - k[derived::DELAY],
        ));
        let v_payload = x[idx::P_PAYLOAD] / k[par::m_L];
        let rel = [
            v_road_rear - v_point[0],
            v_road_front - v_point[1],
            v_payload - v_point[2],
        ];
        let spring = [
            x[idx::Q_REAR] * k[par::k_sr],
            x[idx::Q_FRONT] * k[par::k_sf],
            x[idx::Q_LOAD] * k[par::k_L],
        ];
        let damper = [
            rel[0] * k[par::c_sr],
            rel[1] * k[par::c_sf],
            rel[2] * k[par::c_L],
        ];
        let f_point = [
            spring[0] + damper[0],
            spring[1] + damper[1],
            spring[2] + damper[2],
        ];
        Quantities {
            v_heave,
            w_pitch,
            v_mode,
            v_point,
            f_point,
            v_road_rear,
            v_road_front,
            v_payload,
            spring,
            damper,
            rel,
            mode_spring,
            mode_damper,
        }
    }

    fn rates<T: Scalar>(&self, q: &Quantities<T>, k: &[f64], dx: &mut [T]) {
        let f = q.f_point;
        dx[idx::P_HEAVE] = f[0] + f[1] + f[2];
        dx[idx::P_PITCH] =
            f[0] * k[derived::ARMS] + f[1] * k[derived::ARMS + 1] + f[2] * k[derived::ARMS + 2];
        dx[idx::Q_REAR] = q.rel[0];
        dx[idx::Q_FRONT] = q.rel[1];
        dx[idx::Q_LOAD] = q.rel[2];
        dx[idx::P_PAYLOAD] = -f[2];
        for n in 0..self.modes {
            let base = derived::MODES + derived::PER_MODE * n;
            let generalised = f[0] * k[base + 2] + f[1] * k[base + 3] + f[2] * k[base + 4];
            dx[idx::p_mode(n)] = generalised - q.mode_spring[n] - q.mode_damper[n];
            dx[idx::q_mode(n)] = q.v_mode[n];
        }
    }
}

/// Element names in index order, with kinds; bonds refer to these names.
fn element_list(modes: usize) -> Vec<(String, ElementKind)> {
    use ElementKind::*;
    let mut e: Vec<(String, ElementKind)> = vec![
        ("frame.heave".into(), One),
        ("frame.pitch".into(), One),
        ("frame.heave_mass".into(), I),
        ("frame.pitch_inertia".into(), I),
    ];
    for n in 1..=modes {
        e.push((format!("frame.mode[{n}]"), One));
        e.push((format!("frame.mode_mass[{n}]"), I));
        e.push((format!("frame.mode_spring[{n}]"), C));
        e.push((format!("frame.mode_damper[{n}]"), R));
    }
    for p in POINTS {
        e.push((format!("frame.{p}"), Zero));
        e.push((format!("frame.{p}_heave"), TF));
        e.push((format!("frame.{p}_pitch"), TF));
        for n in 1..=modes {
            e.push((format!("frame.{p}_mode[{n}]"), TF));
        }
    }
    for side in ["rear", "front"] {
        e.push((format!("road_{side}"), MSf));
        e.push((format!("{side}_rel"), Zero));
        e.push((format!("{side}_s"), One));
        e.push((format!("{side}_spring"), C));
        e.push((format!("{side}_damper"), R));
    }
    for (name, kind) in [
        ("payload", One),
        ("payload_mass", I),
        ("load_rel", Zero),
        ("load_s", One),
        ("load_spring", C),
        ("load_damper", R),
    ] {
        e.push((name.into(), kind));
    }
    e
}

/// Bonds as (from, to) element names, in the order [`BeamVehicle::instrumented`]
/// fills them.
fn bond_list(modes: usize) -> Vec<(String, String)> {
    let mut b = vec![
        ("frame.heave".to_string(), "frame.heave_mass".to_string()),
        ("frame.pitch".into(), "frame.pitch_inertia".into()),
    ];
    for n in 1..=modes {
        for part in ["mode_mass", "mode_spring", "mode_damper"] {
            b.push((format!("frame.mode[{n}]"), format!("frame.{part}[{n}]")));
        }
    }
    for p in POINTS {
        b.push((format!("frame.{p}"), format!("frame.{p}_heave")));
        b.push((format!("frame.{p}_heave"), "frame.heave".into()));
        b.push((format!("frame.{p}"), format!("frame.{p}_pitch")));
        b.push((format!("frame.{p}_pitch"), "frame.pitch".into()));
        for n in 1..=modes {
            b.push((format!("frame.{p}"), format!("frame.{p}_mode[{n}]")));
            b.push((format!("frame.{p}_mode[{n}]"), format!("frame.mode[{n}]")));
        }
    }
    for (side, point) in [("rear", "F"), ("front", "G")] {
        b.push((format!("road_{side}"), format!("{side}_rel")));
        b.push((format!("{side}_rel"), format!("frame.{point}")));
        b.push((format!("{side}_rel"), format!("{side}_s")));
        b.push((format!("{side}_s"), format!("{side}_spring")));
        b.push((format!("{side}_s"), format!("{side}_damper")));
    }
    for (from, to) in [
        ("payload", "payload_mass"),
        ("payload", "load_rel"),
        ("load_rel", "frame.load"),
        ("load_rel", "load_s"),
        ("load_s", "load_spring"),
        ("load_s", "load_damper"),
    ] {
        b.push((from.into(), to.into()));
    }
    b
}

fn build_info(modes: usize) -> ModelInfo {
    let elements_named = element_list(modes);
    let index = |name: &str| {
        elements_named
            .iter()
            .position(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("element {name} is in the list"))
    };
    let mut elements: Vec<ElementInfo> = elements_named
        .iter()
        .map(|(name, kind)| ElementInfo {
            name: name.clone(),
            kind: *kind,
            bonds: Vec::new(),
            modulated_by: Vec::new(),
        })
        .collect();
    let mut bonds = Vec::new();
    for (b, (from, to)) in bond_list(modes).into_iter().enumerate() {
        let (f, t) = (index(&from), index(&to));
        // Port order: the bond into a 2-port is port 1, so pushing in bond order (every
        // TF's incoming bond is listed before its outgoing one) gives port 1 first.
        elements[f].bonds.push(b);
        elements[t].bonds.push(b);
        bonds.push(BondInfo {
            name: format!("{from}->{to}"),
            from: f,
            to: t,
        });
    }
    let mut states = vec![
        StateInfo {
            name: String::new(),
            kind: StateKind::Momentum,
            element: None,
        };
        6 + 2 * modes
    ];
    let mut set = |i: usize, element: &str, kind: StateKind| {
        let suffix = if kind == StateKind::Momentum {
            "p"
        } else {
            "q"
        };
        states[i] = StateInfo {
            name: format!("{element}.{suffix}"),
            kind,
            element: Some(index(element)),
        };
    };
    set(idx::P_HEAVE, "frame.heave_mass", StateKind::Momentum);
    set(idx::P_PITCH, "frame.pitch_inertia", StateKind::Momentum);
    set(idx::Q_REAR, "rear_spring", StateKind::Displacement);
    set(idx::Q_FRONT, "front_spring", StateKind::Displacement);
    set(idx::Q_LOAD, "load_spring", StateKind::Displacement);
    set(idx::P_PAYLOAD, "payload_mass", StateKind::Momentum);
    for n in 0..modes {
        set(
            idx::p_mode(n),
            &format!("frame.mode_mass[{}]", n + 1),
            StateKind::Momentum,
        );
        set(
            idx::q_mode(n),
            &format!("frame.mode_spring[{}]", n + 1),
            StateKind::Displacement,
        );
    }
    let mut flexible = Vec::new();
    for n in 1..=modes {
        for part in ["mode", "mode_mass", "mode_spring", "mode_damper"] {
            flexible.push(index(&format!("frame.{part}[{n}]")));
        }
        for p in POINTS {
            flexible.push(index(&format!("frame.{p}_mode[{n}]")));
        }
    }
    flexible.sort_unstable();
    ModelInfo {
        name: "beam_vehicle".into(),
        // Model 1 starts at rest with every state zero (no gravity).
        initial_condition: bgc_runtime::InitialCondition::Given,
        units: Default::default(),
        states,
        parameters: PARAMETERS
            .iter()
            .map(|&(name, default, unit)| ParameterInfo {
                name: name.into(),
                default,
                unit: Some(unit.into()),
            })
            .collect(),
        elements,
        bonds,
        groups: vec![
            GroupInfo {
                name: "frame.flexible".into(),
                elements: flexible.clone(),
            },
            GroupInfo {
                name: "flexible".into(),
                elements: flexible,
            },
        ],
        outputs: Vec::new(),
    }
}

impl Model for BeamVehicle {
    fn info(&self) -> &ModelInfo {
        &self.info
    }

    fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
        let mut k: Vec<f64> = PARAMETERS
            .iter()
            .enumerate()
            .map(|(i, &(_, d, _))| overrides.get(i).copied().flatten().unwrap_or(d))
            .collect();
        if overrides.get(par::s_E).copied().flatten().is_none() {
            k[par::s_E] = k[par::L] / 2.0;
        }
        let (l, rho_a, ei, s_e) = (k[par::L], k[par::rhoA], k[par::EI], k[par::s_E]);
        let m = rho_a * l;
        k.push(m);
        k.push(rho_a * ((l - s_e).powi(3) + s_e.powi(3)) / 3.0);
        k.push(m);
        k.push((k[par::s_G] - k[par::s_F]) / k[par::U]);
        let points = [k[par::s_F], k[par::s_G], k[par::s_L]];
        for s in points {
            k.push(s - s_e);
        }
        for n in 1..=self.modes {
            let beta = free_free_root(n);
            let w = beta * beta * (ei / (rho_a * l.powi(4))).sqrt();
            k.push(m * w * w);
            k.push(2.0 * k[par::zeta_flex] * m * w);
            for s in points {
                k.push(mode_shape(n, s, l));
            }
        }
        k
    }

    fn initial_state(&self, _k: &[f64], x0: &mut [f64]) {
        x0.fill(0.0);
    }

    fn derivatives(&self, t: f64, x: &[f64], k: &[f64], dx: &mut [f64]) {
        let q = self.quantities(t, x, k);
        self.rates(&q, k, dx);
    }

    fn instrumented(
        &self,
        t: f64,
        x: &[f64],
        k: &[f64],
        dx: &mut [f64],
        effort: &mut [f64],
        flow: &mut [f64],
    ) {
        let q = self.quantities(t, x, k);
        self.rates(&q, k, dx);
        let mut b = 0;
        let mut put = |e: f64, f: f64| {
            effort[b] = e;
            flow[b] = f;
            b += 1;
        };
        put(dx[idx::P_HEAVE], q.v_heave);
        put(dx[idx::P_PITCH], q.w_pitch);
        for n in 0..self.modes {
            put(dx[idx::p_mode(n)], q.v_mode[n]);
            put(q.mode_spring[n], q.v_mode[n]);
            put(q.mode_damper[n], q.v_mode[n]);
        }
        for i in 0..3 {
            let fp = q.f_point[i];
            let arm = k[derived::ARMS + i];
            put(fp, q.v_heave);
            put(fp, q.v_heave);
            put(fp, arm * q.w_pitch);
            put(arm * fp, q.w_pitch);
            for n in 0..self.modes {
                let y = k[derived::MODES + derived::PER_MODE * n + 2 + i];
                put(fp, y * q.v_mode[n]);
                put(y * fp, q.v_mode[n]);
            }
        }
        for (s, (road, point)) in [(0, (q.v_road_rear, 0)), (1, (q.v_road_front, 1))] {
            let force = q.f_point[s];
            put(force, road);
            put(force, q.v_point[point]);
            put(force, q.rel[s]);
            put(q.spring[s], q.rel[s]);
            put(q.damper[s], q.rel[s]);
        }
        let force = q.f_point[2];
        put(-force, q.v_payload);
        put(force, q.v_payload);
        put(force, q.v_point[2]);
        put(force, q.rel[2]);
        put(q.spring[2], q.rel[2]);
        put(q.damper[2], q.rel[2]);
    }

    fn outputs(&self, _t: f64, _x: &[f64], _k: &[f64], _y: &mut [f64]) {}

    fn jacobian(&self, t: f64, x: &[f64], k: &[f64], jac: &mut [f64]) {
        let n = x.len();
        let mut xd = [Dual::from(0.0); MAX_STATES];
        let mut dx = [Dual::from(0.0); MAX_STATES];
        for (d, &v) in xd.iter_mut().zip(x) {
            *d = Dual::from(v);
        }
        for j in 0..n {
            xd[j].d = 1.0;
            let q = self.quantities(t, &xd[..n], k);
            self.rates(&q, k, &mut dx[..n]);
            for i in 0..n {
                jac[i * n + j] = dx[i].d;
            }
            xd[j].d = 0.0;
        }
    }

    fn stored_energy(&self, x: &[f64], k: &[f64], energy: &mut [f64]) {
        let half_sq_over = |p: f64, m: f64| 0.5 * p * p / m;
        energy[idx::P_HEAVE] = half_sq_over(x[idx::P_HEAVE], k[derived::M]);
        energy[idx::P_PITCH] = half_sq_over(x[idx::P_PITCH], k[derived::J]);
        energy[idx::Q_REAR] = 0.5 * k[par::k_sr] * x[idx::Q_REAR].powi(2);
        energy[idx::Q_FRONT] = 0.5 * k[par::k_sf] * x[idx::Q_FRONT].powi(2);
        energy[idx::Q_LOAD] = 0.5 * k[par::k_L] * x[idx::Q_LOAD].powi(2);
        energy[idx::P_PAYLOAD] = half_sq_over(x[idx::P_PAYLOAD], k[par::m_L]);
        for n in 0..self.modes {
            let base = derived::MODES + derived::PER_MODE * n;
            energy[idx::p_mode(n)] = half_sq_over(x[idx::p_mode(n)], k[derived::MODAL_MASS]);
            energy[idx::q_mode(n)] = 0.5 * k[base] * x[idx::q_mode(n)].powi(2);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible pseudo-random state (no dependency needed).
    fn state(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02
            })
            .collect()
    }

    fn instrumented(
        model: &BeamVehicle,
        t: f64,
        x: &[f64],
        k: &[f64],
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let info = model.info();
        let mut dx = vec![0.0; info.states.len()];
        let mut e = vec![0.0; info.bonds.len()];
        let mut f = vec![0.0; info.bonds.len()];
        model.instrumented(t, x, k, &mut dx, &mut e, &mut f);
        (dx, e, f)
    }

    #[test]
    fn every_junction_and_transformer_law_holds() {
        let model = BeamVehicle::default();
        let info = model.info();
        let k = model.prepare(&[Some(2.1), None, None, Some(0.02)]);
        for seed in 1..5 {
            let x = state(info.states.len(), seed);
            let (_, e, f) = instrumented(&model, 0.9, &x, &k);
            for (i, el) in info.elements.iter().enumerate() {
                let sign = |b: usize| if info.bonds[b].to == i { 1.0 } else { -1.0 };
                let scale = el
                    .bonds
                    .iter()
                    .map(|&b| e[b].abs() + f[b].abs())
                    .fold(1.0, f64::max);
                match el.kind {
                    ElementKind::Zero => {
                        let e0 = e[el.bonds[0]];
                        for &b in &el.bonds {
                            assert!((e[b] - e0).abs() < 1e-12 * scale, "{}: efforts", el.name);
                        }
                        let sum: f64 = el.bonds.iter().map(|&b| sign(b) * f[b]).sum();
                        assert!(sum.abs() < 1e-12 * scale, "{}: flows sum {sum}", el.name);
                    }
                    ElementKind::One => {
                        let f0 = f[el.bonds[0]];
                        for &b in &el.bonds {
                            assert!((f[b] - f0).abs() < 1e-12 * scale, "{}: flows", el.name);
                        }
                        let sum: f64 = el.bonds.iter().map(|&b| sign(b) * e[b]).sum();
                        assert!(sum.abs() < 1e-9 * scale, "{}: efforts sum {sum}", el.name);
                    }
                    ElementKind::TF => {
                        let (b1, b2) = (el.bonds[0], el.bonds[1]);
                        assert_eq!(info.bonds[b1].to, i, "{}: port 1 points in", el.name);
                        assert!(
                            (e[b1] * f[b1] - e[b2] * f[b2]).abs() < 1e-12 * scale * scale,
                            "{}: power through",
                            el.name
                        );
                    }
                    _ => assert_eq!(el.bonds.len(), 1, "{}", el.name),
                }
            }
        }
    }

    #[test]
    fn source_power_is_stored_or_dissipated() {
        // sum(source power) = d(stored energy)/dt + sum(dissipated power), with dE/dt
        // from the state derivatives and the closed-form energies.
        let model = BeamVehicle::default();
        let info = model.info();
        let k = model.prepare(&[None, None, None, Some(0.03)]);
        let x = state(info.states.len(), 7);
        let (dx, e, f) = instrumented(&model, 1.3, &x, &k);
        let mut source = 0.0;
        let mut dissipated = 0.0;
        for (b, bond) in info.bonds.iter().enumerate() {
            if info.elements[bond.from].kind == ElementKind::MSf {
                source += e[b] * f[b];
            }
            if info.elements[bond.to].kind == ElementKind::R {
                dissipated += e[b] * f[b];
            }
        }
        let h = 1e-7;
        let energy = |x: &[f64]| {
            let mut en = vec![0.0; x.len()];
            model.stored_energy(x, &k, &mut en);
            en.iter().sum::<f64>()
        };
        let xp: Vec<f64> = x.iter().zip(&dx).map(|(a, d)| a + h * d).collect();
        let xm: Vec<f64> = x.iter().zip(&dx).map(|(a, d)| a - h * d).collect();
        let de_dt = (energy(&xp) - energy(&xm)) / (2.0 * h);
        assert!(source.abs() > 1.0, "the test state drives the model");
        assert!(
            (source - de_dt - dissipated).abs() < 1e-6 * source.abs().max(de_dt.abs()),
            "source {source}, dE/dt {de_dt}, dissipated {dissipated}"
        );
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let model = BeamVehicle::default();
        let n = model.info().states.len();
        let k = model.prepare(&[None, None, None, Some(0.05)]);
        let x = state(n, 3);
        let mut jac = vec![0.0; n * n];
        model.jacobian(0.5, &x, &k, &mut jac);
        // The model is linear in the state, so central differences are exact up to
        // rounding (~ eps |dx| / h) for any step.
        for j in 0..n {
            let h = 1e-3;
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[j] += h;
            xm[j] -= h;
            let (mut dp, mut dm) = (vec![0.0; n], vec![0.0; n]);
            model.derivatives(0.5, &xp, &k, &mut dp);
            model.derivatives(0.5, &xm, &k, &mut dm);
            for i in 0..n {
                let fd = (dp[i] - dm[i]) / (2.0 * h);
                let exact = jac[i * n + j];
                assert!(
                    (fd - exact).abs() < 1e-6 * exact.abs().max(1.0),
                    "J[{i},{j}] {exact} vs {fd}"
                );
            }
        }
    }

    #[test]
    fn parameters_and_derived_constants() {
        let model = BeamVehicle::default();
        let k = model.prepare(&[]);
        assert!((k[derived::M] - 1349.9).abs() < 0.05);
        assert!((k[derived::J] - 3139.6).abs() < 0.05);
        // Rear wheel reaches the sinusoid at 0.373 s.
        assert!((k[derived::DELAY] - 0.373).abs() < 1e-12);
        // Overriding L moves s_E (= L/2) unless it is overridden too.
        let k2 = model.prepare(&[Some(6.0)]);
        assert_eq!(k2[par::s_E], 3.0);
        let k3 = model.prepare(&[Some(6.0), None, None, None, Some(1.0)]);
        assert_eq!(k3[par::s_E], 1.0);
        // Modal stiffness gives the spec's 5.93 Hz.
        let w1 = (k[derived::MODES] / k[derived::MODAL_MASS]).sqrt();
        assert!((w1 / (2.0 * std::f64::consts::PI) - 5.93).abs() < 0.005);
        assert_eq!(model.info().states.len(), 12);
        assert_eq!(model.info().parameter_index("omega"), Some(par::omega));
    }

    #[test]
    fn road_starts_at_a_trough_and_the_rear_wheel_is_delayed() {
        let model = BeamVehicle::default();
        let k = model.prepare(&[]);
        let x = vec![0.0; model.info().states.len()];
        let q = model.quantities(0.2, &x, &k);
        assert!((q.v_road_front - 0.05 * 6.0 * (1.2f64).sin()).abs() < 1e-15);
        assert_eq!(q.v_road_rear, 0.0);
        let q = model.quantities(0.5, &x, &k);
        assert!((q.v_road_rear - 0.3 * (6.0 * (0.5 - 0.373f64)).sin()).abs() < 1e-12);
    }
}
