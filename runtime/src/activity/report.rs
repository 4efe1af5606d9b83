//! The report [`super::analyze`] produces: plain data, `Serialize + Deserialize`, every
//! number finite (non-finite inputs are replaced and named in `warnings`), so the JSON
//! form round-trips. `runtime/ACTIVITY_SCHEMA.md` documents every field.

use serde::{Deserialize, Serialize};

use crate::model::ElementKind;

/// Everything the activity analysis found for one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActivityReport {
    /// `ModelInfo::name`.
    pub model: String,
    /// The measurement window.
    pub t_from: f64,
    pub t_to: f64,
    /// The relative-activity threshold used: a bond is inactive at a junction when its
    /// RA there is strictly below it.
    pub threshold: f64,
    /// Sum of the activities of all bonds.
    pub total_activity: f64,
    /// The unit of every activity, work and energy in the report (`"J"`) when the
    /// model's units were checked (effort x flow is then W on every bond); `null` for
    /// a model without units.
    #[serde(default)]
    pub energy_unit: Option<String>,
    /// Every bond, ranked by activity (largest first).
    pub bonds: Vec<BondActivity>,
    /// Every junction with the relative activity of each bond it touches, in element
    /// order.
    pub junctions: Vec<JunctionActivity>,
    /// The bonds (or chains of bonds through 2-ports) that conditioning changed.
    pub conditioned: Vec<ConditionedBond>,
    /// Bonds inactive at a junction that conditioning nevertheless keeps, with why.
    pub not_conditioned: Vec<KeptBond>,
    /// Elements deleted by conditioning (2-ports whose bonds are inactive at both ends).
    pub removed_elements: Vec<String>,
    /// Connected components of the conditioned power graph.
    pub subgraphs: Vec<Subgraph>,
    /// Every modulating signal between two different subgraphs (or from outside every
    /// subgraph), new ones from conditioning and the model's own.
    pub signals: Vec<Signal>,
    /// Subgraphs grouped so that signals between partitions run one way only.
    pub partitions: Vec<Partition>,
    /// Each partition that is driving and driven, with everything it alone drives.
    pub removable_sets: Vec<RemovableSet>,
    /// Causality of the conditioned model.
    pub causality: ConditionedCausality,
    /// For each named group, the maximum RA of its boundary bonds.
    pub groups: Vec<GroupActivity>,
    pub power: PowerBalance,
    /// Inconsistencies of the input that the analysis worked around.
    pub warnings: Vec<String>,
}

/// Net direction of the energy a bond carried over the window.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NetFlow {
    /// Work positive: energy went along the half arrow.
    Forward,
    /// Work negative: energy went against the half arrow.
    Backward,
    /// Work exactly zero.
    None,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondActivity {
    /// 1 for the most active bond.
    pub rank: usize,
    /// Index into `ModelInfo::bonds`.
    pub index: usize,
    pub name: String,
    /// Element the half arrow leaves.
    pub from: String,
    /// Element the half arrow points at.
    pub to: String,
    /// `integral |e f| dt`.
    pub activity: f64,
    /// `activity / total_activity` (0 when the total is 0).
    pub share: f64,
    /// `integral e f dt`, positive along the half arrow.
    pub work: f64,
    pub net_flow: NetFlow,
    /// The unit of the bond's effort (`N`, `V`) where the model's dimension check
    /// fixes it (`ModelInfo::units.bonds`), else `null`.
    #[serde(default)]
    pub effort_unit: Option<String>,
    /// The unit of the bond's flow (`m/s`, `A`), likewise.
    #[serde(default)]
    pub flow_unit: Option<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JunctionKind {
    /// 0-junction: common effort, flows sum to zero.
    Zero,
    /// 1-junction: common flow, efforts sum to zero.
    One,
}

impl JunctionKind {
    pub fn symbol(self) -> &'static str {
        match self {
            JunctionKind::Zero => "0",
            JunctionKind::One => "1",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JunctionActivity {
    pub junction: String,
    pub kind: JunctionKind,
    /// The largest activity among the junction's bonds (`A_max` of eq. 4.2).
    pub max_activity: f64,
    /// `max_activity` is 0: nothing to compare, every RA is reported as 1 and no bond
    /// is inactive here.
    pub idle: bool,
    /// The junction's bonds in bond order.
    pub bonds: Vec<JunctionBond>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JunctionBond {
    pub bond: String,
    /// The element at the bond's other end.
    pub other_end: String,
    pub activity: f64,
    /// `activity / max_activity` of the junction.
    pub ra: f64,
    /// `ra < threshold`.
    pub inactive: bool,
}

/// A bond end at a junction, with the bond's relative activity there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JudgedEnd {
    pub junction: String,
    pub bond: String,
    pub ra: f64,
    pub inactive: bool,
}

/// Which row of the thesis's Tables 4.1/4.2 a conditioned bond falls under.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scenario {
    /// Junction to junction (Table 4.1 scenario i).
    InternalBond,
    /// Junction to I, C or R (Table 4.1 scenarios ii and iii).
    ExternalElement,
    /// Junction to a chain of TF/GY/MTF/MGY (Table 4.2).
    TwoPort,
    /// Junction to a source (Se, Sf, MSe, MSf), possibly through 2-ports.
    SourceBond,
}

/// The kind of a source created by conditioning.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SourceKind {
    MSe,
    MSf,
}

/// Which variable of the inactive junction modulates a new source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    Effort,
    Flow,
}

