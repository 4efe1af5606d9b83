//! The readable form of an [`ActivityReport`]: one section per part of the analysis,
//! fixed-width columns, numbers in scientific notation (RA with four decimals, small
//! ones with three significant digits: [`fmt_ra`]).

use std::fmt::Write;

use super::condition::fmt_ra;
use super::report::{ActivityReport, GroupActivity, Scenario, Signal};

fn sci(v: f64) -> String {
    format!("{v:.4e}")
}

/// `S0 -> S1 by bond nb.e (to fb)`.
fn merge_step(sig: &Signal) -> String {
    let from = sig
        .from_subgraph
        .map_or_else(|| "outside".to_string(), |f| format!("S{f}"));
    format!(
        "{from} -> S{} by {} to {}",
        sig.to_subgraph, sig.carries, sig.to_element
    )
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), sci)
}

/// An energy (activity, work) with the report's unit when it has one: `2.8456e3 J`.
fn energy(r: &ActivityReport, v: f64) -> String {
    match &r.energy_unit {
        Some(u) => format!("{} {u}", sci(v)),
        None => sci(v),
    }
}

/// ` [J]` after a column or section title when the report has an energy unit.
fn energy_suffix(r: &ActivityReport) -> String {
    r.energy_unit
        .as_ref()
        .map_or_else(String::new, |u| format!(" [{u}]"))
}

/// A section of the full report, as named on the command line (`--section groups`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Section {
    Bonds,
    Junctions,
    Conditioned,
    Partitions,
    Removable,
    Causality,
    Groups,
    Power,
    Warnings,
}

