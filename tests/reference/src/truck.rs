//! Model 2 of `shared/docs/models.md`, the nonlinear pitch-plane truck, written out as
//! equations of motion directly from the specification (not from a bond graph).
//!
//! The state is the momenta of every body, the extensions of every spring, the tyre
//! compressions, the modal coordinates, the pitch angle and the hub positions (see
//! [`Truck::info`] for the names and [`idx`] for the layout). One generic evaluator
//! (`Truck::eval`) computes the derivatives over any [`Scalar`], so the exact
//! Jacobian comes from the same code with [`Dual`] numbers.
//!
//! Guarantees:
//! - Parameters carry the spec's names and defaults; `rhoA` defaults to `M_F / L`
//!   evaluated after the overrides.
//! - [`Truck::initial_state`] is the static equilibrium under gravity at rest on the
//!   flat start of the road, found by Newton's method on this model's own equations
//!   ([`Truck::static_equilibrium`]), independent of the runtime's solver.
//! - The bond list names the physical power ports (sources, storage, dissipators) so
//!   that at every instant `sum(source power) = sum(storage power) + sum(dissipated
//!   power)` exactly (up to rounding): the equations are power-conserving.
//! - Derivatives, outputs, the Jacobian and energies allocate nothing; nothing panics
//!   for finite inputs.
//!
//! The equations (body axes of `E`; `w` pitch rate; axle `a` under frame point `P_a`;
//! tensions `T = k e + c de/dt` of extensions upper minus lower):
//! - point velocities `v_P = v_heave + x_P w + sum_n Y_n(L/2 + x_P) qdot_n`; point
//!   forces on the beam `F_G = T_mount - T_susp,f`, `F_F = -T_susp,r`, `F_Ld = T_load`;
//! - hub arm `d_a = h_a + e_susp,a`, hub velocity `(v_x + w d_a, v_axle,a)`, rotated by
//!   `R(theta - theta_k)` into `(v_t, v_n)`; tyre `dd/dt = -v_n`, `F_z = max(0, k_t d +
//!   c_t dd/dt)` while `d > 0`; tangential force `F_slip - F_roll`; body-axis hub force
//!   `R^T (F_t, F_z)`;
//! - `M_x dv_x/dt = sum F_hx - M_x g sin(theta) - F_aero + w sum_i m_i v_i`;
//!   `m_i dv_i/dt = (forces on i) - m_i g cos(theta) - m_i w v_x` for heave, cab,
//!   payload, axles; `J dw/dt = sum_P x_P F_P + sum_a d_a F_hx,a`;
//!   `m_n qddot_n = sum_P Y_n(s_P) F_P - k_n q_n - c_n qdot_n`;
//!   `J_w domega/dt = T_drive - r F_slip`; `dtheta/dt = w`, `dX_a/dt = v_t cos(theta_k)`.

pub mod integrate;

use bgc_runtime::beam::{free_free_root, mode_shape};
use bgc_runtime::math::interpolate;
use bgc_runtime::{
    BondInfo, Dual, ElementInfo, ElementKind, GroupInfo, Model, ModelInfo, ParameterInfo, Scalar,
    SignalSource, StateInfo, StateKind,
};
use std::f64::consts::PI;

/// The drive torque table of the spec (`models/data/drive_torque.csv`): time in s.
pub const DRIVE_T: [f64; 11] = [0.0, 0.3, 3.0, 3.3, 6.4, 6.7, 14.5, 14.8, 38.0, 40.0, 60.0];
/// Rear-axle torque in N m at the times of [`DRIVE_T`].
pub const DRIVE_TORQUE: [f64; 11] = [
    0.0, 11000.0, 11000.0, 7100.0, 7100.0, 4500.0, 4500.0, 3200.0, 3200.0, 1450.0, 1450.0,
];

/// Largest number of flexible modes this implementation supports.
pub const MAX_MODES: usize = 6;
const MAX_STATES: usize = idx::MODES + 2 * MAX_MODES;

/// Parameter names, defaults and units, in the spec's table order. `rhoA`'s default
/// here is the value of `M_F / L` at the defaults; [`Truck::prepare`] recomputes it
/// from the overridden `M_F` and `L` unless `rhoA` itself is overridden.
pub const PARAMETERS: &[(&str, f64, &str)] = &[
    ("M_F", 5080.0, "kg"),
    ("J_F", 21969.0, "kg*m^2"),
    ("M_E", 2177.0, "kg"),
    ("J_E", 2177.0, "kg*m^2"),
    ("L", 5.283, "m"),
    ("rhoA", 5080.0 / 5.283, "kg/m"),
    ("EI", 6.2308e6, "N*m^2"),
    ("zeta_flex", 0.0, "1"),
    ("x_G", 2.115, "m"),
    ("x_F", -1.615, "m"),
    ("x_Ld", -0.8, "m"),
    ("h_f", 0.45, "m"),
    ("h_r", 0.45, "m"),
    ("k_m", 2.0e7, "N/m"),
    ("c_m", 4.17e4, "N*s/m"),
    ("m_L", 1000.0, "kg"),
    ("k_L", 1.0e6, "N/m"),
    ("c_L", 2.3e3, "N*s/m"),
    ("k_sf", 5.0e5, "N/m"),
    ("c_sf", 2.0e4, "N*s/m"),
    ("k_sr", 8.0e5, "N/m"),
    ("c_sr", 3.0e4, "N*s/m"),
    ("m_uf", 500.0, "kg"),
    ("m_ur", 900.0, "kg"),
    ("k_tf", 1.7e6, "N/m"),
    ("c_tf", 2.0e3, "N*s/m"),
    ("k_tr", 3.4e6, "N/m"),
    ("c_tr", 4.0e3, "N*s/m"),
    ("r", 0.49, "m"),
    ("J_wf", 30.0, "kg*m^2"),
    ("J_wr", 60.0, "kg*m^2"),
    ("mu", 0.84, "1"),
    ("kappa_max", 0.13, "1"),
    ("v_eps", 0.1, "m/s"),
    ("c1", 0.0, "N"),
    ("c2", 0.008, "1"),
    ("c3", 0.0, "Pa"),
    ("c4", 0.0, "1/m^2"),
    ("P", 6.895e5, "Pa"),
    ("rho_air", 1.2, "kg/m^3"),
    ("A_f", 7.0, "m^2"),
    ("C_d", 0.70, "1"),
    ("g", 9.81, "m/s^2"),
    ("A", 0.05, "m"),
    ("lambda", 10.0, "m"),
    ("X_0", 5.0, "m"),
    // The run's length (no part of the equations; the runtime's default end time).
    ("t_end", 60.0, "s"),
];

