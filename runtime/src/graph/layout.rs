//! The feature layout a network reads: which column of the node, edge and global feature
//! vectors holds what. It extends the compiler's predicate columns
//! ([`gasp_compiler::analysis::layout`]) with the object types and the goal-aware spatial
//! features of the paper, and it is what a checkpoint records so a model is only ever fed the
//! layout it was trained on.
//!
//! Node features, in order (the paper's `x_i = [s_i; rel_i; dist_i; tgt_i]`):
//! - `s_i`: one column per domain type (the object is of that type), one per domain constant
//!   (the object is that constant), the unary predicate columns (state, then goal), and, for
//!   a spatial domain, `x` and `y` (the paper's scale only) and `no-coordinates`;
//! - `rel_i`, `dist_i`: the descriptors of the goal cell from the node: the paper's offset
//!   `(dx, dy)`, distance and angle scaled by the grid's side, or the scale-free ones
//!   ([`SpatialScale`]);
//! - `tgt_i`: per target slot, `done` and the same descriptors of the target's cell. The slots hold the targets whose goal atom does not hold yet, nearest the agent
//!   first, re-chosen in every state ([`super::Grid::open_targets`]); a slot with no target
//!   left for it reads done and zeros, so a problem may have any number of targets.
//!
//! Edge features are the binary (and star) predicate columns; global features the nullary
//! ones.
//!
//! Rationale: a domain's constants get an identity column each because nothing else need
//! tell them apart: droneworld_scan's headings `north` ... `west` are objects of one type in
//! no binary fact, so without it two states that differ only in which of them holds
//! `drone-to` would be the same graph up to renaming nodes, and no network could tell them
//! apart. A problem's own objects need no such column: the domain cannot name them, so a
//! policy that generalizes across problems must not depend on which is which.

use gasp_compiler::analysis::layout::{columns, Column, Scope};
use gasp_compiler::{Domain, ObjectId};

use super::spatial::{Entry, SpatialConfig};

/// How the graph of a state is built (see [`super::encode`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GraphMode {
    /// An edge only between objects related by a fact.
    Sparse,
    /// An edge for every ordered pair of objects (self-pairs included), facts as features.
    Full,
}

impl GraphMode {
    pub fn name(self) -> &'static str {
        match self {
            GraphMode::Sparse => "sparse",
            GraphMode::Full => "full",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct GraphConfig {
    pub mode: GraphMode,
    /// Goal channels and the goal-aware spatial features (the paper's ablation turns them off).
    pub goal_aware: bool,
    /// How the spatial features measure positions (absent in a checkpoint: the paper's).
    #[serde(default, skip_serializing_if = "SpatialScale::is_side")]
    pub spatial: SpatialScale,
}

impl Default for GraphConfig {
    fn default() -> Self {
        GraphConfig {
            mode: GraphMode::Sparse,
            goal_aware: true,
            spatial: SpatialScale::Side,
        }
    }
}

/// How the spatial features of a grid domain measure where a cell is and where the goal and
/// the targets are from it ([`super::Grid::describe`]).
///
/// Rationale: the paper divides coordinates and offsets by the grid's side `W`, so one cell
/// is `1/W`: a policy trained up to 15x15 reads the last steps to the goal at 100x100 as
/// offsets seven times smaller than any it saw, and its plans fade with `W` although the
/// distance is the same. Counted in cells, the neighbourhood of a point reads the same at
/// every size; capped at a horizon, a far point reads as "at least this far, in this
/// direction", which training on small grids shows often enough; and the signs of the
/// offsets say which moves bring a cell nearer on each axis at any distance, where capped
/// offsets alone read the same at a cell and its neighbour. The angle becomes its unit
/// vector, which has no jump at the west.
///
/// Rationale: `step` is what a move's score needs at any distance: the cell a move leads to
/// reads whether it is nearer the goal than the agent's, by the same one cell on a 15x15
/// grid and on a 300x300 one, where capped offsets read the same at both cells and the
/// signs say it only through the move's direction, which the heads would have to learn to
/// combine with them. It is set at the agent's neighbours only, so a move changes it at a
/// few cells and an incremental evaluation stays local.
///
/// Rationale: `headings` gives a turn its direction. A domain constant that guards the
/// agent's moves in one direction (droneworld_scan's `north` ... `west`,
/// [`super::SpatialConfig::headings`]) reads, in its own `step` columns, the `step` of the
/// agent's neighbour in that direction: a turn adds the heading it turns to, so the action
/// head, which reads the constants' embeddings, sees whether the turn faces a step nearer.
/// Without it a heading is in no fact with a cell, and the policy trained on scan turned
/// right or left with the same probability whatever its heading.
///
/// Rationale: `paths` makes `step` count moves. In Manhattan cells every move towards an
/// obstacle's far side reads nearer, and the policy walks into the pocket in front of it;
/// in moves of the agent (through the cells its moves may enter, [`super::Grid::lay_paths`])
/// exactly the moves that start a shortest path read 1, at any size and around any
/// obstacle. The cost is one breadth-first pass over the cells per goal cell and per
/// target, once per problem.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase", tag = "scale")]
pub enum SpatialScale {
    /// The paper's: a node's `x`, `y`, and towards a point the offset `(dx, dy)`, the
    /// Euclidean distance and the angle, all divided by the grid's side.
    #[default]
    Side,
    /// Scale-free: no absolute coordinates; towards a point the signs of the offset, the
    /// offset in cells capped at `horizon` on each axis and divided by it, the Manhattan
    /// distance capped and divided likewise, the unit vector of the direction, and `step`:
    /// at the cells one step from the agent's, how much nearer to the point (in cells, -1 or
    /// 1) the step brings the agent (zero at every other cell); with `headings`, also at
    /// each heading constant, the `step` of the neighbour in its direction.
    Cells {
        horizon: u32,
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        headings: bool,
        /// `step` counts the agent's moves instead of Manhattan cells
        /// ([`super::Grid::lay_paths`]).
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        paths: bool,
    },
}

impl SpatialScale {
    pub fn is_side(&self) -> bool {
        *self == SpatialScale::Side
    }

    /// The names of the descriptors of a point ([`super::Grid::describe`]), in column order.
    pub fn descriptors(self) -> &'static [&'static str] {
        match self {
            SpatialScale::Side => &["dx", "dy", "distance", "angle"],
            SpatialScale::Cells { .. } => &["sx", "sy", "dx", "dy", "distance", "ux", "uy", "step"],
        }
    }

    /// The node features of where a cell is: its coordinates (the paper's only) and whether
    /// it has any.
    fn position(self) -> &'static [&'static str] {
        match self {
            SpatialScale::Side => &["x", "y", "no-coordinates"],
            SpatialScale::Cells { .. } => &["no-coordinates"],
        }
    }
}