/// Half-arrow direction of the bond joining a new source to the element it feeds (the
/// conditioned bond's own direction).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HalfArrow {
    /// Source -> element: positive power flows from the source into the element.
    SourceToElement,
    /// Element -> source.
    ElementToSource,
}

/// What a conditioned bond became.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Replacement {
    /// Inactive at both ends: the bond and the 2-ports on it are deleted, no signal.
    Removed {
        /// The 2-ports deleted with it (empty for a junction-junction bond).
        elements: Vec<String>,
    },
    /// Inactive at one junction: a modulated source on the far side.
    ModulatedSource {
        /// The new source's name in subgraph listings, `MSe[bond]` / `MSf[bond]`.
        name: String,
        source: SourceKind,
        /// The source's value, e.g. `J.e`, `t.n * J.e`, `J.e / g.r`.
        value: String,
        /// The junction at which the bond is inactive; its variable is the signal.
        modulating_junction: String,
        /// Effort (0-junction) or flow (1-junction) of that junction.
        quantity: Quantity,
        /// 2-ports folded into the source (Table 4.2), from the junction outwards.
        absorbed: Vec<String>,
        /// The element the source now feeds.
        attached_to: String,
        /// The bond that joins the source to `attached_to` (kept from the model).
        bond: String,
        half_arrow: HalfArrow,
        /// When `attached_to` is not a junction (I, C, R or a source): that element
        /// is now a trivial driven partition and can be removed.
        driven_element: Option<String>,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionedBond {
    /// The bonds concerned: one, or a chain through 2-ports, in order from the inactive
    /// junction (for `removed`, from the first end).
    pub bonds: Vec<String>,
    pub scenario: Scenario,
    /// The junction ends of the chain with their RA (one or two entries).
    pub ends: Vec<JudgedEnd>,
    pub replacement: Replacement,
    /// One readable line.
    pub description: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeptBond {
    pub bond: String,
    pub junction: String,
    pub ra: f64,
    pub reason: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Subgraph {
    /// Index into `ActivityReport::subgraphs`.
    pub id: usize,
    /// Model elements in it, in element order.
    pub elements: Vec<String>,
    /// Names of the sources conditioning added to it.
    pub new_sources: Vec<String>,
}

/// Whether a signal was created by conditioning or was in the model already.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SignalKind {
    /// A junction's effort or flow modulating a source that replaced a bond.
    Conditioning,
    /// A state or bond variable read by an element's law (`ElementInfo::modulated_by`).
    Modulation,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Signal {
    pub kind: SignalKind,
    /// What it carries: `J.e` / `J.f` (a junction's effort / flow), `state NAME`,
    /// `bond NAME`.
    pub carries: String,
    /// The element whose variable it is (junction, state's element, bond's home end);
    /// `None` for an integrator state or a deleted bond.
    pub from_element: Option<String>,
    /// The element that reads it (a new source's name, or the modulated element).
    pub to_element: String,
    /// `None` when the origin is in no subgraph.
    pub from_subgraph: Option<usize>,
    pub to_subgraph: usize,
    pub from_partition: Option<usize>,
    pub to_partition: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Sends signals to other partitions, receives none.
    Driving,
    /// Receives signals from other partitions, sends none.
    Driven,
    /// Both: an intermediate partition.
    DrivingAndDriven,
    /// No signal to or from another partition: independent.
    Isolated,
}

impl Role {
    pub fn label(self) -> &'static str {
        match self {
            Role::Driving => "driving",
            Role::Driven => "driven",
            Role::DrivingAndDriven => "driving and driven",
            Role::Isolated => "isolated",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Partition {
    /// Index into `ActivityReport::partitions`.
    pub id: usize,
    /// The subgraphs it consists of (more than one only when they exchange signals
    /// both ways, which makes them inseparable).
    pub subgraphs: Vec<usize>,
    /// Model elements, in element order.
    pub elements: Vec<String>,
    pub new_sources: Vec<String>,
    pub role: Role,
    /// Partitions it sends signals to.
    pub drives: Vec<usize>,
    /// Partitions it receives signals from.
    pub driven_by: Vec<usize>,
    /// Signals from other partitions (and from outside every subgraph).
    pub incoming: Vec<Signal>,
    /// Signals to other partitions.
    pub outgoing: Vec<Signal>,
    /// Why its subgraphs are one partition: signals between them that close a cycle
    /// through each of them (empty for a partition of one subgraph).
    pub merge_signals: Vec<Signal>,
}

/// The causal assignment of the conditioned model (every partition with its new
/// sources, without the removed and absorbed parts).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionedCausality {
    /// No storage element in derivative causality and no conflict anywhere.
    pub integral: bool,
    /// The same, counting only the partitions the split keeps (not driven, not in a
    /// removable set).
    pub integral_after_removal: bool,
    /// Everything found, storage in derivative causality first, in element order.
    pub issues: Vec<CausalityIssue>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CausalityIssueKind {
    /// A storage element whose state others fix (I given its flow, C its effort).
    Derivative,
    /// Two inputs impose the same variable (a junction, 2-port or source forced
    /// against its causality): no causal form exists.
    Conflict,
    /// A resistor whose causality no source or storage fixes: an algebraic loop.
    AlgebraicLoop,
    /// A bond no element decides: a loop of the junction structure.
    JunctionLoop,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CausalityIssue {
    pub kind: CausalityIssueKind,
    /// The element concerned (a model element or a new source's name).
    pub element: String,
    /// Its partition; `None` only for inconsistent input.
    pub partition: Option<usize>,
    /// That partition is one the split removes (driven, or in a removable set).
    pub removed_by_split: bool,
    /// The bonds involved (model names).
    pub bonds: Vec<String>,
    /// One readable line.
    pub description: String,
}

/// A partition that is driving and driven, together with every partition it alone
/// drives (directly or through others of the set).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RemovableSet {
    /// The partition the set starts from.
    pub partition: usize,
    /// Every partition of the set, that one included, in id order.
    pub partitions: Vec<usize>,
    /// Model elements of the set.
    pub elements: Vec<String>,
    /// Partitions outside the set that drive it.
    pub driven_by: Vec<usize>,
    /// Partitions outside the set that it drives (each also has a driver outside).
    pub drives: Vec<usize>,
    /// `drives` is empty: the set is driven as a whole and can be removed together.
    pub removable: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupActivity {
    pub group: String,
    /// Number of elements in the group (0 in a variant that leaves them out, e.g. the
    /// rigid truck with `--const n_flex=0`).
    pub members: usize,
    /// Maximum RA over the boundary bonds, each measured at its junction outside the
    /// group; `None` when no boundary bond ends on an outside junction.
    pub max_ra: Option<f64>,
    /// The boundary bond where the maximum occurs.
    pub bond: Option<String>,
    /// The outside junction where it is measured.
    pub junction: Option<String>,
    /// `max_ra < threshold`: the group is negligible (a rigid model is valid).
    pub below_threshold: Option<bool>,
    /// Every boundary bond measured, in bond order.
    pub boundary: Vec<JudgedEnd>,
    /// Boundary bonds whose outside end is not a junction (no RA there).
    pub unmeasured: Vec<String>,
    /// The partitions holding its elements, with every partition they alone drive.
    pub partitions: Vec<usize>,
    /// Partitions outside those that they send signals to.
    pub drives: Vec<usize>,
    /// Partitions outside those that send them signals.
    pub driven_by: Vec<usize>,
    /// Whether those partitions can be removed as a whole: they are driven from
    /// outside and drive nothing outside. `None` when no element of the group is in
    /// any partition (an empty group, or only removed elements).
    pub removable: Option<bool>,
    /// Elements outside the group that would go with it (in those partitions).
    pub removed_with: Vec<String>,
    /// Other groups with exactly the same elements (`flexible = [frame.flexible]`):
    /// the same numbers, so the text report shows them once.
    #[serde(default)]
    pub same_as: Vec<String>,
    /// Groups that hold all of its elements and more (the groups it is nested in).
    #[serde(default)]
    pub inside: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ElementWork {
    pub element: String,
    pub kind: ElementKind,
    /// Sources: work delivered into the model; R: work dissipated (received).
    pub work: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StorageWork {
    pub element: String,
    pub kind: ElementKind,
    /// Work received through its bonds (the integrated power).
    pub work_in: f64,
    /// Change of its stored energy from the closed form, `None` when unknown.
    pub closed_form_change: Option<f64>,
    /// The change used in the balance: closed form where known, else `work_in`.
    pub change: f64,
    /// `closed_form_change - work_in`: the integration error.
    pub integration_error: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PowerBalance {
    /// Per source, the work it delivered into the model.
    pub sources: Vec<ElementWork>,
    /// Sum over sources.
    pub source_work: f64,
    /// Per I or C element.
    pub storage: Vec<StorageWork>,
    /// Sum of `storage[].change`.
    pub stored_change: f64,
    /// Sum of `storage[].work_in`.
    pub stored_work: f64,
    /// Per R element, the work it received.
    pub dissipators: Vec<ElementWork>,
    /// Sum over R elements.
    pub dissipated: f64,
    /// `source_work - stored_work - dissipated`: all from the work integrals.
    pub residual: f64,
    /// `source_work - stored_change - dissipated`: closed-form storage where known.
    pub residual_closed_form: f64,
    /// Sum of the absolute values of every per-element work (0 for an idle model).
    pub scale: f64,
    /// `residual / scale` (0 when `scale` is 0).
    pub relative_residual: f64,
}