/// Indices of the parameters in `k` (the order of [`PARAMETERS`]).
#[allow(non_upper_case_globals)]
pub mod par {
    pub const M_F: usize = 0;
    pub const J_F: usize = 1;
    pub const M_E: usize = 2;
    pub const J_E: usize = 3;
    pub const L: usize = 4;
    pub const rhoA: usize = 5;
    pub const EI: usize = 6;
    pub const zeta_flex: usize = 7;
    pub const x_G: usize = 8;
    pub const x_F: usize = 9;
    pub const x_Ld: usize = 10;
    pub const h_f: usize = 11;
    pub const h_r: usize = 12;
    pub const k_m: usize = 13;
    pub const c_m: usize = 14;
    pub const m_L: usize = 15;
    pub const k_L: usize = 16;
    pub const c_L: usize = 17;
    pub const k_sf: usize = 18;
    pub const c_sf: usize = 19;
    pub const k_sr: usize = 20;
    pub const c_sr: usize = 21;
    pub const m_uf: usize = 22;
    pub const m_ur: usize = 23;
    pub const k_tf: usize = 24;
    pub const c_tf: usize = 25;
    pub const k_tr: usize = 26;
    pub const c_tr: usize = 27;
    pub const r: usize = 28;
    pub const J_wf: usize = 29;
    pub const J_wr: usize = 30;
    pub const mu: usize = 31;
    pub const kappa_max: usize = 32;
    pub const v_eps: usize = 33;
    pub const c1: usize = 34;
    pub const c2: usize = 35;
    pub const c3: usize = 36;
    pub const c4: usize = 37;
    pub const P: usize = 38;
    pub const rho_air: usize = 39;
    pub const A_f: usize = 40;
    pub const C_d: usize = 41;
    pub const g: usize = 42;
    pub const A: usize = 43;
    pub const lambda: usize = 44;
    pub const X_0: usize = 45;
    pub const t_end: usize = 46;
    /// Number of parameters.
    pub const COUNT: usize = 47;
}

/// Derived constants in `k` after the parameters.
mod derived {
    use super::par;
    /// `M_x = M_F + M_E + m_L + m_uf + m_ur`.
    pub const M_X: usize = par::COUNT;
    /// Pitch inertia `J_F + J_E`.
    pub const J: usize = par::COUNT + 1;
    /// Flexible mode `n` (0-based) starts at `MODES + 6 n`: modal mass, stiffness,
    /// damping, then `Y_n` at `F`, `G`, `Ld`.
    pub const MODES: usize = par::COUNT + 2;
    pub const PER_MODE: usize = 6;
}

/// State layout: fixed states first, then per flexible mode `n` (0-based) its
/// momentum at `MODES + 2 n` and its displacement at `MODES + 2 n + 1`.
pub mod idx {
    /// Longitudinal momentum `M_x v_x`.
    pub const P_X: usize = 0;
    /// Frame rigid heave momentum `M_F v_heave` (body `1y` velocity of `E`).
    pub const P_HEAVE: usize = 1;
    /// Pitch momentum `(J_F + J_E) w`.
    pub const P_PITCH: usize = 2;
    /// Cab/engine vertical momentum.
    pub const P_CAB: usize = 3;
    /// Payload vertical momentum.
    pub const P_LOAD: usize = 4;
    /// Front and rear axle `1y` momenta.
    pub const P_AXLE_F: usize = 5;
    pub const P_AXLE_R: usize = 6;
    /// Front and rear wheel spin momenta `J_w omega`.
    pub const P_WHEEL_F: usize = 7;
    pub const P_WHEEL_R: usize = 8;
    /// Cab mount extension (cab minus frame point `G`).
    pub const E_MOUNT: usize = 9;
    /// Payload spring extension (payload minus frame point `Ld`).
    pub const E_LOAD: usize = 10;
    /// Suspension extensions (frame point minus axle).
    pub const E_SUSP_F: usize = 11;
    pub const E_SUSP_R: usize = 12;
    /// Tyre compressions (road normal).
    pub const D_TYRE_F: usize = 13;
    pub const D_TYRE_R: usize = 14;
    /// Pitch angle.
    pub const THETA: usize = 15;
    /// Hub positions along the road.
    pub const X_F: usize = 16;
    pub const X_R: usize = 17;
    /// First per-mode state.
    pub const MODES: usize = 18;
    /// Momentum of flexible mode `n` (0-based).
    pub const fn p_mode(n: usize) -> usize {
        MODES + 2 * n
    }
    /// Modal displacement of flexible mode `n` (0-based).
    pub const fn q_mode(n: usize) -> usize {
        MODES + 2 * n + 1
    }
}

