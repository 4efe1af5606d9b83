//! A self-contained adaptive Dormand-Prince 5(4) integrator, so that the reference
//! models can be checked without the runtime's solver (and the runtime's solver
//! against them).
//!
//! Guarantees: the local error estimate of every accepted step is within
//! `atol + rtol |y|` in the RMS norm (Hairer, Norsett & Wanner, II.4); the integration
//! lands exactly on every time in `stops` and on `t_end`; a step size below
//! `1e-14 (1 + |t|)`, a non-finite derivative or more than `max_steps` steps end the
//! run with an error that says when and why.

use bgc_runtime::Model;

/// Tolerances and limits.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    pub rtol: f64,
    pub atol: f64,
    /// Largest step.
    pub h_max: f64,
    pub max_steps: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rtol: 1e-8,
            atol: 1e-10,
            h_max: 0.01,
            max_steps: 50_000_000,
        }
    }
}

/// What a run did.
#[derive(Clone, Copy, Debug, Default)]
pub struct Stats {
    pub accepted: usize,
    pub rejected: usize,
    pub evaluations: usize,
}

// Dormand-Prince coefficients.
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Fifth-order weights minus fourth-order weights (the error estimate).
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Integrates `dy/dt = f(t, y)` from `t0` to `t_end`, calling `observe(t, y)` at `t0`,
/// at every time in `stops` (sorted, inside `(t0, t_end)`) and at `t_end`.
pub fn dopri5(
    mut f: impl FnMut(f64, &[f64], &mut [f64]),
    t0: f64,
    y0: &[f64],
    t_end: f64,
    stops: &[f64],
    opts: Options,
    mut observe: impl FnMut(f64, &[f64]),
) -> Result<Stats, String> {
    let n = y0.len();
    let mut y = y0.to_vec();
    let mut k: Vec<Vec<f64>> = vec![vec![0.0; n]; 7];
    let mut stage = vec![0.0; n];
    let mut y_new = vec![0.0; n];
    let mut stats = Stats::default();
    let mut t = t0;
    f(t, &y, &mut k[0]);
    stats.evaluations += 1;
    observe(t, &y);
    let mut h = (1e-6f64).min(opts.h_max);
    let mut next_stop = stops.iter().copied().filter(|&s| s > t0 && s < t_end);
    let mut target = next_stop.next().unwrap_or(t_end);
    while t < t_end {
        if stats.accepted + stats.rejected >= opts.max_steps {
            return Err(format!("too many steps ({}) at t = {t}", opts.max_steps));
        }
        let mut hh = h.min(opts.h_max);
        let lands = t + hh >= target;
        if lands {
            hh = target - t;
        }
        for s in 1..7 {
            for i in 0..n {
                let mut acc = y[i];
                for (j, kj) in k.iter().enumerate().take(s) {
                    acc += hh * A[s][j] * kj[i];
                }
                stage[i] = acc;
            }
            let (head, tail) = k.split_at_mut(s);
            let _ = head;
            f(t + C[s] * hh, &stage, &mut tail[0]);
            stats.evaluations += 1;
        }
        // Stage 7 was evaluated at the fifth-order solution (FSAL).
        y_new.copy_from_slice(&stage);
        let mut err = 0.0;
        for i in 0..n {
            let mut e = 0.0;
            for (j, kj) in k.iter().enumerate() {
                e += E[j] * kj[i];
            }
            e *= hh;
            let sc = opts.atol + opts.rtol * y[i].abs().max(y_new[i].abs());
            err += (e / sc) * (e / sc);
        }
        let err = (err / n as f64).sqrt();
        if !err.is_finite() {
            h = hh * 0.1;
            stats.rejected += 1;
            if h < 1e-14 * (1.0 + t.abs()) {
                return Err(format!("non-finite derivative near t = {t}"));
            }
            continue;
        }
        if err <= 1.0 {
            stats.accepted += 1;
            t = if lands { target } else { t + hh };
            std::mem::swap(&mut y, &mut y_new);
            let last = k.pop().expect("seven stages");
            k.insert(0, last);
            if lands {
                observe(t, &y);
                target = next_stop.next().unwrap_or(t_end);
            }
            let fac = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            // A step cut short to land on a stop does not shrink the next one.
            h = if lands { h.max(hh * fac) } else { hh * fac };
        } else {
            stats.rejected += 1;
            h = hh * (0.9 * err.powf(-0.2)).clamp(0.1, 1.0);
            if h < 1e-14 * (1.0 + t.abs()) {
                return Err(format!("step size collapsed at t = {t} (error {err})"));
            }
        }
    }
    Ok(stats)
}

/// One sampled run of a [`Model`]: states, outputs and the energy that went through
/// every bond (`integral e f dt`, integrated with the states).
#[derive(Clone, Debug, Default)]
pub struct Run {
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    pub y: Vec<Vec<f64>>,
    /// `bond_energy[i][b]`: energy through bond `b` from the start to `t[i]`.
    pub bond_energy: Vec<Vec<f64>>,
    pub stats: Stats,
}

/// Integrates `model` from `x0` on the grid `0, dt, 2 dt, ... t_end`, with the bond
/// energies as extra states (they take part in the error control).
pub fn simulate(
    model: &dyn Model,
    k: &[f64],
    x0: &[f64],
    t_end: f64,
    dt: f64,
    opts: Options,
) -> Result<Run, String> {
    let info = model.info();
    let n = info.states.len();
    let nb = info.bonds.len();
    let ny = info.outputs.len();
    let mut effort = vec![0.0; nb];
    let mut flow = vec![0.0; nb];
    let mut y0 = x0.to_vec();
    y0.resize(n + nb, 0.0);
    let steps = (t_end / dt).round() as usize;
    let stops: Vec<f64> = (1..steps).map(|i| i as f64 * dt).collect();
    let mut run = Run::default();
    let mut out = vec![0.0; ny];
    let stats = dopri5(
        |t, y, dy| {
            let (dx, de) = dy.split_at_mut(n);
            model.instrumented(t, &y[..n], k, dx, &mut effort, &mut flow);
            for b in 0..nb {
                de[b] = effort[b] * flow[b];
            }
        },
        0.0,
        &y0,
        t_end,
        &stops,
        opts,
        |t, y| {
            model.outputs(t, &y[..n], k, &mut out);
            run.t.push(t);
            run.x.push(y[..n].to_vec());
            run.y.push(out.clone());
            run.bond_energy.push(y[n..].to_vec());
        },
    )?;
    run.stats = stats;
    Ok(run)
}
