//! The FMI 2.0 C API (Model Exchange and Co-Simulation) over any [`Model`].
//!
//! A crate built as a `cdylib` calls [`export_fmi2!`] once with its model and whether
//! the activity outputs are wanted; the macro emits every `fmi2...` function of the
//! standard, each forwarding to the functions of this module. `bgc fmu` writes the
//! matching `modelDescription.xml`; both number the variables by [`Layout`].
//!
//! The signatures follow the FMI 2.0.x standard headers `fmi2FunctionTypes.h` and
//! `fmi2TypesPlatform.h` (the copies fmpy ships: `fmpy/c-code/fmi2FunctionTypes.h`):
//! `fmi2Component` is `void*`, `fmi2ValueReference` `unsigned int`, `fmi2Boolean`
//! `int`, `fmi2Status` and the other enums `int`-sized C enums.
//!
//! Guarantees:
//! - No panic crosses the C boundary: every entry point runs under `catch_unwind`; a
//!   panic becomes `fmi2Error` (or `fmi2Fatal` from instantiation: a null component)
//!   with the message sent to the environment's logger.
//! - Every function of the standard is exported. Those a bond-graph model without
//!   events, inputs, integers, booleans or strings has no use for return `fmi2Error`
//!   with a log message saying so (setting integers, booleans or strings; input
//!   derivatives).
//! - FMU states (`fmi2GetFMUstate` and the rest) save everything an instance computes
//!   with: time, states, parameter values, mode. Their serialized form (see
//!   [`STATE_FORMAT_VERSION`]) starts with a tag, the format's version and a hash of
//!   the GUID, and ends with a checksum; a buffer of another size, version or FMU, or
//!   a corrupt one, is refused with `fmi2Error` and a log message, never read past.
//! - Parameters may be set before initialisation and at any time after (tunable):
//!   each change re-runs [`Model::prepare`]; before initialisation it also recomputes
//!   the initial state (the model's `init` values, or its static equilibrium).
//! - Instances share nothing: two in one process give independent results.
//! - `fmi2GetDirectionalDerivative` of a derivative with respect to states is the
//!   exact Jacobian ([`Model::jacobian`], dual numbers) times the seed.
//!   Only the model's own derivatives and states take part: the rows of the activity
//!   states (`|e f|` is not differentiable everywhere) and of the outputs are refused
//!   with `fmi2Error` and a message.
//! - Co-Simulation: `fmi2DoStep` integrates over the communication step with
//!   [`crate::solve::simulate`] (BDF, exact Jacobian, relative tolerance from
//!   `fmi2SetupExperiment`, default 1e-6; absolute tolerance 1e-3 of it, bgc's default
//!   ratio), the bonds' activity and work inside the same error control.
//! - With activity, each bond `b` adds two states, `A_b` (`d/dt = |e_b f_b|`) and
//!   `W_b` (`d/dt = e_b f_b`), both outputs: in Model Exchange the environment
//!   integrates them, in Co-Simulation the step does.

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::model::{InitialCondition, Model};
use crate::solve::{simulate, Initial, Method, Output, SolveOptions};

pub type Fmi2Status = c_int;
pub const FMI2_OK: Fmi2Status = 0;
pub const FMI2_WARNING: Fmi2Status = 1;
pub const FMI2_DISCARD: Fmi2Status = 2;
pub const FMI2_ERROR: Fmi2Status = 3;
pub const FMI2_FATAL: Fmi2Status = 4;
pub const FMI2_PENDING: Fmi2Status = 5;

pub type Fmi2Boolean = c_int;
pub type Fmi2ValueReference = u32;
pub type Fmi2String = *const c_char;

/// `fmi2Type`.
pub const FMI2_MODEL_EXCHANGE: c_int = 0;
pub const FMI2_CO_SIMULATION: c_int = 1;

/// `fmi2StatusKind`.
pub const FMI2_DO_STEP_STATUS: c_int = 0;
pub const FMI2_PENDING_STATUS: c_int = 1;
pub const FMI2_LAST_SUCCESSFUL_TIME: c_int = 2;
pub const FMI2_TERMINATED: c_int = 3;

/// `fmi2CallbackLogger`: `(env, instanceName, status, category, message, ...)`.
pub type Fmi2CallbackLogger =
    unsafe extern "C" fn(*mut c_void, Fmi2String, Fmi2Status, Fmi2String, Fmi2String, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct Fmi2CallbackFunctions {
    pub logger: Option<Fmi2CallbackLogger>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    pub component_environment: *mut c_void,
}

/// `fmi2EventInfo`.
#[repr(C)]
pub struct Fmi2EventInfo {
    pub new_discrete_states_needed: Fmi2Boolean,
    pub terminate_simulation: Fmi2Boolean,
    pub nominals_of_continuous_states_changed: Fmi2Boolean,
    pub values_of_continuous_states_changed: Fmi2Boolean,
    pub next_event_time_defined: Fmi2Boolean,
    pub next_event_time: f64,
}

/// How the FMU numbers its real variables (value references), in this order:
/// parameters, states (the model's, then `A_b` and `W_b` of every bond with
/// activity), the states' derivatives in the same order, the model's outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    pub parameters: usize,
    /// The model's own states.
    pub model_states: usize,
    pub bonds: usize,
    pub activity: bool,
    pub outputs: usize,
}

/// What a value reference names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variable {
    Parameter(usize),
    /// Index into the FMU's state vector.
    State(usize),
    Derivative(usize),
    Output(usize),
}