/// The names of the fixed states, in [`idx`] order.
const STATE_NAMES: [(&str, StateKind); idx::MODES] = [
    ("body.p_x", StateKind::Momentum),
    ("frame.p_heave", StateKind::Momentum),
    ("frame.p_pitch", StateKind::Momentum),
    ("cab.p", StateKind::Momentum),
    ("payload.p", StateKind::Momentum),
    ("front.axle.p", StateKind::Momentum),
    ("rear.axle.p", StateKind::Momentum),
    ("front.wheel.p", StateKind::Momentum),
    ("rear.wheel.p", StateKind::Momentum),
    ("cab.mount.q", StateKind::Displacement),
    ("payload.spring.q", StateKind::Displacement),
    ("front.suspension.q", StateKind::Displacement),
    ("rear.suspension.q", StateKind::Displacement),
    ("front.tyre.q", StateKind::Displacement),
    ("rear.tyre.q", StateKind::Displacement),
    ("theta", StateKind::Integral),
    ("X_f", StateKind::Integral),
    ("X_r", StateKind::Integral),
];

/// Quantities besides the derivatives that outputs need.
#[derive(Clone, Copy, Debug)]
pub struct Aux<T> {
    /// Tyre normal forces, front and rear.
    pub fz: [T; 2],
    /// Slip ratios, front and rear.
    pub kappa: [T; 2],
}

/// Where [`Truck::eval`] writes bond efforts and flows, in the order of the bond list.
struct Ports<'a> {
    effort: &'a mut [f64],
    flow: &'a mut [f64],
    next: usize,
}

impl Ports<'_> {
    fn put<T: Scalar>(&mut self, e: T, f: T) {
        self.effort[self.next] = e.value();
        self.flow[self.next] = f.value();
        self.next += 1;
    }
}

/// The truck with `n_flex` flexible frame modes.
#[derive(Clone, Debug)]
pub struct Truck {
    n_flex: usize,
    info: ModelInfo,
}

impl Truck {
    /// The spec's truck: two flexible frame modes.
    pub fn flexible() -> Self {
        Self::with_modes(2)
    }

    /// The rigid truck: the same equations without flexible modes.
    pub fn rigid() -> Self {
        Self::with_modes(0)
    }

    /// The truck with `n_flex <= MAX_MODES` flexible modes (more are clamped).
    pub fn with_modes(n_flex: usize) -> Self {
        let n_flex = n_flex.min(MAX_MODES);
        let info = build_info(n_flex);
        Truck { n_flex, info }
    }

    pub fn n_flex(&self) -> usize {
        self.n_flex
    }

    fn n_states(&self) -> usize {
        idx::MODES + 2 * self.n_flex
    }

