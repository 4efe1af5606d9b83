//! One point of a sweep: parameters set through [`Model::prepare`], one run, the
//! activity analysis, the metrics.
//!
//! A point is exactly the run `activity --set ...` makes with the same options (the
//! same end time, output grid, step bound, window and initial state, through
//! [`crate::cli::with_model_defaults`] and [`crate::cli::solve_options`]), so a sweep
//! point and a single `activity` call report the same numbers.
//!
//! Guarantees: [`Evaluator::evaluate`] never panics and never stops the sweep: a run
//! that fails, a panic in model code, or a non-finite metric comes back as a
//! [`PointResult`] with an error message and no verdicts.

use std::panic::{catch_unwind, AssertUnwindSafe};

use serde::{Deserialize, Serialize};

use crate::activity::{analyze, AnalysisOptions};
use crate::cli::{solve_options, with_model_defaults, RunArgs, DEFAULT_END_TIME};
use crate::model::{Model, ModelInfo};
use crate::solve::{simulate, Simulation};
use crate::suggest::closest;

/// What a metric computes from one output's samples over the run `[0, t_end]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MetricKind {
    /// `max |y|` over the samples.
    MaxAbs,
    /// `sqrt(integral y^2 dt / (t_last - t_first))`, trapezoid rule on the samples.
    Rms,
    /// `y` at the last sample (`t_end`, or where a run stopped).
    Final,
    /// The residual sum `integral_0^T |y - y_ref| dt` against the reference model at
    /// the same point ([`crate::cli::compare::run_pair`], under error control).
    Rs,
    /// `rs / integral_0^T |y| dt`.
    RsNormalised,
}

impl MetricKind {
    pub fn name(self) -> &'static str {
        match self {
            MetricKind::MaxAbs => "max_abs",
            MetricKind::Rms => "rms",
            MetricKind::Final => "final",
            MetricKind::Rs => "rs",
            MetricKind::RsNormalised => "rs_normalised",
        }
    }
    const ALL: [MetricKind; 5] = [
        MetricKind::MaxAbs,
        MetricKind::Rms,
        MetricKind::Final,
        MetricKind::Rs,
        MetricKind::RsNormalised,
    ];

    /// A residual sum, computed against the reference model.
    pub fn is_residual(self) -> bool {
        matches!(self, MetricKind::Rs | MetricKind::RsNormalised)
    }
}

/// Where a metric reads its signal: a state or an output of the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Signal {
    State(usize),
    Output(usize),
}

/// `--metric KIND:NAME`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    pub kind: MetricKind,
    /// The output (or state) name as given.
    pub signal_name: String,
    pub signal: Signal,
}

impl Metric {
    /// The column name in `points.csv`: `KIND:NAME`, as written on the command line.
    pub fn column(&self) -> String {
        format!("{}:{}", self.kind.name(), self.signal_name)
    }

    /// Parses `KIND:NAME` against the model's outputs (then states).
    pub fn parse(info: &ModelInfo, text: &str) -> Result<Metric, String> {
        let kinds: Vec<&str> = MetricKind::ALL.iter().map(|k| k.name()).collect();
        let Some((kind, name)) = text.split_once(':') else {
            return Err(format!(
                "--metric {text}: expected KIND:OUTPUT with KIND one of {}",
                kinds.join(", ")
            ));
        };
        let (kind, name) = (kind.trim(), name.trim());
        let Some(kind) = MetricKind::ALL.into_iter().find(|k| k.name() == kind) else {
            let mut m = format!("--metric {text}: unknown metric `{kind}`");
            if let Some(s) = closest(kind, kinds.iter().copied()) {
                m.push_str(&format!(" (did you mean `{s}`?)"));
            }
            m.push_str(&format!("; valid metrics: {}", kinds.join(", ")));
            return Err(m);
        };
        let signal = if let Some(i) = info.output_index(name) {
            Signal::Output(i)
        } else if kind.is_residual() {
            let names: Vec<&str> = info.outputs.iter().map(String::as_str).collect();
            return Err(format!(
                "--metric {text}: {} (a residual sum compares outputs)",
                crate::cli::unknown("output", name, &names)
            ));
        } else if let Some(i) = info.state_index(name) {
            Signal::State(i)
        } else {
            let mut names: Vec<&str> = info.outputs.iter().map(String::as_str).collect();
            names.extend(info.states.iter().map(|s| s.name.as_str()));
            return Err(format!(
                "--metric {text}: {}",
                crate::cli::unknown("output", name, &names)
            ));
        };
        Ok(Metric {
            kind,
            signal_name: name.to_string(),
            signal,
        })
    }