/// Where the spatial node features lie: the coordinates (`x`, `y`; the paper's scale only),
/// the no-coordinates flag, the descriptors of the goal cell, then per target slot its done
/// flag and the descriptors of its cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct SpatialColumns {
    pub coordinates: Option<usize>,
    pub no_coordinates: usize,
    pub goal: usize,
    pub targets: usize,
    /// Descriptors of a point.
    pub descriptors: usize,
}

impl SpatialColumns {
    /// First column of target slot `slot`: its done flag, then its descriptors.
    pub fn target(&self, slot: usize) -> usize {
        self.targets + slot * (1 + self.descriptors)
    }
}

/// How the node feature of a domain constant's identity is named: `const:NAME`.
pub const CONSTANT_PREFIX: &str = "const:";

#[derive(Clone, Debug)]
pub struct FeatureLayout {
    pub config: GraphConfig,
    pub domain: String,
    pub(super) spatial: Option<SpatialConfig>,
    /// Per predicate and per channel (0 state, 1 goal): its node / global column.
    pub(super) node_column: Vec<[Option<usize>; 2]>,
    pub(super) global_column: Vec<[Option<usize>; 2]>,
    /// Per predicate and channel: (edge column, source position, target position).
    pub(super) edge_columns: Vec<[Vec<(usize, usize, usize)>; 2]>,
    pub(super) types: usize,
    /// The domain's constants, the first objects of every problem.
    pub(super) constants: usize,
    /// The headings whose `step` the graph carries ([`SpatialScale::Cells`]).
    pub(super) headings: Vec<(ObjectId, (i32, i32))>,
    /// The agent's moves whose distances `step` counts ([`SpatialScale::Cells`]).
    pub(super) entries: Vec<Entry>,
    pub node_width: usize,
    pub edge_width: usize,
    pub global_width: usize,
    feature_names: [Vec<String>; 3],
}