    /// The derivatives `dx` at `(t, x)`; fills `ports` (the bond list) when given.
    fn eval<T: Scalar>(
        &self,
        t: f64,
        x: &[T],
        k: &[f64],
        dx: &mut [T],
        ports: Option<&mut Ports<'_>>,
    ) -> Aux<T> {
        use idx::*;
        let c = |i: usize| T::from(k[i]);
        let n_flex = self.n_flex;
        let mode = |n: usize, j: usize| k[derived::MODES + derived::PER_MODE * n + j];
        let m_x = k[derived::M_X];
        let j_pitch = k[derived::J];
        let g = k[par::g];

        // Velocities of every body.
        let v_x = x[P_X] / m_x;
        let v_heave = x[P_HEAVE] / k[par::M_F];
        let w = x[P_PITCH] / j_pitch;
        let v_cab = x[P_CAB] / k[par::M_E];
        let v_load = x[P_LOAD] / k[par::m_L];
        let v_axle = [x[P_AXLE_F] / k[par::m_uf], x[P_AXLE_R] / k[par::m_ur]];
        let omega = [x[P_WHEEL_F] / k[par::J_wf], x[P_WHEEL_R] / k[par::J_wr]];
        let mut qdot = [T::from(0.0); MAX_MODES];
        for (n, qd) in qdot.iter_mut().enumerate().take(n_flex) {
            *qd = x[p_mode(n)] / mode(n, 0);
        }

        // Frame point velocities (body 1y): heave + x_P w + sum Y_n(s_P) qdot_n.
        // Points: 0 = F (rear suspension), 1 = G (front suspension, cab), 2 = Ld.
        let x_p = [k[par::x_F], k[par::x_G], k[par::x_Ld]];
        let mut v_pt = [T::from(0.0); 3];
        for (i, v) in v_pt.iter_mut().enumerate() {
            let mut s = v_heave + w * x_p[i];
            for (n, qd) in qdot.iter().enumerate().take(n_flex) {
                s = s + *qd * mode(n, 3 + i);
            }
            *v = s;
        }

        // Mounts, payload spring and suspensions: tension = k e + c de/dt.
        let e_mount_rate = v_cab - v_pt[1];
        let t_mount_spring = x[E_MOUNT] * k[par::k_m];
        let t_mount_damper = e_mount_rate * k[par::c_m];
        let t_mount = t_mount_spring + t_mount_damper;
        let e_load_rate = v_load - v_pt[2];
        let t_load_spring = x[E_LOAD] * k[par::k_L];
        let t_load_damper = e_load_rate * k[par::c_L];
        let t_load = t_load_spring + t_load_damper;
        // Axle 0 = front (below G), 1 = rear (below F).
        let susp_point = [1, 0];
        let e_susp = [x[E_SUSP_F], x[E_SUSP_R]];
        let k_s = [k[par::k_sf], k[par::k_sr]];
        let c_s = [k[par::c_sf], k[par::c_sr]];
        let h = [k[par::h_f], k[par::h_r]];
        let k_t = [k[par::k_tf], k[par::k_tr]];
        let c_t = [k[par::c_tf], k[par::c_tr]];
        let d_tyre = [x[D_TYRE_F], x[D_TYRE_R]];
        let hub_x = [x[X_F], x[X_R]];
        let theta = x[THETA];

        let mut e_susp_rate = [T::from(0.0); 2];
        let mut t_susp_spring = [T::from(0.0); 2];
        let mut t_susp_damper = [T::from(0.0); 2];
        let mut t_susp = [T::from(0.0); 2];
        let mut arm = [T::from(0.0); 2];
        let mut f_hx = [T::from(0.0); 2];
        let mut f_hy = [T::from(0.0); 2];
        let mut d_rate = [T::from(0.0); 2];
        let mut fz = [T::from(0.0); 2];
        let mut fz_spring = [T::from(0.0); 2];
        let mut kappa = [T::from(0.0); 2];
        let mut v_slip = [T::from(0.0); 2];
        let mut f_slip = [T::from(0.0); 2];
        let mut f_roll = [T::from(0.0); 2];
        let mut v_t = [T::from(0.0); 2];
        let mut x_rate = [T::from(0.0); 2];
        let r = k[par::r];
        let v_eps = k[par::v_eps];
        for a in 0..2 {
            e_susp_rate[a] = v_pt[susp_point[a]] - v_axle[a];
            t_susp_spring[a] = e_susp[a] * k_s[a];
            t_susp_damper[a] = e_susp_rate[a] * c_s[a];
            t_susp[a] = t_susp_spring[a] + t_susp_damper[a];
            // Hub `d = h + e_s` below the frame point: body-frame hub velocity.
            arm[a] = e_susp[a] + h[a];
            let v_hx = v_x + w * arm[a];
            let v_hy = v_axle[a];
            // Road-tangent frame at the contact point.
            let theta_k = self.road_slope(hub_x[a], k).atan();
            let phi = theta - theta_k;
            let (sp, cp) = (phi.sin(), phi.cos());
            v_t[a] = cp * v_hx - sp * v_hy;
            let v_n = sp * v_hx + cp * v_hy;
            d_rate[a] = -v_n;
            // One-sided tyre: spring and damper while compressed, nothing in the air.
            let compressed = d_tyre[a].value() > 0.0;
            if compressed {
                fz[a] = (d_tyre[a] * k_t[a] + d_rate[a] * c_t[a]).max(T::from(0.0));
                fz_spring[a] = d_tyre[a] * k_t[a];
            }
            // Slip between rim and hub, saturated at kappa_max.
            v_slip[a] = omega[a] * r - v_t[a];
            kappa[a] = v_slip[a] / v_t[a].abs().max(T::from(v_eps));
            f_slip[a] = fz[a] * k[par::mu] * (kappa[a] / k[par::kappa_max]).sat();
            // Rolling resistance along the tangent, only while loaded.
            if fz[a].value() > 0.0 {
                let law = c(par::c1)
                    + fz[a] * k[par::c2]
                    + fz[a] * (k[par::c3] / k[par::P])
                    + fz[a] * fz[a] * (k[par::c4] / k[par::P]);
                f_roll[a] = (v_t[a] / v_eps).tanh() * law;
            }
            let f_t = f_slip[a] - f_roll[a];
            // Back to body axes through the transpose.
            f_hx[a] = cp * f_t + sp * fz[a];
            f_hy[a] = cp * fz[a] - sp * f_t;
            x_rate[a] = v_t[a] * theta_k.cos();
        }

        // Point forces on the beam (body 1y).
        let f_pt = [-t_susp[1], t_mount - t_susp[0], t_load];

        let (st, ct) = (theta.sin(), theta.cos());
        let f_drag = v_x.abs() * v_x * (0.5 * k[par::rho_air] * k[par::A_f] * k[par::C_d]);
        let torque = interpolate(&DRIVE_T, &DRIVE_TORQUE, t);

        // Vertical bodies with their Euler coupling `m_i w`: heave, cab, load, axles.
        let masses = [
            k[par::M_F],
            k[par::M_E],
            k[par::m_L],
            k[par::m_uf],
            k[par::m_ur],
        ];
        let v_vert = [v_heave, v_cab, v_load, v_axle[0], v_axle[1]];
        let mut euler_x = T::from(0.0);
        for (m, v) in masses.iter().zip(v_vert) {
            euler_x = euler_x + w * v * *m;
        }
        let gravity_x = st * (-m_x * g);
        let gravity_y: [T; 5] = std::array::from_fn(|i| ct * (-masses[i] * g));
        let euler_y: [T; 5] = std::array::from_fn(|i| w * v_x * (-masses[i]));

        dx[P_X] = f_hx[0] + f_hx[1] + gravity_x - f_drag + euler_x;
        dx[P_HEAVE] = f_pt[0] + f_pt[1] + f_pt[2] + gravity_y[0] + euler_y[0];
        dx[P_PITCH] = f_pt[0] * x_p[0]
            + f_pt[1] * x_p[1]
            + f_pt[2] * x_p[2]
            + f_hx[0] * arm[0]
            + f_hx[1] * arm[1];
        dx[P_CAB] = -t_mount + gravity_y[1] + euler_y[1];
        dx[P_LOAD] = -t_load + gravity_y[2] + euler_y[2];
        dx[P_AXLE_F] = t_susp[0] + f_hy[0] + gravity_y[3] + euler_y[3];
        dx[P_AXLE_R] = t_susp[1] + f_hy[1] + gravity_y[4] + euler_y[4];
        dx[P_WHEEL_F] = -f_slip[0] * r;
        dx[P_WHEEL_R] = -f_slip[1] * r + torque;
        dx[E_MOUNT] = e_mount_rate;
        dx[E_LOAD] = e_load_rate;
        dx[E_SUSP_F] = e_susp_rate[0];
        dx[E_SUSP_R] = e_susp_rate[1];
        dx[D_TYRE_F] = d_rate[0];
        dx[D_TYRE_R] = d_rate[1];
        dx[THETA] = w;
        dx[X_F] = x_rate[0];
        dx[X_R] = x_rate[1];
        let mut modal_spring = [T::from(0.0); MAX_MODES];
        let mut modal_damper = [T::from(0.0); MAX_MODES];
        for n in 0..n_flex {
            let mut f = T::from(0.0);
            for (i, fp) in f_pt.iter().enumerate() {
                f = f + *fp * mode(n, 3 + i);
            }
            modal_spring[n] = x[q_mode(n)] * mode(n, 1);
            modal_damper[n] = qdot[n] * mode(n, 2);
            dx[p_mode(n)] = f - modal_spring[n] - modal_damper[n];
            dx[q_mode(n)] = qdot[n];
        }

        if let Some(p) = ports {
            // Order: exactly the bond list of `build_info`.
            // Sources.
            p.put(T::from(torque), omega[1]);
            p.put(gravity_x, v_x);
            for (gy, v) in gravity_y.iter().zip(v_vert) {
                p.put(*gy, v);
            }
            // Storage: inertias (effort dp/dt, flow velocity).
            p.put(dx[P_X], v_x);
            p.put(dx[P_HEAVE], v_heave);
            p.put(dx[P_PITCH], w);
            p.put(dx[P_CAB], v_cab);
            p.put(dx[P_LOAD], v_load);
            p.put(dx[P_AXLE_F], v_axle[0]);
            p.put(dx[P_AXLE_R], v_axle[1]);
            p.put(dx[P_WHEEL_F], omega[0]);
            p.put(dx[P_WHEEL_R], omega[1]);
            // Storage: springs (effort spring force, flow extension rate).
            p.put(t_mount_spring, e_mount_rate);
            p.put(t_load_spring, e_load_rate);
            p.put(t_susp_spring[0], e_susp_rate[0]);
            p.put(t_susp_spring[1], e_susp_rate[1]);
            p.put(fz_spring[0], d_rate[0]);
            p.put(fz_spring[1], d_rate[1]);
            // Dissipation.
            p.put(t_mount_damper, e_mount_rate);
            p.put(t_load_damper, e_load_rate);
            p.put(t_susp_damper[0], e_susp_rate[0]);
            p.put(t_susp_damper[1], e_susp_rate[1]);
            p.put(fz[0] - fz_spring[0], d_rate[0]);
            p.put(fz[1] - fz_spring[1], d_rate[1]);
            p.put(f_slip[0], v_slip[0]);
            p.put(f_slip[1], v_slip[1]);
            p.put(f_roll[0], v_t[0]);
            p.put(f_roll[1], v_t[1]);
            p.put(f_drag, v_x);
            for n in 0..n_flex {
                p.put(dx[p_mode(n)], qdot[n]);
                p.put(modal_spring[n], qdot[n]);
                p.put(modal_damper[n], qdot[n]);
            }
        }
        Aux { fz, kappa }
    }