impl Layout {
    pub fn of(model: &dyn Model, activity: bool) -> Layout {
        Layout::of_info(model.info(), activity)
    }
    /// The layout from the metadata alone (what `modelDescription.xml` is written from).
    pub fn of_info(info: &crate::ModelInfo, activity: bool) -> Layout {
        Layout {
            parameters: info.parameters.len(),
            model_states: info.states.len(),
            bonds: info.bonds.len(),
            activity,
            outputs: info.outputs.len(),
        }
    }
    /// The FMU's continuous states: the model's, then `A_b`, then `W_b`.
    pub fn states(&self) -> usize {
        self.model_states + if self.activity { 2 * self.bonds } else { 0 }
    }
    pub fn state_ref(&self, i: usize) -> u32 {
        (self.parameters + i) as u32
    }
    pub fn derivative_ref(&self, i: usize) -> u32 {
        (self.parameters + self.states() + i) as u32
    }
    pub fn output_ref(&self, i: usize) -> u32 {
        (self.parameters + 2 * self.states() + i) as u32
    }
    pub fn count(&self) -> usize {
        self.parameters + 2 * self.states() + self.outputs
    }
    pub fn variable(&self, vr: u32) -> Option<Variable> {
        let mut i = vr as usize;
        if i < self.parameters {
            return Some(Variable::Parameter(i));
        }
        i -= self.parameters;
        let ns = self.states();
        if i < ns {
            return Some(Variable::State(i));
        }
        i -= ns;
        if i < ns {
            return Some(Variable::Derivative(i));
        }
        i -= ns;
        (i < self.outputs).then_some(Variable::Output(i))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Instantiated,
    Initialization,
    /// Continuous-time (ME) or stepping (CS).
    Running,
    Terminated,
}

/// One instance: everything it computes with is its own.
pub struct Instance {
    model: &'static dyn Model,
    layout: Layout,
    /// This FMU's GUID: serialized states carry its hash.
    guid: String,
    name: CString,
    callbacks: Fmi2CallbackFunctions,
    co_simulation: bool,
    logging: bool,
    state: InstanceState,
    tolerance: f64,
    // Work buffers (no allocation per call).
    dx: Vec<f64>,
    effort: Vec<f64>,
    flow: Vec<f64>,
    y: Vec<f64>,
    jac: Vec<f64>,
}

/// What `fmi2GetFMUstate` saves.
#[derive(Clone, Debug)]
struct InstanceState {
    overrides: Vec<Option<f64>>,
    k: Vec<f64>,
    t: f64,
    x: Vec<f64>,
    mode: Mode,
}

/// The first bytes of a serialized FMU state.
const STATE_TAG: &[u8; 8] = b"bgc-fmu2";
/// The version of the serialized FMU state, after [`STATE_TAG`] (little-endian
/// `u32`). Version 1, every number little-endian: the GUID's FNV-1a hash (`u64`), the
/// parameter and state counts (`u64` each), the mode (`u8`: 0 instantiated, 1
/// initialisation, 2 running, 3 terminated), the time (`f64`), per parameter a flag
/// (`u8`, 1: set) and its value (`f64`), the states (`f64` each), and the FNV-1a hash
/// of everything before it (`u64`). The parameters' derived values are recomputed on
/// load, not stored.
pub const STATE_FORMAT_VERSION: u32 = 1;

/// 64-bit FNV-1a: the serialized state's checksum and GUID fingerprint (it detects
/// accidents, not forgeries, which a state from the environment need not resist).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

impl Mode {
    fn code(self) -> u8 {
        match self {
            Mode::Instantiated => 0,
            Mode::Initialization => 1,
            Mode::Running => 2,
            Mode::Terminated => 3,
        }
    }
    fn of_code(code: u8) -> Option<Mode> {
        [
            Mode::Instantiated,
            Mode::Initialization,
            Mode::Running,
            Mode::Terminated,
        ]
        .get(code as usize)
        .copied()
    }
}

impl InstanceState {
    /// The length of the serialized form of a state of `parameters` and `states`.
    fn serialized_len(parameters: usize, states: usize) -> usize {
        STATE_TAG.len() + 4 + 3 * 8 + 1 + 8 + 9 * parameters + 8 * states + 8
    }

    fn serialize(&self, guid: &str) -> Vec<u8> {
        let mut out = Vec::with_capacity(Self::serialized_len(self.overrides.len(), self.x.len()));
        out.extend_from_slice(STATE_TAG);
        out.extend_from_slice(&STATE_FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&fnv1a(guid.as_bytes()).to_le_bytes());
        out.extend_from_slice(&(self.overrides.len() as u64).to_le_bytes());
        out.extend_from_slice(&(self.x.len() as u64).to_le_bytes());
        out.push(self.mode.code());
        out.extend_from_slice(&self.t.to_le_bytes());
        for o in &self.overrides {
            out.push(u8::from(o.is_some()));
            out.extend_from_slice(&o.unwrap_or(0.0).to_le_bytes());
        }
        for x in &self.x {
            out.extend_from_slice(&x.to_le_bytes());
        }
        let sum = fnv1a(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }

    /// The state `bytes` hold, checked against this FMU (`guid`, `layout`); its
    /// parameters' derived values from `model`.
    fn deserialize(
        bytes: &[u8],
        guid: &str,
        layout: &Layout,
        model: &dyn Model,
    ) -> Result<InstanceState, String> {
        let (np, ns) = (layout.parameters, layout.states());
        let expected = Self::serialized_len(np, ns);
        let header = STATE_TAG.len() + 4;
        if bytes.len() < header || &bytes[..STATE_TAG.len()] != STATE_TAG {
            return Err(format!(
                "the {} bytes given are not a serialized state of a bgc FMU",
                bytes.len()
            ));
        }
        let mut reader = Bytes(&bytes[STATE_TAG.len()..]);
        let version = u32::from_le_bytes(reader.array());
        if version != STATE_FORMAT_VERSION {
            return Err(format!(
                "the state is in format version {version}, and this FMU reads version {STATE_FORMAT_VERSION}: serialize it again with this FMU"
            ));
        }
        if bytes.len() != expected {
            return Err(format!(
                "the state has {} bytes, and a state of this FMU ({np} parameters, {ns} states) has {expected}",
                bytes.len()
            ));
        }
        let (body, sum) = bytes.split_at(expected - 8);
        if fnv1a(body) != u64::from_le_bytes(sum.try_into().expect("8 bytes")) {
            return Err("the state's checksum does not match: the bytes are corrupt".into());
        }
        if u64::from_le_bytes(reader.array()) != fnv1a(guid.as_bytes()) {
            return Err("the state was serialized by another FMU (its GUID differs)".into());
        }
        let (saved_np, saved_ns) = (
            u64::from_le_bytes(reader.array()),
            u64::from_le_bytes(reader.array()),
        );
        if (saved_np, saved_ns) != (np as u64, ns as u64) {
            return Err(format!(
                "the state has {saved_np} parameters and {saved_ns} states, this FMU {np} and {ns}"
            ));
        }
        let [code] = reader.array();
        let mode = Mode::of_code(code).ok_or_else(|| format!("unknown mode {code}"))?;
        let t = f64::from_le_bytes(reader.array());
        let mut overrides = Vec::with_capacity(np);
        for _ in 0..np {
            let [set] = reader.array();
            let value = f64::from_le_bytes(reader.array());
            overrides.push(match set {
                0 => None,
                1 => Some(value),
                other => return Err(format!("a parameter's flag is {other}, not 0 or 1")),
            });
        }
        let x = (0..ns)
            .map(|_| f64::from_le_bytes(reader.array()))
            .collect();
        Ok(InstanceState {
            k: model.prepare(&overrides),
            overrides,
            t,
            x,
            mode,
        })
    }
}

/// Reads fixed-size fields off the front of a buffer whose length was checked.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn array<const N: usize>(&mut self) -> [u8; N] {
        let (head, rest) = self.0.split_at(N);
        self.0 = rest;
        head.try_into().expect("split at N")
    }
}