    fn compute(&self, sim: &Simulation) -> f64 {
        let y = |s: usize| match self.signal {
            Signal::State(i) => sim.states[s][i],
            Signal::Output(i) => sim.outputs[s][i],
        };
        let n = sim.times.len();
        if n == 0 {
            return f64::NAN;
        }
        match self.kind {
            MetricKind::MaxAbs => (0..n).map(|s| y(s).abs()).fold(0.0, |a: f64, b| {
                if b.is_nan() || a.is_nan() {
                    f64::NAN
                } else {
                    a.max(b)
                }
            }),
            MetricKind::Final => y(n - 1),
            // Computed from the comparison with the reference, not from this run.
            MetricKind::Rs | MetricKind::RsNormalised => f64::NAN,
            MetricKind::Rms => {
                let span = sim.times[n - 1] - sim.times[0];
                if n == 1 || span <= 0.0 {
                    return y(0).abs();
                }
                let integral: f64 = (1..n)
                    .map(|s| {
                        0.5 * (y(s - 1).powi(2) + y(s).powi(2)) * (sim.times[s] - sim.times[s - 1])
                    })
                    .sum();
                (integral / span).sqrt()
            }
        }
    }
}

/// A group's verdict at one point.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct GroupResult {
    /// The maximum boundary RA (`None`: no boundary bond could be measured).
    pub max_ra: Option<f64>,
    /// The bond and the junction where it occurs.
    pub bond: Option<String>,
    pub junction: Option<String>,
    /// `max_ra < threshold`: the group may be removed (the rigid model is valid).
    pub valid: Option<bool>,
}

/// What one point gave.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct PointResult {
    /// Aligned with `ModelInfo::groups`; empty when the point failed.
    pub groups: Vec<GroupResult>,
    /// Aligned with the sweep's metrics; empty when the point failed.
    pub metrics: Vec<f64>,
    /// Accepted solver steps (`None` when the run did not start).
    pub steps: Option<usize>,
    /// Why the point failed (`None`: it did not).
    pub error: Option<String>,
}

/// The reference model of a sweep's residual-sum metrics: run at every point with the
/// same parameters as the swept model.
pub struct Reference<'a> {
    pub model: &'a dyn Model,
    /// `--set` overrides in the reference's parameter order.
    pub base: Vec<Option<f64>>,
    /// The swept parameters' indices in the reference, aligned with a point's values.
    pub parameters: Vec<usize>,
    /// The compared outputs: `(name, index in the swept model, index in the
    /// reference)`, each once.
    pub outputs: Vec<(String, usize, usize)>,
}

/// Evaluates points of one sweep.
pub struct Evaluator<'a> {
    pub model: &'a dyn Model,
    /// `--set` overrides, the base of every point.
    pub base: Vec<Option<f64>>,
    /// The swept parameters' indices, aligned with a point's values.
    pub parameters: Vec<usize>,
    pub run: RunArgs,
    pub from: Option<f64>,
    pub to: Option<f64>,
    pub threshold: f64,
    pub metrics: Vec<Metric>,
    /// Needed when a metric is a residual sum.
    pub reference: Option<Reference<'a>>,
}