    /// Road slope `dy_r/dX`: flat before `X_0`, then the sinusoid started at a trough.
    fn road_slope<T: Scalar>(&self, x: T, k: &[f64]) -> T {
        if x.value() < k[par::X_0] {
            return T::from(0.0);
        }
        let kw = 2.0 * PI / k[par::lambda];
        ((x - k[par::X_0]) * kw).sin() * (k[par::A] * kw)
    }

    /// Road height `y_r(X)` (for reports and tests).
    pub fn road_height(&self, x: f64, k: &[f64]) -> f64 {
        if x < k[par::X_0] {
            return 0.0;
        }
        k[par::A] * (1.0 - (2.0 * PI * (x - k[par::X_0]) / k[par::lambda]).cos())
    }

    /// Unknowns of the static equilibrium: the state indices of every deflection.
    fn equilibrium_unknowns(&self) -> ([usize; 6 + MAX_MODES], usize) {
        let mut u = [0; 6 + MAX_MODES];
        let fixed = [
            idx::E_MOUNT,
            idx::E_LOAD,
            idx::E_SUSP_F,
            idx::E_SUSP_R,
            idx::D_TYRE_F,
            idx::D_TYRE_R,
        ];
        u[..6].copy_from_slice(&fixed);
        for n in 0..self.n_flex {
            u[6 + n] = idx::q_mode(n);
        }
        (u, 6 + self.n_flex)
    }

    /// The equations that must balance at rest: every vertical momentum rate (cab,
    /// payload, heave, pitch, axles, modes); the longitudinal and wheel ones balance
    /// by themselves at rest on the flat.
    fn equilibrium_residuals(&self) -> ([usize; 6 + MAX_MODES], usize) {
        let mut u = [0; 6 + MAX_MODES];
        let fixed = [
            idx::P_CAB,
            idx::P_LOAD,
            idx::P_AXLE_F,
            idx::P_AXLE_R,
            idx::P_HEAVE,
            idx::P_PITCH,
        ];
        u[..6].copy_from_slice(&fixed);
        for n in 0..self.n_flex {
            u[6 + n] = idx::p_mode(n);
        }
        (u, 6 + self.n_flex)
    }

    /// The state at rest before the deflections are solved: zero momenta, `theta = 0`,
    /// `X_f = x_G - x_F` (the wheelbase, 3.73 m), `X_r = 0`, tyres compressed by a
    /// guess (a positive compression is needed: an unloaded tyre has no stiffness).
    fn rest_state(&self, k: &[f64], x0: &mut [f64]) {
        x0.fill(0.0);
        x0[idx::X_F] = k[par::x_G] - k[par::x_F];
        x0[idx::X_R] = 0.0;
        let weight = k[derived::M_X] * k[par::g];
        x0[idx::D_TYRE_F] = 0.5 * weight / k[par::k_tf];
        x0[idx::D_TYRE_R] = 0.5 * weight / k[par::k_tr];
    }