impl Instance {
    fn log(&self, status: Fmi2Status, message: &str) {
        log_to(&self.callbacks, &self.name, status, message);
    }

    fn error(&self, message: &str) -> Fmi2Status {
        self.log(FMI2_ERROR, message);
        FMI2_ERROR
    }

    /// Re-runs `prepare` after a parameter change; before initialisation also the
    /// initial state.
    fn prepare(&mut self) -> Result<(), String> {
        self.state.k = self.model.prepare(&self.state.overrides);
        if matches!(self.state.mode, Mode::Instantiated | Mode::Initialization) {
            self.initial_state()?;
        }
        Ok(())
    }

    fn initial_state(&mut self) -> Result<(), String> {
        let initial = match self.model.info().initial_condition {
            InitialCondition::Given => Initial::Default,
            InitialCondition::Equilibrium => Initial::Equilibrium,
        };
        let x0 = crate::solve::initial_state(self.model, &self.state.k, &initial)
            .map_err(|e| format!("cannot compute the initial state: {e}"))?;
        let n = self.layout.model_states;
        self.state.x[..n].copy_from_slice(&x0);
        self.state.x[n..].fill(0.0);
        Ok(())
    }

    /// The derivatives of all the FMU's states at the current point, into `self.dx`.
    fn derivatives(&mut self) {
        let n = self.layout.model_states;
        let s = &self.state;
        if self.layout.activity {
            self.model.instrumented(
                s.t,
                &s.x[..n],
                &s.k,
                &mut self.dx[..n],
                &mut self.effort,
                &mut self.flow,
            );
            let nb = self.layout.bonds;
            for b in 0..nb {
                let p = self.effort[b] * self.flow[b];
                self.dx[n + b] = p.abs();
                self.dx[n + nb + b] = p;
            }
        } else {
            self.model
                .derivatives(s.t, &s.x[..n], &s.k, &mut self.dx[..n]);
        }
    }

    fn outputs(&mut self) {
        let n = self.layout.model_states;
        let s = &self.state;
        self.model.outputs(s.t, &s.x[..n], &s.k, &mut self.y);
    }

    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Fmi2Status {
        if self.state.mode == Mode::Instantiated {
            return self.error("fmi2GetReal: call fmi2EnterInitializationMode first");
        }
        self.derivatives();
        self.outputs();
        for (vr, value) in vrs.iter().zip(values.iter_mut()) {
            *value = match self.layout.variable(*vr) {
                Some(Variable::Parameter(i)) => self.state.k[i],
                Some(Variable::State(i)) => self.state.x[i],
                Some(Variable::Derivative(i)) => self.dx[i],
                Some(Variable::Output(i)) => self.y[i],
                None => {
                    return self.error(&format!(
                        "fmi2GetReal: no variable has value reference {vr}"
                    ))
                }
            };
        }
        FMI2_OK
    }

    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Fmi2Status {
        let mut changed = false;
        for (vr, value) in vrs.iter().zip(values) {
            match self.layout.variable(*vr) {
                Some(Variable::Parameter(i)) => {
                    self.state.overrides[i] = Some(*value);
                    changed = true;
                }
                Some(Variable::State(i))
                    if self.state.mode == Mode::Running && !self.co_simulation =>
                {
                    self.state.x[i] = *value;
                }
                Some(_) => {
                    let name = self.variable_name(*vr);
                    return self.error(&format!(
                        "fmi2SetReal: `{name}` (value reference {vr}) is computed by the model \
                         and cannot be set; only parameters can"
                    ));
                }
                None => {
                    return self.error(&format!(
                        "fmi2SetReal: no variable has value reference {vr}"
                    ))
                }
            }
        }
        if changed {
            if let Err(e) = self.prepare() {
                return self.error(&e);
            }
        }
        FMI2_OK
    }

    fn variable_name(&self, vr: u32) -> String {
        let info = self.model.info();
        let n = self.layout.model_states;
        let nb = self.layout.bonds;
        let state_name = |i: usize| {
            if i < n {
                info.states[i].name.clone()
            } else if i < n + nb {
                format!("activity.{}", info.bonds[i - n].name)
            } else {
                format!("work.{}", info.bonds[i - n - nb].name)
            }
        };
        match self.layout.variable(vr) {
            Some(Variable::Parameter(i)) => info.parameters[i].name.clone(),
            Some(Variable::State(i)) => state_name(i),
            Some(Variable::Derivative(i)) => format!("der({})", state_name(i)),
            Some(Variable::Output(i)) => info.outputs[i].clone(),
            None => format!("#{vr}"),
        }
    }

    fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        result: &mut [f64],
    ) -> Fmi2Status {
        let n = self.layout.model_states;
        let mut rows = Vec::with_capacity(unknowns.len());
        for vr in unknowns {
            match self.layout.variable(*vr) {
                Some(Variable::Derivative(i)) if i < n => rows.push(i),
                _ => {
                    let name = self.variable_name(*vr);
                    return self.error(&format!(
                        "fmi2GetDirectionalDerivative: only the derivatives of the model's states \
                         are provided as unknowns, not `{name}`"
                    ));
                }
            }
        }
        let mut columns = Vec::with_capacity(knowns.len());
        for vr in knowns {
            match self.layout.variable(*vr) {
                Some(Variable::State(j)) if j < n => columns.push(j),
                _ => {
                    let name = self.variable_name(*vr);
                    return self.error(&format!(
                        "fmi2GetDirectionalDerivative: the knowns must be the model's states, not `{name}`"
                    ));
                }
            }
        }
        let s = &self.state;
        self.model.jacobian(s.t, &s.x[..n], &s.k, &mut self.jac);
        for (r, out) in rows.iter().zip(result.iter_mut()) {
            *out = columns
                .iter()
                .zip(seed)
                .map(|(c, v)| self.jac[r * n + c] * v)
                .sum();
        }
        FMI2_OK
    }

    /// Integrates from the current time over `h` with the runtime's solver.
    fn do_step(&mut self, t: f64, h: f64) -> Fmi2Status {
        if self.state.mode != Mode::Running {
            return self.error("fmi2DoStep: call fmi2ExitInitializationMode first");
        }
        if !(h > 0.0 && h.is_finite()) {
            return self.error(&format!(
                "fmi2DoStep: the step size must be positive, got {h}"
            ));
        }
        if (t - self.state.t).abs() > 1e-9 * self.state.t.abs().max(1.0) {
            return self.error(&format!(
                "fmi2DoStep: the communication point {t} is not the FMU's time {}",
                self.state.t
            ));
        }
        let n = self.layout.model_states;
        let shifted = Shifted {
            model: self.model,
            t0: self.state.t,
        };
        let options = SolveOptions {
            method: Method::Bdf,
            rtol: self.tolerance,
            atol: self.tolerance * 1e-3,
            t_end: h,
            output: Output::Grid(h),
            initial: Initial::Given(self.state.x[..n].to_vec()),
            ..SolveOptions::default()
        };
        let run = match simulate(&shifted, &self.state.k, &options) {
            Ok(run) => run,
            Err(e) => return self.error(&format!("fmi2DoStep: {e}")),
        };
        if let Some(failure) = &run.failure {
            return self.error(&format!(
                "fmi2DoStep from t = {t}: {failure}",
                failure = Failure(failure, t)
            ));
        }
        let Some(x) = run.states.last() else {
            return self.error("fmi2DoStep: the solver returned no state");
        };
        self.state.x[..n].copy_from_slice(x);
        if self.layout.activity {
            let nb = self.layout.bonds;
            for b in 0..nb {
                self.state.x[n + b] += run.measurement.activity[b];
                self.state.x[n + nb + b] += run.measurement.work[b];
            }
        }
        self.state.t = t + h;
        FMI2_OK
    }
}