impl FeatureLayout {
    /// The layout of `domain`: `layout` is the compiled domain's column table, or `None` to
    /// compute the same table at run time (for interpreted domains).
    pub fn new(
        domain: &Domain,
        layout: Option<&[Column]>,
        spatial: Option<SpatialConfig>,
        config: GraphConfig,
    ) -> FeatureLayout {
        let computed;
        let all = match layout {
            Some(l) => l,
            None => {
                computed = columns(domain, &domain.static_predicates());
                &computed
            }
        };
        let columns: Vec<Column> = all
            .iter()
            .filter(|c| config.goal_aware || !c.goal)
            .copied()
            .collect();
        let np = domain.predicates.len();
        let mut node_column = vec![[None; 2]; np];
        let mut global_column = vec![[None; 2]; np];
        let mut edge_columns: Vec<[Vec<(usize, usize, usize)>; 2]> =
            vec![[Vec::new(), Vec::new()]; np];
        let types = domain.types.len();
        let mut names: [Vec<String>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        names[0].extend(domain.types.iter().map(|t| format!("type:{}", t.name)));
        names[0].extend(
            domain
                .constants
                .iter()
                .map(|c| format!("{CONSTANT_PREFIX}{}", c.name)),
        );
        let mut counts = [0usize; 3];
        for c in &columns {
            let channel = usize::from(c.goal);
            let pred = &domain.predicates[c.predicate].name;
            let prefix = if c.goal { "goal:" } else { "" };
            match c.scope {
                Scope::Node => {
                    node_column[c.predicate][channel] = Some(counts[0]);
                    counts[0] += 1;
                    names[0].push(format!("{prefix}{pred}"));
                }
                Scope::Edge => {
                    edge_columns[c.predicate][channel].push((counts[1], c.source, c.target));
                    counts[1] += 1;
                    names[1].push(format!("{prefix}{pred}[{}->{}]", c.source, c.target));
                }
                Scope::Global => {
                    global_column[c.predicate][channel] = Some(counts[2]);
                    counts[2] += 1;
                    names[2].push(format!("{prefix}{pred}"));
                }
            }
        }
        if let Some(s) = &spatial {
            let scale = config.spatial;
            names[0].extend(scale.position().iter().map(|&n| String::from(n)));
            if config.goal_aware {
                names[0].extend(scale.descriptors().iter().map(|d| format!("goal:{d}")));
                for t in 0..s.targets.as_ref().map_or(0, |t| t.slots) {
                    names[0].push(format!("target{t}:done"));
                    names[0].extend(scale.descriptors().iter().map(|d| format!("target{t}:{d}")));
                }
            }
        }
        let headings = match (&spatial, config.spatial) {
            (Some(s), SpatialScale::Cells { headings: true, .. }) if config.goal_aware => {
                s.headings(domain)
            }
            _ => Vec::new(),
        };
        let entries = match (&spatial, config.spatial) {
            (Some(s), SpatialScale::Cells { paths: true, .. }) if config.goal_aware => {
                s.entries(domain)
            }
            _ => Vec::new(),
        };
        FeatureLayout {
            config,
            headings,
            entries,
            domain: domain.name.clone(),
            spatial,
            node_column,
            global_column,
            edge_columns,
            types,
            constants: domain.constants.len(),
            node_width: names[0].len(),
            edge_width: names[1].len(),
            global_width: names[2].len(),
            feature_names: names,
        }
    }

    /// The node, edge and global feature widths, as [`super::Batch::new`] takes them.
    pub fn widths(&self) -> (usize, usize, usize) {
        (self.node_width, self.edge_width, self.global_width)
    }

    /// The names of the node, edge and global features, in column order: two layouts are
    /// interchangeable exactly when these (and the graph mode) agree.
    pub fn feature_names(&self) -> &[Vec<String>; 3] {
        &self.feature_names
    }

    /// Whether the domain is laid out on a grid (it has a sidecar).
    pub fn is_spatial(&self) -> bool {
        self.spatial.is_some()
    }

    /// The domain's constants: nodes `0..constants()` of every graph.
    pub fn constants(&self) -> usize {
        self.constants
    }

    /// First node column of the constants' identities.
    pub(super) fn constant_base(&self) -> usize {
        self.types
    }

    /// First node column of the unary predicates.
    pub(super) fn predicate_base(&self) -> usize {
        self.types + self.constants
    }

    /// Where the spatial node features lie, if the domain has a sidecar.
    pub(super) fn spatial_columns(&self) -> Option<SpatialColumns> {
        self.spatial.as_ref()?;
        let base = self.predicate_base() + self.node_column.iter().flatten().flatten().count();
        let scale = self.config.spatial;
        let position = scale.position().len();
        let descriptors = scale.descriptors().len();
        Some(SpatialColumns {
            coordinates: (position == 3).then_some(base),
            no_coordinates: base + position - 1,
            goal: base + position,
            targets: base + position + descriptors,
            descriptors,
        })
    }
}