impl Section {
    pub const ALL: [Section; 9] = [
        Section::Bonds,
        Section::Junctions,
        Section::Conditioned,
        Section::Partitions,
        Section::Removable,
        Section::Causality,
        Section::Groups,
        Section::Power,
        Section::Warnings,
    ];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Section::Bonds => "bonds",
            Section::Junctions => "junctions",
            Section::Conditioned => "conditioned",
            Section::Partitions => "partitions",
            Section::Removable => "removable",
            Section::Causality => "causality",
            Section::Groups => "groups",
            Section::Power => "power",
            Section::Warnings => "warnings",
        }
    }

    pub fn from_name(name: &str) -> Option<Section> {
        Section::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// The summary followed by the sections `want` selects.
pub(super) fn render(r: &ActivityReport, want: &dyn Fn(Section) -> bool) -> String {
    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = write_summary(r, &mut s);
    let _ = write_report(r, want, &mut s);
    s
}

/// How many partitions and groups the summary lists before pointing at the section.
const SUMMARY_ROWS: usize = 6;
/// How many of the most active bonds the summary lists.
const SUMMARY_BONDS: usize = 5;

/// The answer first: model, window, threshold; per group the verdict; the
/// partitions with role and size; the most active bonds; the power-balance residual.
/// At most about 25 lines whatever the model's size (long lists are cut with a
/// pointer to the full section).
fn write_summary(r: &ActivityReport, s: &mut String) -> std::fmt::Result {
    writeln!(s, "Activity report: {}", r.model)?;
    writeln!(
        s,
        "window [{}, {}] s, threshold {}, total activity {}",
        r.t_from,
        r.t_to,
        r.threshold,
        energy(r, r.total_activity)
    )?;
    // Groups with the same elements (an alias of a nested group) are shown once.
    let shown: Vec<&GroupActivity> = r
        .groups
        .iter()
        .enumerate()
        .filter(|(i, g)| {
            !r.groups[..*i]
                .iter()
                .any(|earlier| g.same_as.contains(&earlier.group))
        })
        .map(|(_, g)| g)
        .collect();
    if !shown.is_empty() {
        writeln!(s, "groups:")?;
    }
    for g in shown.iter().take(SUMMARY_ROWS) {
        writeln!(s, "  {}", group_verdict(g))?;
    }
    if shown.len() > SUMMARY_ROWS {
        writeln!(
            s,
            "  ... {} more (--section groups)",
            shown.len() - SUMMARY_ROWS
        )?;
    }
    writeln!(
        s,
        "partitions: {} ({} conditioned bond(s){})",
        r.partitions.len(),
        r.conditioned.len(),
        if r.causality.issues.is_empty() {
            String::new()
        } else {
            format!(", {} causality finding(s)", r.causality.issues.len())
        }
    )?;
    for p in r.partitions.iter().take(SUMMARY_ROWS) {
        let first: Vec<&str> = p.elements.iter().take(4).map(String::as_str).collect();
        let more = if p.elements.len() > 4 { ", ..." } else { "" };
        writeln!(
            s,
            "  P{} {}: {} element(s) ({}{more})",
            p.id,
            p.role.label(),
            p.elements.len(),
            first.join(", ")
        )?;
    }
    if r.partitions.len() > SUMMARY_ROWS {
        writeln!(
            s,
            "  ... {} more (--section partitions)",
            r.partitions.len() - SUMMARY_ROWS
        )?;
    }
    writeln!(s, "most active bonds:")?;
    for b in r.bonds.iter().take(SUMMARY_BONDS) {
        // Generated bond names already say their ends (`fP->P`); named bonds get them.
        let ends = if b.name == format!("{}->{}", b.from, b.to) {
            String::new()
        } else {
            format!(" ({} -> {})", b.from, b.to)
        };
        writeln!(
            s,
            "  {:>2}. {}{ends}: {}, {:.2}%",
            b.rank,
            b.name,
            energy(r, b.activity),
            100.0 * b.share
        )?;
    }
    writeln!(
        s,
        "power balance residual {} (relative {})",
        energy(r, r.power.residual),
        sci(r.power.relative_residual)
    )?;
    if !r.warnings.is_empty() {
        writeln!(s, "{} warning(s) (--section warnings)", r.warnings.len())?;
    }
    Ok(())
}

/// One line: the group (with the groups it equals or is nested in), its max RA and
/// where, negligible or not, removable as a whole or not.
fn group_label(g: &GroupActivity) -> String {
    let mut name = g.group.clone();
    if !g.same_as.is_empty() {
        name = format!("{name} (= {})", g.same_as.join(", "));
    }
    if !g.inside.is_empty() {
        name = format!("{name} (inside {})", g.inside.join(", "));
    }
    name
}

fn group_verdict(g: &GroupActivity) -> String {
    let name = group_label(g);
    let verdict = match (g.max_ra, &g.bond, &g.junction, g.below_threshold) {
        (Some(ra), Some(b), Some(j), Some(below)) => format!(
            "max RA {} on {b} at {j}: {}",
            fmt_ra(ra),
            if below {
                "negligible"
            } else {
                "not negligible"
            }
        ),
        _ if g.members == 0 => "empty in this variant of the model".to_string(),
        _ => "not measured (no boundary bond ends on an outside junction)".to_string(),
    };
    let removable = match g.removable {
        Some(true) => "; removable as a whole",
        Some(false) => "; not removable as a whole",
        None => "",
    };
    format!("{name}: {verdict}{removable}")
}

fn write_report(
    r: &ActivityReport,
    want: &dyn Fn(Section) -> bool,
    s: &mut String,
) -> std::fmt::Result {
    if want(Section::Bonds) {
        writeln!(s, "\n== Bonds ranked by activity ==")?;
        let w = r
            .bonds
            .iter()
            .map(|b| b.name.len())
            .max()
            .unwrap_or(4)
            .max(4);
        let we = r
            .bonds
            .iter()
            .map(|b| b.from.len() + b.to.len() + 4)
            .max()
            .unwrap_or(4)
            .max(4);
        // The effort and flow units, where the model's dimension check knows them.
        let with_units = r
            .bonds
            .iter()
            .any(|b| b.effort_unit.is_some() || b.flow_unit.is_some());
        let unit = |u: &Option<String>| u.clone().unwrap_or_else(|| "-".to_string());
        let wu = r
            .bonds
            .iter()
            .map(|b| unit(&b.effort_unit).chars().count())
            .max()
            .unwrap_or(0)
            .max(6);
        let units_column = |effort: &str, flow: &str| {
            if with_units {
                format!("  {effort:<wu$}  {flow}")
            } else {
                String::new()
            }
        };
        let suffix = energy_suffix(r);
        let (activity, work) = (format!("activity{suffix}"), format!("work{suffix}"));
        let wa = activity.len().max(11);
        writeln!(
            s,
            "{:>4}  {:<w$}  {:<we$}  {:>wa$}  {:>7}  {:>wa$}{}",
            "rank",
            "bond",
            "ends",
            activity,
            "share",
            work,
            units_column("effort", "flow")
        )?;
        for b in &r.bonds {
            writeln!(
                s,
                "{:>4}  {:<w$}  {:<we$}  {:>wa$}  {:>6.2}%  {:>wa$}{}",
                b.rank,
                b.name,
                format!("{} -> {}", b.from, b.to),
                sci(b.activity),
                100.0 * b.share,
                sci(b.work),
                units_column(&unit(&b.effort_unit), &unit(&b.flow_unit))
            )?;
        }
    }

    if want(Section::Junctions) {
        writeln!(s, "\n== Relative activity at junctions ==")?;
        for j in &r.junctions {
            writeln!(
                s,
                "{}-junction {} (A_max {}){}",
                j.kind.symbol(),
                j.junction,
                energy(r, j.max_activity),
                if j.idle { ", idle" } else { "" }
            )?;
            let w = j.bonds.iter().map(|b| b.bond.len()).max().unwrap_or(0);
            let wo = j.bonds.iter().map(|b| b.other_end.len()).max().unwrap_or(0);
            for b in &j.bonds {
                writeln!(
                    s,
                    "    {:<w$}  to {:<wo$}  A {}  RA {}{}",
                    b.bond,
                    b.other_end,
                    energy(r, b.activity),
                    fmt_ra(b.ra),
                    if b.inactive { "  inactive" } else { "" }
                )?;
            }
        }
    }

    if want(Section::Conditioned) {
        writeln!(s, "\n== Conditioned bonds ==")?;
        if r.conditioned.is_empty() && r.not_conditioned.is_empty() {
            writeln!(s, "none: no bond is inactive at the threshold")?;
        }
        for c in &r.conditioned {
            let table = match c.scenario {
                Scenario::InternalBond => "internal bond, Table 4.1 (i)",
                Scenario::ExternalElement => "external element, Table 4.1 (ii)/(iii)",
                Scenario::TwoPort => "2-port, Table 4.2",
                Scenario::SourceBond => "source bond",
            };
            writeln!(s, "- [{table}] {}", c.description)?;
        }
        for k in &r.not_conditioned {
            writeln!(
                s,
                "- kept {} (RA {} at {}): {}",
                k.bond,
                fmt_ra(k.ra),
                k.junction,
                k.reason
            )?;
        }
        if !r.removed_elements.is_empty() {
            writeln!(s, "removed elements: {}", r.removed_elements.join(", "))?;
        }
    }

    if want(Section::Partitions) {
        writeln!(s, "\n== Partitions ==")?;
        for p in &r.partitions {
            let subs: Vec<String> = p.subgraphs.iter().map(|i| format!("S{i}")).collect();
            writeln!(
                s,
                "P{} [{}] ({}): {}",
                p.id,
                p.role.label(),
                subs.join(", "),
                p.elements.join(", ")
            )?;
            if !p.new_sources.is_empty() {
                writeln!(s, "    new sources: {}", p.new_sources.join(", "))?;
            }
            for sig in &p.outgoing {
                writeln!(
                    s,
                    "    -> P{}: {} to {}",
                    sig.to_partition, sig.carries, sig.to_element
                )?;
            }
            for sig in &p.incoming {
                let from = sig
                    .from_partition
                    .map_or_else(|| "outside".to_string(), |f| format!("P{f}"));
                writeln!(s, "    <- {from}: {} to {}", sig.carries, sig.to_element)?;
            }
            if !p.merge_signals.is_empty() {
                let cycle: Vec<String> = p.merge_signals.iter().map(merge_step).collect();
                writeln!(
                    s,
                    "    one partition because signals run both ways: {}",
                    cycle.join("; ")
                )?;
            }
        }
    }

    if want(Section::Removable) {
        writeln!(s, "\n== Removable together ==")?;
        if r.removable_sets.is_empty() {
            writeln!(s, "none: no partition is both driving and driven")?;
        }
        for set in &r.removable_sets {
            let ids = |v: &[usize]| -> String {
                v.iter()
                    .map(|i| format!("P{i}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let verdict = if set.removable {
                format!(
                    "removable as a whole (driven by {}, drives nothing outside)",
                    ids(&set.driven_by)
                )
            } else {
                format!(
                    "not removable as a whole: it also drives {}",
                    ids(&set.drives)
                )
            };
            writeln!(
                s,
                "P{} with what it alone drives [{}]: {verdict}",
                set.partition,
                ids(&set.partitions)
            )?;
        }
    }

    if want(Section::Causality) {
        writeln!(s, "\n== Causality of the conditioned model ==")?;
        let c = &r.causality;
        if c.issues.is_empty() {
            writeln!(
                s,
                "every storage element stays in integral causality; no conflict, no algebraic loop"
            )?;
        } else {
            writeln!(
                s,
                "{}",
                match (c.integral, c.integral_after_removal) {
                    (true, _) => "integral causality throughout (algebraic loops below)",
                    (false, true) =>
                        "integral causality in the partitions the split keeps; the removed ones lose it",
                    (false, false) => "the partitions the split keeps lose integral causality",
                }
            )?;
        }
        for i in &c.issues {
            let place = match (i.partition, i.removed_by_split) {
                (Some(p), true) => format!(" [P{p}, removed by the split]"),
                (Some(p), false) => format!(" [P{p}, kept]"),
                (None, _) => String::new(),
            };
            writeln!(s, "- {}{place}", i.description)?;
        }
    }

    if want(Section::Groups) {
        writeln!(s, "\n== Groups ==")?;
        if r.groups.is_empty() {
            writeln!(s, "none")?;
        }
        for (i, g) in r.groups.iter().enumerate() {
            if r.groups[..i]
                .iter()
                .any(|earlier| g.same_as.contains(&earlier.group))
            {
                continue;
            }
            let label = group_label(g);
            match (g.max_ra, &g.bond, &g.junction, g.below_threshold) {
                (Some(ra), Some(b), Some(j), Some(below)) => writeln!(
                    s,
                    "{}: max RA {} on {} at {}: {}",
                    label,
                    fmt_ra(ra),
                    b,
                    j,
                    if below {
                        "below the threshold, negligible (rigid model valid)"
                    } else {
                        "at or above the threshold, not negligible"
                    }
                )?,
                _ if g.members == 0 => writeln!(
                    s,
                    "{}: empty (this variant of the model has no elements in it)",
                    g.group
                )?,
                _ => writeln!(
                    s,
                    "{}: no boundary bond ends on an outside junction",
                    g.group
                )?,
            }
            if !g.unmeasured.is_empty() {
                writeln!(s, "    unmeasured: {}", g.unmeasured.join(", "))?;
            }
            let parts: Vec<String> = g.partitions.iter().map(|p| format!("P{p}")).collect();
            match g.removable {
                Some(true) => {
                    writeln!(
                        s,
                        "    removable as a whole: {} driven only from outside, driving nothing outside",
                        parts.join(", ")
                    )?;
                    if !g.removed_with.is_empty() {
                        writeln!(s, "    removed with it: {}", g.removed_with.join(", "))?;
                    }
                }
                Some(false) if !g.drives.is_empty() => writeln!(
                    s,
                    "    not removable as a whole: {} also drive {}",
                    parts.join(", "),
                    g.drives
                        .iter()
                        .map(|p| format!("P{p}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )?,
                Some(false) => writeln!(
                    s,
                    "    not removable as a whole: {} driven by no other partition",
                    parts.join(", ")
                )?,
                None => {}
            }
        }
    }

    if want(Section::Power) {
        let p = &r.power;
        writeln!(s, "\n== Power balance{} ==", energy_suffix(r))?;
        for src in &p.sources {
            writeln!(
                s,
                "source  {:<3} {:<24} work {}",
                src.kind.keyword(),
                src.element,
                sci(src.work)
            )?;
        }
        for st in &p.storage {
            writeln!(
                s,
                "storage {:<3} {:<24} work in {}  closed-form change {}  error {}",
                st.kind.keyword(),
                st.element,
                sci(st.work_in),
                opt(st.closed_form_change),
                opt(st.integration_error)
            )?;
        }
        for d in &p.dissipators {
            writeln!(
                s,
                "R           {:<24} dissipated {}",
                d.element,
                sci(d.work)
            )?;
        }
        writeln!(s, "sources work          {}", sci(p.source_work))?;
        writeln!(s, "stored energy change  {}", sci(p.stored_change))?;
        writeln!(s, "dissipated            {}", sci(p.dissipated))?;
        writeln!(
            s,
            "residual (work)       {}  (relative {})",
            sci(p.residual),
            sci(p.relative_residual)
        )?;
        writeln!(
            s,
            "residual (closed form storage) {}",
            sci(p.residual_closed_form)
        )?;
    }

    if want(Section::Warnings) && !r.warnings.is_empty() {
        writeln!(s, "\n== Warnings ==")?;
        for w in &r.warnings {
            writeln!(s, "- {w}")?;
        }
    }
    Ok(())
}