/// A solver failure with its time on the FMU's clock.
struct Failure<'a>(&'a crate::solve::Failure, f64);

impl std::fmt::Display for Failure<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "failed at t = {}: {}",
            self.1 + self.0.time,
            self.0.message
        )?;
        if let Some(name) = &self.0.state_name {
            write!(f, " (state `{name}`)")?;
        }
        Ok(())
    }
}

/// The model on a clock started at `t0`, so that a step starting at `t0` is a run from
/// zero for [`simulate`].
struct Shifted {
    model: &'static dyn Model,
    t0: f64,
}

impl Model for Shifted {
    fn info(&self) -> &crate::ModelInfo {
        self.model.info()
    }
    fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
        self.model.prepare(overrides)
    }
    fn initial_state(&self, k: &[f64], x0: &mut [f64]) {
        self.model.initial_state(k, x0)
    }
    fn derivatives(&self, t: f64, x: &[f64], k: &[f64], dx: &mut [f64]) {
        self.model.derivatives(self.t0 + t, x, k, dx)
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
        self.model.instrumented(self.t0 + t, x, k, dx, effort, flow)
    }
    fn outputs(&self, t: f64, x: &[f64], k: &[f64], y: &mut [f64]) {
        self.model.outputs(self.t0 + t, x, k, y)
    }
    fn jacobian(&self, t: f64, x: &[f64], k: &[f64], jac: &mut [f64]) {
        self.model.jacobian(self.t0 + t, x, k, jac)
    }
    fn stored_energy(&self, x: &[f64], k: &[f64], energy: &mut [f64]) {
        self.model.stored_energy(x, k, energy)
    }
}

fn log_to(callbacks: &Fmi2CallbackFunctions, name: &CStr, status: Fmi2Status, message: &str) {
    let Some(logger) = callbacks.logger else {
        return;
    };
    let category: &CStr = match status {
        FMI2_OK => c"logAll",
        FMI2_WARNING => c"logStatusWarning",
        FMI2_DISCARD => c"logStatusDiscard",
        FMI2_ERROR => c"logStatusError",
        FMI2_FATAL => c"logStatusFatal",
        _ => c"logAll",
    };
    // The message is an argument of `%s`, never a format of its own.
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    // SAFETY: the environment gave this logger for this use; every string is a valid
    // NUL-terminated C string that outlives the call.
    unsafe {
        logger(
            callbacks.component_environment,
            name.as_ptr(),
            status,
            category.as_ptr(),
            c"%s".as_ptr(),
            text.as_ptr(),
        )
    };
}

fn panic_message(panic: Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown".into())
}

/// Runs `f` on the instance behind `c`, catching any panic.
///
/// # Safety
/// `c` is null or a component returned by [`instantiate`] and not yet freed.
pub unsafe fn with_instance(
    c: *mut c_void,
    function: &str,
    f: impl FnOnce(&mut Instance) -> Fmi2Status,
) -> Fmi2Status {
    if c.is_null() {
        return FMI2_ERROR;
    }
    // SAFETY: by the caller's contract `c` is a live `Box<Instance>`.
    let instance = unsafe { &mut *(c as *mut Instance) };
    let callbacks = instance.callbacks;
    let name = instance.name.clone();
    match catch_unwind(AssertUnwindSafe(|| f(instance))) {
        Ok(status) => status,
        Err(panic) => {
            log_to(
                &callbacks,
                &name,
                FMI2_ERROR,
                &format!("{function}: internal error: {}", panic_message(panic)),
            );
            FMI2_ERROR
        }
    }
}

/// A slice from a C array, empty for a null pointer or zero length.
///
/// # Safety
/// Non-null `p` points at `n` valid values.
pub unsafe fn slice<'a, T>(p: *const T, n: usize) -> &'a [T] {
    if p.is_null() || n == 0 {
        &[]
    } else {
        // SAFETY: by the caller's contract.
        unsafe { std::slice::from_raw_parts(p, n) }
    }
}

/// # Safety
/// Non-null `p` points at `n` writable values.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> &'a mut [T] {
    if p.is_null() || n == 0 {
        &mut []
    } else {
        // SAFETY: by the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(p, n) }
    }
}

/// The C string at `p`, lossily (empty for null).
///
/// # Safety
/// Non-null `p` is a NUL-terminated string.
pub unsafe fn string(p: Fmi2String) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: by the caller's contract.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