impl Evaluator<'_> {
    /// Runs one point. Never panics; see the module documentation.
    pub fn evaluate(&self, values: &[f64]) -> PointResult {
        match catch_unwind(AssertUnwindSafe(|| self.run(values))) {
            Ok(r) => r,
            Err(panic) => {
                let message = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                failed(None, format!("the model panicked: {message}"))
            }
        }
    }

    fn run(&self, values: &[f64]) -> PointResult {
        let info = self.model.info();
        let mut overrides = self.base.clone();
        for (&p, &v) in self.parameters.iter().zip(values) {
            overrides[p] = Some(v);
        }
        let k = self.model.prepare(&overrides);
        let args = with_model_defaults(&self.run, info, &k);
        let t_end = args.solver.t_end.unwrap_or(DEFAULT_END_TIME);
        let window = (self.from.unwrap_or(0.0), self.to.unwrap_or(t_end));
        let options = solve_options(&args, Some(window));
        let sim = match simulate(self.model, &k, &options) {
            Ok(s) => s,
            Err(e) => return failed(None, e.to_string()),
        };
        let steps = Some(sim.stats.steps);
        if let Some(f) = &sim.failure {
            return failed(steps, f.to_string());
        }
        let report = analyze(
            info,
            &sim.measurement,
            &AnalysisOptions {
                threshold: self.threshold,
            },
        );
        let groups = report
            .groups
            .iter()
            .map(|g| GroupResult {
                max_ra: g.max_ra,
                bond: g.bond.clone(),
                junction: g.junction.clone(),
                valid: g.max_ra.map(|r| r < self.threshold),
            })
            .collect();
        let comparison = match self.compare(&overrides, values) {
            Ok(c) => c,
            Err(e) => return failed(steps, e),
        };
        let mut metrics = Vec::with_capacity(self.metrics.len());
        for m in &self.metrics {
            let residual = || {
                let c = comparison.as_ref()?;
                c.outputs.iter().find(|o| o.output == m.signal_name)
            };
            let v = match m.kind {
                MetricKind::Rs => residual().map_or(f64::NAN, |o| o.rs),
                MetricKind::RsNormalised => residual().map_or(f64::NAN, |o| o.rs_normalised),
                _ => m.compute(&sim),
            };
            if !v.is_finite() {
                return failed(steps, format!("metric {} is not finite ({v})", m.column()));
            }
            metrics.push(v);
        }
        PointResult {
            groups,
            metrics,
            steps,
            error: None,
        }
    }
}

impl Evaluator<'_> {
    /// The comparison with the reference at this point, when a metric needs it:
    /// `compare` with the point's parameters, through the same function.
    fn compare(
        &self,
        overrides: &[Option<f64>],
        values: &[f64],
    ) -> Result<Option<crate::compare::Comparison>, String> {
        let Some(r) = &self.reference else {
            return Ok(None);
        };
        if !self.metrics.iter().any(|m| m.kind.is_residual()) {
            return Ok(None);
        }
        let mut reference = r.base.clone();
        for (&p, &v) in r.parameters.iter().zip(values) {
            reference[p] = Some(v);
        }
        let c = crate::cli::compare::run_pair(
            self.model,
            overrides,
            r.model,
            &reference,
            &r.outputs,
            &self.run.solver,
        )
        .map_err(|e| format!("the comparison with the reference: {e}"))?;
        if let Some(f) = &c.failure {
            return Err(format!("the comparison with the reference failed: {f}"));
        }
        Ok(Some(c))
    }
}

fn failed(steps: Option<usize>, message: String) -> PointResult {
    PointResult {
        steps,
        error: Some(message),
        ..PointResult::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::activity::BondMeasurement;
    use crate::solve::SolveStats;

    /// `y = sin t` sampled on [0, 2 pi]: max |y| = 1, rms = 1 / sqrt 2, final 0.
    #[test]
    fn metrics_of_a_sine_match_their_closed_forms() {
        let n = 2001;
        let times: Vec<f64> = (0..n)
            .map(|i| 2.0 * std::f64::consts::PI * i as f64 / (n - 1) as f64)
            .collect();
        let sim = Simulation {
            outputs: times.iter().map(|t| vec![t.sin()]).collect(),
            states: times.iter().map(|_| vec![0.0]).collect(),
            times,
            measurement: BondMeasurement {
                t_from: 0.0,
                t_to: 0.0,
                activity: vec![],
                work: vec![],
                stored_energy_change: vec![],
            },
            stats: SolveStats::default(),
            failure: None,
        };
        let m = |kind| Metric {
            kind,
            signal_name: "y".into(),
            signal: Signal::Output(0),
        };
        assert!((m(MetricKind::MaxAbs).compute(&sim) - 1.0).abs() < 1e-5);
        assert!((m(MetricKind::Rms).compute(&sim) - 0.5f64.sqrt()).abs() < 1e-6);
        assert!(m(MetricKind::Final).compute(&sim).abs() < 1e-12);
    }
}