    /// Static equilibrium at rest on the flat start by Newton's method on this model's
    /// own derivatives (Jacobian by dual numbers). Returns the full state, or a message
    /// when Newton does not converge (e.g. parameters with no loaded equilibrium).
    pub fn static_equilibrium(&self, k: &[f64]) -> Result<Vec<f64>, String> {
        let n = self.n_states();
        let mut x = vec![0.0; n];
        self.rest_state(k, &mut x);
        let (unknowns, m) = self.equilibrium_unknowns();
        let (residuals, _) = self.equilibrium_residuals();
        let mut dx = vec![0.0; n];
        let mut xd = vec![Dual::from(0.0); n];
        let mut dxd = vec![Dual::from(0.0); n];
        // Force scale for the convergence test: the total weight.
        let scale = k[derived::M_X] * k[par::g];
        for _ in 0..50 {
            self.eval(0.0, &x, k, &mut dx, None);
            let norm = (0..m).map(|i| dx[residuals[i]].abs()).fold(0.0, f64::max);
            if !norm.is_finite() {
                return Err(format!("static equilibrium: residual not finite ({norm})"));
            }
            if norm <= 1e-12 * scale {
                return Ok(x);
            }
            let mut jac = [[0.0; 6 + MAX_MODES]; 6 + MAX_MODES];
            for (col, &u) in unknowns.iter().enumerate().take(m) {
                for (a, b) in xd.iter_mut().zip(&x) {
                    *a = Dual::from(*b);
                }
                xd[u] = Dual::variable(x[u]);
                self.eval(0.0, &xd, k, &mut dxd, None);
                for row in 0..m {
                    jac[row][col] = dxd[residuals[row]].d;
                }
            }
            let mut rhs = [0.0; 6 + MAX_MODES];
            for row in 0..m {
                rhs[row] = -dx[residuals[row]];
            }
            let step = solve_dense(&mut jac, &mut rhs, m)
                .ok_or_else(|| "static equilibrium: singular Jacobian".to_string())?;
            for (col, &u) in unknowns.iter().enumerate().take(m) {
                x[u] += step[col];
            }
        }
        Err("static equilibrium: Newton did not converge in 50 iterations".to_string())
    }

    /// Payload acceleration magnitude from the state and its derivative: the inertial
    /// acceleration in body axes without gravity, `|(dv_x/dt - w v_L, dv_L/dt + w v_x)|`.
    fn payload_acceleration(&self, x: &[f64], dx: &[f64], k: &[f64]) -> f64 {
        let v_x = x[idx::P_X] / k[derived::M_X];
        let w = x[idx::P_PITCH] / k[derived::J];
        let v_l = x[idx::P_LOAD] / k[par::m_L];
        let ax = dx[idx::P_X] / k[derived::M_X] - w * v_l;
        let ay = dx[idx::P_LOAD] / k[par::m_L] + w * v_x;
        ax.hypot(ay)
    }
}

