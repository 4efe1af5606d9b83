//! The readable form of an [`ActivityReport`]: one section per part of the analysis,
//! fixed-width columns, numbers in scientific notation (RA with four decimals).

use std::fmt::Write;

use super::report::{ActivityReport, Scenario};

fn sci(v: f64) -> String {
    format!("{v:.4e}")
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), sci)
}

pub(super) fn render(r: &ActivityReport) -> String {
    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = write_report(r, &mut s);
    s
}

fn write_report(r: &ActivityReport, s: &mut String) -> std::fmt::Result {
    writeln!(s, "Activity report: {}", r.model)?;
    writeln!(
        s,
        "window [{}, {}] s, threshold {}, total activity {}",
        r.t_from,
        r.t_to,
        r.threshold,
        sci(r.total_activity)
    )?;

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
    writeln!(
        s,
        "{:>4}  {:<w$}  {:<we$}  {:>11}  {:>7}  {:>11}",
        "rank", "bond", "ends", "activity", "share", "work"
    )?;
    for b in &r.bonds {
        writeln!(
            s,
            "{:>4}  {:<w$}  {:<we$}  {:>11}  {:>6.2}%  {:>11}",
            b.rank,
            b.name,
            format!("{} -> {}", b.from, b.to),
            sci(b.activity),
            100.0 * b.share,
            sci(b.work)
        )?;
    }

    writeln!(s, "\n== Relative activity at junctions ==")?;
    for j in &r.junctions {
        writeln!(
            s,
            "{}-junction {} (A_max {}){}",
            j.kind.symbol(),
            j.junction,
            sci(j.max_activity),
            if j.idle { ", idle" } else { "" }
        )?;
        let w = j.bonds.iter().map(|b| b.bond.len()).max().unwrap_or(0);
        let wo = j.bonds.iter().map(|b| b.other_end.len()).max().unwrap_or(0);
        for b in &j.bonds {
            writeln!(
                s,
                "    {:<w$}  to {:<wo$}  A {}  RA {:.4}{}",
                b.bond,
                b.other_end,
                sci(b.activity),
                b.ra,
                if b.inactive { "  inactive" } else { "" }
            )?;
        }
    }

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
            "- kept {} (RA {:.4} at {}): {}",
            k.bond, k.ra, k.junction, k.reason
        )?;
    }
    if !r.removed_elements.is_empty() {
        writeln!(s, "removed elements: {}", r.removed_elements.join(", "))?;
    }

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
    }

    writeln!(s, "\n== Groups ==")?;
    if r.groups.is_empty() {
        writeln!(s, "none")?;
    }
    for g in &r.groups {
        match (g.max_ra, &g.bond, &g.junction, g.below_threshold) {
            (Some(ra), Some(b), Some(j), Some(below)) => writeln!(
                s,
                "{}: max RA {:.4} on {} at {}: {}",
                g.group,
                ra,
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
    }

    let p = &r.power;
    writeln!(s, "\n== Power balance ==")?;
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

    if !r.warnings.is_empty() {
        writeln!(s, "\n== Warnings ==")?;
        for w in &r.warnings {
            writeln!(s, "- {w}")?;
        }
    }
    Ok(())
}