#[allow(clippy::too_many_arguments)]
/// `fmi2Instantiate`: a new instance of `model`, or null (after a logged message)
/// when the kind or the GUID do not match this FMU.
///
/// # Safety
/// The pointers are null or valid as the standard requires.
pub unsafe fn instantiate(
    model: &'static dyn Model,
    activity: bool,
    guid: &str,
    name: Fmi2String,
    kind: c_int,
    fmu_guid: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    logging: Fmi2Boolean,
) -> *mut c_void {
    if functions.is_null() {
        return std::ptr::null_mut();
    }
    // SAFETY: non-null, as the standard requires a valid struct.
    let callbacks = unsafe { *functions };
    // SAFETY: C strings by the standard's contract.
    let (name, fmu_guid) = unsafe { (string(name), string(fmu_guid)) };
    let name = CString::new(name).unwrap_or_default();
    let result = catch_unwind(AssertUnwindSafe(|| {
        if fmu_guid != guid {
            return Err(format!(
                "fmi2Instantiate: the GUID `{fmu_guid}` is not this FMU's `{guid}`: the \
                 modelDescription.xml and the binary are from different exports"
            ));
        }
        let co_simulation = match kind {
            FMI2_MODEL_EXCHANGE => false,
            FMI2_CO_SIMULATION => true,
            other => return Err(format!("fmi2Instantiate: unknown fmi2Type {other}")),
        };
        let layout = Layout::of(model, activity);
        let n = layout.states();
        let overrides = vec![None; layout.parameters];
        let mut instance = Instance {
            model,
            layout,
            guid: guid.to_string(),
            name: name.clone(),
            callbacks,
            co_simulation,
            logging: logging != 0,
            state: InstanceState {
                k: Vec::new(),
                overrides,
                t: 0.0,
                x: vec![0.0; n],
                mode: Mode::Instantiated,
            },
            tolerance: 1e-6,
            dx: vec![0.0; n],
            effort: vec![0.0; layout.bonds],
            flow: vec![0.0; layout.bonds],
            y: vec![0.0; layout.outputs],
            jac: vec![0.0; layout.model_states * layout.model_states],
        };
        instance.prepare()?;
        Ok(Box::into_raw(Box::new(instance)) as *mut c_void)
    }));
    let message = match result {
        Ok(Ok(c)) => return c,
        Ok(Err(message)) => message,
        Err(panic) => format!("fmi2Instantiate: internal error: {}", panic_message(panic)),
    };
    log_to(&callbacks, &name, FMI2_FATAL, &message);
    std::ptr::null_mut()
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` is null or a live component, not used afterwards.
pub unsafe fn free_instance(c: *mut c_void) {
    if !c.is_null() {
        // SAFETY: a `Box<Instance>` from `instantiate`, freed once.
        let instance = unsafe { Box::from_raw(c as *mut Instance) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(instance)));
    }
}

/// The calls that act on an instance, as closures for [`with_instance`].
pub mod calls {
    use super::*;

    pub fn setup_experiment(i: &mut Instance, tolerance: Option<f64>, start: f64) -> Fmi2Status {
        if i.state.mode != Mode::Instantiated {
            return i.error("fmi2SetupExperiment: only before fmi2EnterInitializationMode");
        }
        if let Some(tol) = tolerance {
            if !(tol > 0.0 && tol.is_finite()) {
                return i.error(&format!(
                    "fmi2SetupExperiment: the tolerance must be positive, got {tol}"
                ));
            }
            i.tolerance = tol;
        }
        i.state.t = start;
        FMI2_OK
    }

    pub fn enter_initialization(i: &mut Instance) -> Fmi2Status {
        if i.state.mode != Mode::Instantiated {
            return i.error("fmi2EnterInitializationMode: the instance is already initialised");
        }
        i.state.mode = Mode::Initialization;
        FMI2_OK
    }

    pub fn exit_initialization(i: &mut Instance) -> Fmi2Status {
        if i.state.mode != Mode::Initialization {
            return i.error("fmi2ExitInitializationMode: call fmi2EnterInitializationMode first");
        }
        i.state.mode = Mode::Running;
        FMI2_OK
    }

    pub fn terminate(i: &mut Instance) -> Fmi2Status {
        i.state.mode = Mode::Terminated;
        FMI2_OK
    }

    pub fn reset(i: &mut Instance) -> Fmi2Status {
        i.state.mode = Mode::Instantiated;
        i.state.t = 0.0;
        i.state.overrides.fill(None);
        i.tolerance = 1e-6;
        match i.prepare() {
            Ok(()) => FMI2_OK,
            Err(e) => i.error(&e),
        }
    }

    pub fn get_real(i: &mut Instance, vrs: &[u32], values: &mut [f64]) -> Fmi2Status {
        i.get_real(vrs, values)
    }

    pub fn set_real(i: &mut Instance, vrs: &[u32], values: &[f64]) -> Fmi2Status {
        i.set_real(vrs, values)
    }

    pub fn unsupported(i: &mut Instance, what: &str) -> Fmi2Status {
        i.error(&format!("{what} is not supported by this FMU"))
    }

    /// Integers, booleans and strings: the model has none, so only an empty request
    /// succeeds.
    pub fn no_such_type(i: &mut Instance, function: &str, count: usize) -> Fmi2Status {
        if count == 0 {
            FMI2_OK
        } else {
            i.error(&format!("{function}: this FMU has only real variables"))
        }
    }

    pub fn set_debug_logging(i: &mut Instance, on: bool) -> Fmi2Status {
        i.logging = on;
        FMI2_OK
    }

    fn model_exchange(i: &mut Instance, function: &str) -> Result<(), Fmi2Status> {
        if i.co_simulation {
            Err(i.error(&format!(
                "{function}: a Model Exchange call on a Co-Simulation instance"
            )))
        } else {
            Ok(())
        }
    }

    pub fn set_time(i: &mut Instance, t: f64) -> Fmi2Status {
        if let Err(s) = model_exchange(i, "fmi2SetTime") {
            return s;
        }
        i.state.t = t;
        FMI2_OK
    }

    pub fn set_states(i: &mut Instance, x: &[f64]) -> Fmi2Status {
        if let Err(s) = model_exchange(i, "fmi2SetContinuousStates") {
            return s;
        }
        if x.len() != i.state.x.len() {
            let n = i.state.x.len();
            return i.error(&format!(
                "fmi2SetContinuousStates: {} states given, the FMU has {n}",
                x.len()
            ));
        }
        i.state.x.copy_from_slice(x);
        FMI2_OK
    }

    pub fn get_states(i: &mut Instance, x: &mut [f64]) -> Fmi2Status {
        if x.len() != i.state.x.len() {
            let n = i.state.x.len();
            return i.error(&format!(
                "fmi2GetContinuousStates: {} states asked, the FMU has {n}",
                x.len()
            ));
        }
        x.copy_from_slice(&i.state.x);
        FMI2_OK
    }

    pub fn get_derivatives(i: &mut Instance, dx: &mut [f64]) -> Fmi2Status {
        if let Err(s) = model_exchange(i, "fmi2GetDerivatives") {
            return s;
        }
        if dx.len() != i.state.x.len() {
            let n = i.state.x.len();
            return i.error(&format!(
                "fmi2GetDerivatives: {} derivatives asked, the FMU has {n}",
                dx.len()
            ));
        }
        i.derivatives();
        dx.copy_from_slice(&i.dx);
        FMI2_OK
    }

    pub fn get_nominals(_: &mut Instance, nominal: &mut [f64]) -> Fmi2Status {
        nominal.fill(1.0);
        FMI2_OK
    }

    pub fn get_event_indicators(i: &mut Instance, count: usize) -> Fmi2Status {
        if count == 0 {
            FMI2_OK
        } else {
            i.error("fmi2GetEventIndicators: this FMU has no event indicators")
        }
    }

    pub fn new_discrete_states(i: &mut Instance, info: &mut Fmi2EventInfo) -> Fmi2Status {
        let _ = i;
        info.new_discrete_states_needed = 0;
        info.terminate_simulation = 0;
        info.nominals_of_continuous_states_changed = 0;
        info.values_of_continuous_states_changed = 0;
        info.next_event_time_defined = 0;
        info.next_event_time = 0.0;
        FMI2_OK
    }

    pub fn directional_derivative(
        i: &mut Instance,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        result: &mut [f64],
    ) -> Fmi2Status {
        i.directional_derivative(unknowns, knowns, seed, result)
    }

    pub fn do_step(i: &mut Instance, t: f64, h: f64) -> Fmi2Status {
        if !i.co_simulation {
            return i.error("fmi2DoStep: a Co-Simulation call on a Model Exchange instance");
        }
        i.do_step(t, h)
    }

    pub fn real_status(i: &mut Instance, kind: c_int, value: &mut f64) -> Fmi2Status {
        if kind == FMI2_LAST_SUCCESSFUL_TIME {
            *value = i.state.t;
            FMI2_OK
        } else {
            i.error("fmi2GetRealStatus: only fmi2LastSuccessfulTime is provided")
        }
    }

    pub fn boolean_status(i: &mut Instance, kind: c_int, value: &mut Fmi2Boolean) -> Fmi2Status {
        if kind == FMI2_TERMINATED {
            *value = 0;
            FMI2_OK
        } else {
            i.error("fmi2GetBooleanStatus: only fmi2Terminated is provided")
        }
    }

    pub fn status(i: &mut Instance, kind: c_int, value: &mut Fmi2Status) -> Fmi2Status {
        if kind == FMI2_DO_STEP_STATUS {
            *value = FMI2_OK;
            FMI2_OK
        } else {
            i.error("fmi2GetStatus: steps complete synchronously; there is no pending status")
        }
    }

    /// A copy of everything the instance computes with, as an opaque pointer.
    pub fn get_state(i: &mut Instance, state: &mut *mut c_void) -> Fmi2Status {
        store(i.state.clone(), state);
        FMI2_OK
    }

    pub fn set_state(i: &mut Instance, state: *mut c_void) -> Fmi2Status {
        if state.is_null() {
            return i.error("fmi2SetFMUstate: a null state");
        }
        // SAFETY: made by `get_state` of this FMU.
        let saved = unsafe { &*(state as *const InstanceState) };
        if saved.x.len() != i.state.x.len() || saved.overrides.len() != i.state.overrides.len() {
            return i.error("fmi2SetFMUstate: the state is of another FMU");
        }
        i.state = saved.clone();
        FMI2_OK
    }

    /// # Safety
    /// Non-null `state` was made by [`get_state`] or [`deserialize_state`] of this FMU.
    unsafe fn saved<'a>(state: *mut c_void) -> Option<&'a InstanceState> {
        // SAFETY: by the caller's contract.
        (!state.is_null()).then(|| unsafe { &*(state as *const InstanceState) })
    }

    /// Stores `saved` at `*state`: a new FMU state, or over the one the environment
    /// handed back for reuse.
    fn store(saved: InstanceState, state: &mut *mut c_void) {
        if state.is_null() {
            *state = Box::into_raw(Box::new(saved)) as *mut c_void;
        } else {
            // SAFETY: a non-null state was made by this module (the standard lets the
            // environment hand one back to be overwritten).
            unsafe { *(*state as *mut InstanceState) = saved };
        }
    }

    /// # Safety
    /// Non-null `state` is a state of this FMU (the standard's contract).
    pub unsafe fn serialized_state_size(
        i: &mut Instance,
        state: *mut c_void,
        size: &mut usize,
    ) -> Fmi2Status {
        // SAFETY: by the caller's contract.
        let Some(saved) = (unsafe { saved(state) }) else {
            return i.error("fmi2SerializedFMUstateSize: a null state");
        };
        *size = InstanceState::serialized_len(saved.overrides.len(), saved.x.len());
        FMI2_OK
    }

    /// # Safety
    /// Non-null `state` is a state of this FMU (the standard's contract).
    pub unsafe fn serialize_state(
        i: &mut Instance,
        state: *mut c_void,
        bytes: &mut [u8],
    ) -> Fmi2Status {
        // SAFETY: by the caller's contract.
        let Some(saved) = (unsafe { saved(state) }) else {
            return i.error("fmi2SerializeFMUstate: a null state");
        };
        let serialized = saved.serialize(&i.guid);
        if bytes.len() < serialized.len() {
            return i.error(&format!(
                "fmi2SerializeFMUstate: the buffer has {} bytes, the state needs {} (fmi2SerializedFMUstateSize)",
                bytes.len(),
                serialized.len()
            ));
        }
        bytes[..serialized.len()].copy_from_slice(&serialized);
        FMI2_OK
    }

    pub fn deserialize_state(
        i: &mut Instance,
        bytes: &[u8],
        state: &mut *mut c_void,
    ) -> Fmi2Status {
        match InstanceState::deserialize(bytes, &i.guid, &i.layout, i.model) {
            Ok(saved) => {
                store(saved, state);
                FMI2_OK
            }
            Err(e) => i.error(&format!("fmi2DeSerializeFMUstate: {e}")),
        }
    }

    pub fn free_state(i: &mut Instance, state: &mut *mut c_void) -> Fmi2Status {
        let _ = i;
        if !state.is_null() {
            // SAFETY: made by `get_state`, freed once (then nulled).
            drop(unsafe { Box::from_raw(*state as *mut InstanceState) });
            *state = std::ptr::null_mut();
        }
        FMI2_OK
    }
}

/// Emits the FMI 2.0 C API of one model: `export_fmi2!(MODEL, ACTIVITY, GUID)`, with
/// `MODEL` a `static` implementing [`Model`], `ACTIVITY` whether every bond's activity
/// and work are states and outputs, `GUID` the string of the `modelDescription.xml`.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:path, $activity:expr, $guid:expr) => {
        mod fmi2_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc)]
            use std::ffi::{c_char, c_int, c_void};
            use $crate::fmi::{
                calls, slice, slice_mut, with_instance, Fmi2Boolean, Fmi2CallbackFunctions,
                Fmi2EventInfo, Fmi2Status, Fmi2String, FMI2_ERROR,
            };

            type C = *mut c_void;
            type Vr = u32;

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                c"default".as_ptr()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                c"2.0".as_ptr()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: C,
                on: Fmi2Boolean,
                _n: usize,
                _categories: *const Fmi2String,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2SetDebugLogging", |i| {
                        calls::set_debug_logging(i, on != 0)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: Fmi2String,
                kind: c_int,
                guid: Fmi2String,
                _resources: Fmi2String,
                functions: *const Fmi2CallbackFunctions,
                _visible: Fmi2Boolean,
                logging: Fmi2Boolean,
            ) -> C {
                unsafe {
                    $crate::fmi::instantiate(
                        &$model, $activity, $guid, name, kind, guid, functions, logging,
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: C) {
                unsafe { $crate::fmi::free_instance(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: C,
                tolerance_defined: Fmi2Boolean,
                tolerance: f64,
                start: f64,
                _stop_defined: Fmi2Boolean,
                _stop: f64,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2SetupExperiment", |i| {
                        calls::setup_experiment(
                            i,
                            (tolerance_defined != 0).then_some(tolerance),
                            start,
                        )
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: C) -> Fmi2Status {
                unsafe {
                    with_instance(
                        c,
                        "fmi2EnterInitializationMode",
                        calls::enter_initialization,
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: C) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2ExitInitializationMode", calls::exit_initialization)
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: C) -> Fmi2Status {
                unsafe { with_instance(c, "fmi2Terminate", calls::terminate) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: C) -> Fmi2Status {
                unsafe { with_instance(c, "fmi2Reset", calls::reset) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: C,
                vr: *const Vr,
                n: usize,
                value: *mut f64,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetReal", |i| {
                        calls::get_real(i, slice(vr, n), slice_mut(value, n))
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: C,
                _vr: *const Vr,
                n: usize,
                _value: *mut c_int,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetInteger", |i| {
                        calls::no_such_type(i, "fmi2GetInteger", n)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: C,
                _vr: *const Vr,
                n: usize,
                _value: *mut Fmi2Boolean,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetBoolean", |i| {
                        calls::no_such_type(i, "fmi2GetBoolean", n)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: C,
                _vr: *const Vr,
                n: usize,
                _value: *mut Fmi2String,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetString", |i| {
                        calls::no_such_type(i, "fmi2GetString", n)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: C,
                vr: *const Vr,
                n: usize,
                value: *const f64,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2SetReal", |i| {
                        calls::set_real(i, slice(vr, n), slice(value, n))
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: C,
                _vr: *const Vr,
                n: usize,
                _value: *const c_int,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2SetInteger", |i| {
                        calls::no_such_type(i, "fmi2SetInteger", n)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: C,
                _vr: *const Vr,
                n: usize,
                _value: *const Fmi2Boolean,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2SetBoolean", |i| {
                        calls::no_such_type(i, "fmi2SetBoolean", n)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: C,
                _vr: *const Vr,
                n: usize,
                _value: *const Fmi2String,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2SetString", |i| {
                        calls::no_such_type(i, "fmi2SetString", n)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: C, state: *mut *mut c_void) -> Fmi2Status {
                if state.is_null() {
                    return FMI2_ERROR;
                }
                unsafe { with_instance(c, "fmi2GetFMUstate", |i| calls::get_state(i, &mut *state)) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: C, state: *mut c_void) -> Fmi2Status {
                unsafe { with_instance(c, "fmi2SetFMUstate", |i| calls::set_state(i, state)) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: C, state: *mut *mut c_void) -> Fmi2Status {
                if state.is_null() {
                    return FMI2_ERROR;
                }
                unsafe {
                    with_instance(c, "fmi2FreeFMUstate", |i| calls::free_state(i, &mut *state))
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: C,
                state: *mut c_void,
                size: *mut usize,
            ) -> Fmi2Status {
                if size.is_null() {
                    return FMI2_ERROR;
                }
                unsafe {
                    with_instance(c, "fmi2SerializedFMUstateSize", |i| unsafe {
                        calls::serialized_state_size(i, state, &mut *size)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: C,
                state: *mut c_void,
                bytes: *mut c_char,
                size: usize,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2SerializeFMUstate", |i| unsafe {
                        calls::serialize_state(i, state, slice_mut(bytes as *mut u8, size))
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: C,
                bytes: *const c_char,
                size: usize,
                state: *mut *mut c_void,
            ) -> Fmi2Status {
                if state.is_null() {
                    return FMI2_ERROR;
                }
                unsafe {
                    with_instance(c, "fmi2DeSerializeFMUstate", |i| {
                        calls::deserialize_state(i, slice(bytes as *const u8, size), &mut *state)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: C,
                unknown: *const Vr,
                n_unknown: usize,
                known: *const Vr,
                n_known: usize,
                dv_known: *const f64,
                dv_unknown: *mut f64,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetDirectionalDerivative", |i| {
                        calls::directional_derivative(
                            i,
                            slice(unknown, n_unknown),
                            slice(known, n_known),
                            slice(dv_known, n_known),
                            slice_mut(dv_unknown, n_unknown),
                        )
                    })
                }
            }
            // Model Exchange.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterEventMode(c: C) -> Fmi2Status {
                unsafe { with_instance(c, "fmi2EnterEventMode", |_| $crate::fmi::FMI2_OK) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2NewDiscreteStates(
                c: C,
                info: *mut Fmi2EventInfo,
            ) -> Fmi2Status {
                if info.is_null() {
                    return FMI2_ERROR;
                }
                unsafe {
                    with_instance(c, "fmi2NewDiscreteStates", |i| {
                        calls::new_discrete_states(i, &mut *info)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: C) -> Fmi2Status {
                unsafe { with_instance(c, "fmi2EnterContinuousTimeMode", |_| $crate::fmi::FMI2_OK) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
                c: C,
                _no_prior: Fmi2Boolean,
                enter_event: *mut Fmi2Boolean,
                terminate: *mut Fmi2Boolean,
            ) -> Fmi2Status {
                if !enter_event.is_null() {
                    unsafe { *enter_event = 0 };
                }
                if !terminate.is_null() {
                    unsafe { *terminate = 0 };
                }
                unsafe { with_instance(c, "fmi2CompletedIntegratorStep", |_| $crate::fmi::FMI2_OK) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetTime(c: C, t: f64) -> Fmi2Status {
                unsafe { with_instance(c, "fmi2SetTime", |i| calls::set_time(i, t)) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetContinuousStates(
                c: C,
                x: *const f64,
                n: usize,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2SetContinuousStates", |i| {
                        calls::set_states(i, slice(x, n))
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDerivatives(
                c: C,
                dx: *mut f64,
                n: usize,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetDerivatives", |i| {
                        calls::get_derivatives(i, slice_mut(dx, n))
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetEventIndicators(
                c: C,
                _z: *mut f64,
                n: usize,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetEventIndicators", |i| {
                        calls::get_event_indicators(i, n)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetContinuousStates(
                c: C,
                x: *mut f64,
                n: usize,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetContinuousStates", |i| {
                        calls::get_states(i, slice_mut(x, n))
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
                c: C,
                x: *mut f64,
                n: usize,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetNominalsOfContinuousStates", |i| {
                        calls::get_nominals(i, slice_mut(x, n))
                    })
                }
            }
            // Co-Simulation.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: C,
                _vr: *const Vr,
                _n: usize,
                _order: *const c_int,
                _value: *const f64,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2SetRealInputDerivatives", |i| {
                        calls::unsupported(i, "fmi2SetRealInputDerivatives (the FMU has no inputs)")
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: C,
                _vr: *const Vr,
                _n: usize,
                _order: *const c_int,
                _value: *mut f64,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetRealOutputDerivatives", |i| {
                        calls::unsupported(i, "fmi2GetRealOutputDerivatives")
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: C,
                t: f64,
                h: f64,
                _no_prior: Fmi2Boolean,
            ) -> Fmi2Status {
                unsafe { with_instance(c, "fmi2DoStep", |i| calls::do_step(i, t, h)) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: C) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2CancelStep", |i| {
                        calls::unsupported(i, "fmi2CancelStep (steps complete synchronously)")
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: C,
                kind: c_int,
                value: *mut Fmi2Status,
            ) -> Fmi2Status {
                if value.is_null() {
                    return FMI2_ERROR;
                }
                unsafe {
                    with_instance(c, "fmi2GetStatus", |i| calls::status(i, kind, &mut *value))
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: C,
                kind: c_int,
                value: *mut f64,
            ) -> Fmi2Status {
                if value.is_null() {
                    return FMI2_ERROR;
                }
                unsafe {
                    with_instance(c, "fmi2GetRealStatus", |i| {
                        calls::real_status(i, kind, &mut *value)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: C,
                _kind: c_int,
                _value: *mut c_int,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetIntegerStatus", |i| {
                        calls::unsupported(i, "fmi2GetIntegerStatus")
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: C,
                kind: c_int,
                value: *mut Fmi2Boolean,
            ) -> Fmi2Status {
                if value.is_null() {
                    return FMI2_ERROR;
                }
                unsafe {
                    with_instance(c, "fmi2GetBooleanStatus", |i| {
                        calls::boolean_status(i, kind, &mut *value)
                    })
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: C,
                _kind: c_int,
                _value: *mut Fmi2String,
            ) -> Fmi2Status {
                unsafe {
                    with_instance(c, "fmi2GetStringStatus", |i| {
                        calls::unsupported(i, "fmi2GetStringStatus")
                    })
                }
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ModelInfo, ParameterInfo};

    /// Two parameters, whose derived values are the second doubled: enough to see
    /// that a loaded state recomputes them.
    struct Two {
        info: ModelInfo,
    }

    impl Model for Two {
        fn info(&self) -> &ModelInfo {
            &self.info
        }
        fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
            let a = overrides[0].unwrap_or(1.0);
            let b = overrides[1].unwrap_or(2.0);
            vec![a, 2.0 * b]
        }
        fn initial_state(&self, _k: &[f64], x0: &mut [f64]) {
            x0.fill(0.0);
        }
        fn derivatives(&self, _t: f64, _x: &[f64], _k: &[f64], dx: &mut [f64]) {
            dx.fill(0.0);
        }
        fn instrumented(
            &self,
            _t: f64,
            _x: &[f64],
            _k: &[f64],
            dx: &mut [f64],
            _e: &mut [f64],
            _f: &mut [f64],
        ) {
            dx.fill(0.0);
        }
        fn outputs(&self, _t: f64, _x: &[f64], _k: &[f64], _y: &mut [f64]) {}
        fn jacobian(&self, _t: f64, _x: &[f64], _k: &[f64], jac: &mut [f64]) {
            jac.fill(0.0);
        }
        fn stored_energy(&self, _x: &[f64], _k: &[f64], energy: &mut [f64]) {
            energy.fill(0.0);
        }
    }

    fn two() -> Two {
        let param = |name: &str, default| ParameterInfo {
            name: name.into(),
            default,
            unit: None,
        };
        let state = |name: &str| crate::StateInfo {
            name: name.into(),
            kind: crate::StateKind::Displacement,
            element: None,
        };
        Two {
            info: ModelInfo {
                parameters: vec![param("a", 1.0), param("b", 2.0)],
                states: vec![state("x"), state("y"), state("z")],
                ..ModelInfo::default()
            },
        }
    }

    fn saved() -> InstanceState {
        InstanceState {
            overrides: vec![None, Some(-3.5)],
            k: vec![1.0, -7.0],
            t: 0.25,
            x: vec![1.0, f64::MIN_POSITIVE, -1e300],
            mode: Mode::Running,
        }
    }

    #[test]
    fn a_serialized_state_loads_back_with_its_derived_values_recomputed() {
        let model = two();
        let layout = Layout::of(&model, false);
        let bytes = saved().serialize("{guid}");
        assert_eq!(bytes.len(), InstanceState::serialized_len(2, 3));
        let back = InstanceState::deserialize(&bytes, "{guid}", &layout, &model).unwrap();
        let s = saved();
        assert_eq!(back.overrides, s.overrides);
        assert_eq!(back.k, model.prepare(&s.overrides));
        assert_eq!((back.t, &back.x, back.mode), (s.t, &s.x, s.mode));
    }

    #[test]
    fn every_truncation_corruption_other_version_and_other_fmu_is_refused() {
        let model = two();
        let layout = Layout::of(&model, false);
        let bytes = saved().serialize("{guid}");
        let load = |b: &[u8]| InstanceState::deserialize(b, "{guid}", &layout, &model);
        for n in 0..bytes.len() {
            assert!(load(&bytes[..n]).is_err(), "{n} bytes");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(load(&longer).unwrap_err().contains("bytes"));
        for i in 0..bytes.len() {
            for bit in 0..8 {
                let mut flipped = bytes.clone();
                flipped[i] ^= 1 << bit;
                assert!(load(&flipped).is_err(), "byte {i} bit {bit}");
            }
        }
        let mut later = bytes.clone();
        later[STATE_TAG.len()..STATE_TAG.len() + 4].copy_from_slice(&2u32.to_le_bytes());
        assert!(load(&later).unwrap_err().contains("version 2"));
        let other = InstanceState::deserialize(&bytes, "{other}", &layout, &model);
        assert!(other.unwrap_err().contains("another FMU"));
        let bigger = Layout {
            model_states: 4,
            ..layout
        };
        assert!(InstanceState::deserialize(&bytes, "{guid}", &bigger, &model).is_err());
    }
}