/// Gaussian elimination with partial pivoting on the leading `m x m` block.
fn solve_dense(
    a: &mut [[f64; 6 + MAX_MODES]; 6 + MAX_MODES],
    b: &mut [f64; 6 + MAX_MODES],
    m: usize,
) -> Option<[f64; 6 + MAX_MODES]> {
    for col in 0..m {
        let pivot = (col..m).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col] == 0.0 || !a[pivot][col].is_finite() {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..m {
            let f = a[row][col] / a[col][col];
            let pivot_row = a[col];
            for (x, p) in a[row][col..m].iter_mut().zip(&pivot_row[col..m]) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 6 + MAX_MODES];
    for row in (0..m).rev() {
        let mut s = b[row];
        for j in row + 1..m {
            s -= a[row][j] * x[j];
        }
        x[row] = s / a[row][row];
    }
    Some(x)
}

/// Builds the names: states, parameters, the physical ports as bonds, outputs.
fn build_info(n_flex: usize) -> ModelInfo {
    let mut info = ModelInfo {
        name: if n_flex == 0 {
            "truck_rigid_reference".into()
        } else {
            "truck_reference".into()
        },
        ..ModelInfo::default()
    };
    info.parameters = PARAMETERS
        .iter()
        .map(|(name, default, unit)| ParameterInfo {
            name: (*name).into(),
            default: *default,
            unit: Some((*unit).into()),
        })
        .collect();
    for (name, kind) in STATE_NAMES {
        info.states.push(StateInfo {
            name: name.into(),
            kind,
            element: None,
        });
    }
    for n in 1..=n_flex {
        info.states.push(StateInfo {
            name: format!("frame.mode_mass[{n}].p"),
            kind: StateKind::Momentum,
            element: None,
        });
        info.states.push(StateInfo {
            name: format!("frame.mode_spring[{n}].q"),
            kind: StateKind::Displacement,
            element: None,
        });
    }

    // Junctions: one per velocity that a port sees.
    let add = |info: &mut ModelInfo, name: String, kind: ElementKind| {
        info.elements.push(ElementInfo {
            name,
            kind,
            bonds: Vec::new(),
            modulated_by: Vec::new(),
        });
        info.elements.len() - 1
    };
    let junction_names = [
        "body.v_x",
        "frame.heave",
        "frame.pitch",
        "cab.v",
        "payload.v",
        "front.axle.v",
        "rear.axle.v",
        "front.wheel.omega",
        "rear.wheel.omega",
        "cab.mount.rate",
        "payload.spring.rate",
        "front.suspension.rate",
        "rear.suspension.rate",
        "front.tyre.rate",
        "rear.tyre.rate",
        "front.slip.v",
        "rear.slip.v",
        "front.hub.v_t",
        "rear.hub.v_t",
    ];
    let mut j = std::collections::HashMap::new();
    for name in junction_names {
        let e = add(&mut info, name.into(), ElementKind::One);
        j.insert(name, e);
    }
    let mut mode_junction = Vec::new();
    for n in 1..=n_flex {
        mode_junction.push(add(&mut info, format!("frame.mode[{n}]"), ElementKind::One));
    }

    // Ports in the order `Truck::eval` writes them. (element, kind, junction, source?)
    let mut ports: Vec<(String, ElementKind, usize, bool)> = vec![
        (
            "drive".into(),
            ElementKind::MSe,
            j["rear.wheel.omega"],
            true,
        ),
        ("gravity.x".into(), ElementKind::MSe, j["body.v_x"], true),
        (
            "gravity.heave".into(),
            ElementKind::MSe,
            j["frame.heave"],
            true,
        ),
        ("gravity.cab".into(), ElementKind::MSe, j["cab.v"], true),
        (
            "gravity.payload".into(),
            ElementKind::MSe,
            j["payload.v"],
            true,
        ),
        (
            "gravity.front_axle".into(),
            ElementKind::MSe,
            j["front.axle.v"],
            true,
        ),
        (
            "gravity.rear_axle".into(),
            ElementKind::MSe,
            j["rear.axle.v"],
            true,
        ),
        ("body.mass_x".into(), ElementKind::I, j["body.v_x"], false),
        (
            "frame.heave_mass".into(),
            ElementKind::I,
            j["frame.heave"],
            false,
        ),
        (
            "frame.pitch_inertia".into(),
            ElementKind::I,
            j["frame.pitch"],
            false,
        ),
        ("cab.mass".into(), ElementKind::I, j["cab.v"], false),
        ("payload.mass".into(), ElementKind::I, j["payload.v"], false),
        (
            "front.axle.mass".into(),
            ElementKind::I,
            j["front.axle.v"],
            false,
        ),
        (
            "rear.axle.mass".into(),
            ElementKind::I,
            j["rear.axle.v"],
            false,
        ),
        (
            "front.wheel.inertia".into(),
            ElementKind::I,
            j["front.wheel.omega"],
            false,
        ),
        (
            "rear.wheel.inertia".into(),
            ElementKind::I,
            j["rear.wheel.omega"],
            false,
        ),
        (
            "cab.mount.spring".into(),
            ElementKind::C,
            j["cab.mount.rate"],
            false,
        ),
        (
            "payload.spring".into(),
            ElementKind::C,
            j["payload.spring.rate"],
            false,
        ),
        (
            "front.suspension.spring".into(),
            ElementKind::C,
            j["front.suspension.rate"],
            false,
        ),
        (
            "rear.suspension.spring".into(),
            ElementKind::C,
            j["rear.suspension.rate"],
            false,
        ),
        (
            "front.tyre.spring".into(),
            ElementKind::C,
            j["front.tyre.rate"],
            false,
        ),
        (
            "rear.tyre.spring".into(),
            ElementKind::C,
            j["rear.tyre.rate"],
            false,
        ),
        (
            "cab.mount.damper".into(),
            ElementKind::R,
            j["cab.mount.rate"],
            false,
        ),
        (
            "payload.damper".into(),
            ElementKind::R,
            j["payload.spring.rate"],
            false,
        ),
        (
            "front.suspension.damper".into(),
            ElementKind::R,
            j["front.suspension.rate"],
            false,
        ),
        (
            "rear.suspension.damper".into(),
            ElementKind::R,
            j["rear.suspension.rate"],
            false,
        ),
        (
            "front.tyre.damper".into(),
            ElementKind::R,
            j["front.tyre.rate"],
            false,
        ),
        (
            "rear.tyre.damper".into(),
            ElementKind::R,
            j["rear.tyre.rate"],
            false,
        ),
        (
            "front.slip".into(),
            ElementKind::R,
            j["front.slip.v"],
            false,
        ),
        ("rear.slip".into(), ElementKind::R, j["rear.slip.v"], false),
        (
            "front.rolling".into(),
            ElementKind::R,
            j["front.hub.v_t"],
            false,
        ),
        (
            "rear.rolling".into(),
            ElementKind::R,
            j["rear.hub.v_t"],
            false,
        ),
        ("drag".into(), ElementKind::R, j["body.v_x"], false),
    ];
    for (n, &mj) in mode_junction.iter().enumerate() {
        let n = n + 1;
        ports.push((format!("frame.mode_mass[{n}]"), ElementKind::I, mj, false));
        ports.push((format!("frame.mode_spring[{n}]"), ElementKind::C, mj, false));
        ports.push((format!("frame.mode_damper[{n}]"), ElementKind::R, mj, false));
    }
    let mut flexible = mode_junction.clone();
    for (name, kind, junction, source) in ports {
        let e = add(&mut info, name.clone(), kind);
        let (from, to) = if source { (e, junction) } else { (junction, e) };
        let b = info.bonds.len();
        info.bonds.push(BondInfo { name, from, to });
        info.elements[e].bonds.push(b);
        info.elements[junction].bonds.push(b);
        if info.elements[e].name.starts_with("frame.mode") {
            flexible.push(e);
        }
    }
    // Which states each element's law reads (the modulated ones).
    let state =
        |name: &str| SignalSource::State(info.states.iter().position(|s| s.name == name).unwrap());
    let modulation: Vec<(&str, Vec<SignalSource>)> = vec![
        ("gravity.x", vec![state("theta")]),
        ("gravity.heave", vec![state("theta")]),
        ("gravity.cab", vec![state("theta")]),
        ("gravity.payload", vec![state("theta")]),
        ("gravity.front_axle", vec![state("theta")]),
        ("gravity.rear_axle", vec![state("theta")]),
        ("front.slip", vec![state("front.tyre.q")]),
        ("rear.slip", vec![state("rear.tyre.q")]),
        ("front.rolling", vec![state("front.tyre.q")]),
        ("rear.rolling", vec![state("rear.tyre.q")]),
    ];
    for (name, m) in modulation {
        if let Some(e) = info.element_index(name) {
            info.elements[e].modulated_by = m;
        }
    }
    info.groups.push(GroupInfo {
        name: "flexible".into(),
        elements: flexible,
    });
    info.outputs = [
        "v_x",
        "theta",
        "payload_acc",
        "Fz_front",
        "Fz_rear",
        "slip_front",
        "slip_rear",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for n in 1..=n_flex {
        info.outputs.push(format!("mode[{n}]"));
    }
    info
}

impl Model for Truck {
    fn info(&self) -> &ModelInfo {
        &self.info
    }

    fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
        let get = |i: usize| overrides.get(i).copied().flatten();
        let mut k: Vec<f64> = PARAMETERS
            .iter()
            .enumerate()
            .map(|(i, p)| get(i).unwrap_or(p.1))
            .collect();
        if get(par::rhoA).is_none() {
            k[par::rhoA] = k[par::M_F] / k[par::L];
        }
        k.push(k[par::M_F] + k[par::M_E] + k[par::m_L] + k[par::m_uf] + k[par::m_ur]);
        k.push(k[par::J_F] + k[par::J_E]);
        let (len, rho_a, ei) = (k[par::L], k[par::rhoA], k[par::EI]);
        let s = [
            len / 2.0 + k[par::x_F],
            len / 2.0 + k[par::x_G],
            len / 2.0 + k[par::x_Ld],
        ];
        for n in 1..=self.n_flex {
            let m_n = rho_a * len;
            let beta = free_free_root(n);
            let omega_n = beta * beta * (ei / (rho_a * len.powi(4))).sqrt();
            k.push(m_n);
            k.push(m_n * omega_n * omega_n);
            k.push(2.0 * k[par::zeta_flex] * m_n * omega_n);
            for s_p in s {
                k.push(mode_shape(n, s_p, len));
            }
        }
        k
    }

    /// Static equilibrium at rest; `NaN` deflections when it cannot be found (the
    /// solver then stops at once with the offending state named).
    fn initial_state(&self, k: &[f64], x0: &mut [f64]) {
        match self.static_equilibrium(k) {
            Ok(x) => x0.copy_from_slice(&x),
            Err(_) => {
                self.rest_state(k, x0);
                let (u, m) = self.equilibrium_unknowns();
                for &i in &u[..m] {
                    x0[i] = f64::NAN;
                }
            }
        }
    }

    fn derivatives(&self, t: f64, x: &[f64], k: &[f64], dx: &mut [f64]) {
        self.eval(t, x, k, dx, None);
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
        let mut ports = Ports {
            effort,
            flow,
            next: 0,
        };
        self.eval(t, x, k, dx, Some(&mut ports));
        debug_assert_eq!(ports.next, self.info.bonds.len());
    }

    fn outputs(&self, t: f64, x: &[f64], k: &[f64], y: &mut [f64]) {
        let mut dx = [0.0; MAX_STATES];
        let n = self.n_states();
        let aux = self.eval(t, x, k, &mut dx[..n], None);
        y[0] = x[idx::P_X] / k[derived::M_X];
        y[1] = x[idx::THETA];
        y[2] = self.payload_acceleration(x, &dx[..n], k);
        y[3] = aux.fz[0];
        y[4] = aux.fz[1];
        y[5] = aux.kappa[0];
        y[6] = aux.kappa[1];
        for m in 0..self.n_flex {
            y[7 + m] = x[idx::q_mode(m)];
        }
    }

    fn jacobian(&self, t: f64, x: &[f64], k: &[f64], jac: &mut [f64]) {
        let n = self.n_states();
        let mut xd = [Dual::from(0.0); MAX_STATES];
        let mut dxd = [Dual::from(0.0); MAX_STATES];
        for j in 0..n {
            for (a, b) in xd.iter_mut().zip(x) {
                *a = Dual::from(*b);
            }
            xd[j] = Dual::variable(x[j]);
            self.eval(t, &xd[..n], k, &mut dxd[..n], None);
            for i in 0..n {
                jac[i * n + j] = dxd[i].d;
            }
        }
    }

    fn stored_energy(&self, x: &[f64], k: &[f64], energy: &mut [f64]) {
        use idx::*;
        let half_p2 = |p: f64, m: f64| 0.5 * p * p / m;
        let half_kq2 = |q: f64, kk: f64| 0.5 * kk * q * q;
        energy[P_X] = half_p2(x[P_X], k[derived::M_X]);
        energy[P_HEAVE] = half_p2(x[P_HEAVE], k[par::M_F]);
        energy[P_PITCH] = half_p2(x[P_PITCH], k[derived::J]);
        energy[P_CAB] = half_p2(x[P_CAB], k[par::M_E]);
        energy[P_LOAD] = half_p2(x[P_LOAD], k[par::m_L]);
        energy[P_AXLE_F] = half_p2(x[P_AXLE_F], k[par::m_uf]);
        energy[P_AXLE_R] = half_p2(x[P_AXLE_R], k[par::m_ur]);
        energy[P_WHEEL_F] = half_p2(x[P_WHEEL_F], k[par::J_wf]);
        energy[P_WHEEL_R] = half_p2(x[P_WHEEL_R], k[par::J_wr]);
        energy[E_MOUNT] = half_kq2(x[E_MOUNT], k[par::k_m]);
        energy[E_LOAD] = half_kq2(x[E_LOAD], k[par::k_L]);
        energy[E_SUSP_F] = half_kq2(x[E_SUSP_F], k[par::k_sf]);
        energy[E_SUSP_R] = half_kq2(x[E_SUSP_R], k[par::k_sr]);
        // The tyre's spring part: it stores only while compressed.
        energy[D_TYRE_F] = half_kq2(x[D_TYRE_F].max(0.0), k[par::k_tf]);
        energy[D_TYRE_R] = half_kq2(x[D_TYRE_R].max(0.0), k[par::k_tr]);
        energy[THETA] = f64::NAN;
        energy[X_F] = f64::NAN;
        energy[X_R] = f64::NAN;
        for n in 0..self.n_flex {
            let base = derived::MODES + derived::PER_MODE * n;
            energy[p_mode(n)] = half_p2(x[p_mode(n)], k[base]);
            energy[q_mode(n)] = half_kq2(x[q_mode(n)], k[base + 1]);
        }
    }
}

#[cfg(test)]
mod tests;
