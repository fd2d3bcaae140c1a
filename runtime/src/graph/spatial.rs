//! The spatial sidecar of a grid domain (`domains/NAME.toml`) and the cell coordinates it
//! derives from a problem's direction facts.
//!
//! A sidecar names the direction predicates (`[[step]]`: the fact `(P a b)` says that
//! argument `to` is one step of `(dx, dy)` from argument `from`), the goal atom whose argument
//! is the goal cell (`[goal]`) and, for multi-target domains, the goal atoms that name the
//! targets and the atom that locates each target on a cell (`[targets]`).
//!
//! Invariant: coordinates come only from direction facts, never from object names. The
//! component of the direction graph that holds the goal cell (else the first cell) is laid
//! out; cells the facts do not reach from it get no coordinates.
//!
//! Rationale: the paper's coordinates and offsets are divided by the larger side of the
//! laid-out component, so they lie in `[0, 1)` and `(-1, 1)` whatever the grid's size (the
//! scale-free ones count cells, [`SpatialScale`]). That side is
//! the grid's width `W` (the paper's normalizer) unless a whole border row or column lies
//! outside the component (droneworld_simple leaves obstacle cells out of its direction
//! facts), which the facts cannot tell apart from a smaller grid.

use std::collections::VecDeque;
use std::sync::Arc;

use gasp_compiler::{
    excerpt, Atom, Domain, Error, ErrorKind, GroundAtom, GroundAtomRef, Literal, ObjectId,
    PredicateId, Problem, Schema, Source, Span, Term,
};
use serde::Deserialize;
use toml::Spanned;

use super::layout::SpatialScale;

/// A direction predicate, resolved against the domain.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub predicate: PredicateId,
    pub from: usize,
    pub to: usize,
    pub dx: i32,
    pub dy: i32,
}

/// The goal atom whose argument `cell` is the goal cell.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalCell {
    pub predicate: PredicateId,
    pub cell: usize,
}

/// Targets: the objects at argument `object` of the goal atoms of `predicate` (the atom
/// holding in a state is the target's "done" flag), located by `(located_by ... )` with the
/// target at `located_object` and its cell at `located_cell`.
#[derive(Clone, Debug, PartialEq)]
pub struct Targets {
    pub predicate: PredicateId,
    pub object: usize,
    pub located_by: PredicateId,
    pub located_object: usize,
    pub located_cell: usize,
    /// Feature slots for targets: they hold the nearest targets not yet done, so a problem
    /// may have any number of targets.
    pub slots: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SpatialConfig {
    pub steps: Vec<Step>,
    pub goal: Option<GoalCell>,
    pub targets: Option<Targets>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    step: Vec<RawStep>,
    goal: Option<RawGoal>,
    targets: Option<RawTargets>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStep {
    predicate: Spanned<String>,
    from: Spanned<usize>,
    to: Spanned<usize>,
    dx: i32,
    dy: i32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGoal {
    predicate: Spanned<String>,
    cell: Spanned<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTargets {
    predicate: Spanned<String>,
    object: Spanned<usize>,
    located_by: Spanned<String>,
    located_object: Spanned<usize>,
    located_cell: Spanned<usize>,
    slots: Spanned<usize>,
}

/// Most target slots a sidecar may ask for.
pub(super) const MAX_SLOTS: usize = 64;

impl SpatialConfig {
    /// Parses and checks a sidecar against `domain`: every predicate must exist and every
    /// argument position must be within its arity.
    pub fn parse(source: &Arc<Source>, domain: &Domain) -> Result<SpatialConfig, Error> {
        let malformed = |span: std::ops::Range<usize>, message: String, label: &str| {
            Error::new(
                ErrorKind::Malformed { message },
                source.clone(),
                Span::new(span.start, span.end.max(span.start + 1)),
                label,
            )
        };
        let raw: RawConfig = toml::from_str(source.text()).map_err(|e| {
            let span = e.span().unwrap_or(0..1);
            malformed(
                span,
                format!("invalid sidecar: {}", e.message()),
                "expected a sidecar entry here",
            )
        })?;
        let predicate = |name: &Spanned<String>| -> Result<PredicateId, Error> {
            domain
                .predicates
                .iter()
                .position(|p| p.name == *name.get_ref())
                .ok_or_else(|| {
                    malformed(
                        name.span(),
                        format!(
                            "unknown predicate `{}` in the sidecar of domain `{}`",
                            excerpt(name.get_ref()),
                            excerpt(&domain.name)
                        ),
                        "not a predicate of the domain",
                    )
                })
        };
        let position = |p: PredicateId, pos: &Spanned<usize>| -> Result<usize, Error> {
            let arity = domain.predicates[p].arity();
            if *pos.get_ref() < arity {
                Ok(*pos.get_ref())
            } else {
                Err(malformed(
                    pos.span(),
                    format!(
                        "argument position {} is out of range: `{}` has {arity} argument{}",
                        pos.get_ref(),
                        excerpt(&domain.predicates[p].name),
                        if arity == 1 { "" } else { "s" }
                    ),
                    "expected a position from 0",
                ))
            }
        };
        let mut steps = Vec::new();
        for s in &raw.step {
            let p = predicate(&s.predicate)?;
            let (from, to) = (position(p, &s.from)?, position(p, &s.to)?);
            if from == to {
                return Err(malformed(
                    s.to.span(),
                    "a step's `from` and `to` must be different arguments".into(),
                    "same as `from`",
                ));
            }
            steps.push(Step {
                predicate: p,
                from,
                to,
                dx: s.dx,
                dy: s.dy,
            });
        }
        let goal = raw
            .goal
            .as_ref()
            .map(|g| -> Result<GoalCell, Error> {
                let p = predicate(&g.predicate)?;
                Ok(GoalCell {
                    predicate: p,
                    cell: position(p, &g.cell)?,
                })
            })
            .transpose()?;
        let targets = raw
            .targets
            .as_ref()
            .map(|t| -> Result<Targets, Error> {
                let p = predicate(&t.predicate)?;
                let l = predicate(&t.located_by)?;
                let slots = *t.slots.get_ref();
                if slots == 0 || slots > MAX_SLOTS {
                    return Err(malformed(
                        t.slots.span(),
                        format!("`slots` must be between 1 and {MAX_SLOTS}"),
                        "out of range",
                    ));
                }
                Ok(Targets {
                    predicate: p,
                    object: position(p, &t.object)?,
                    located_by: l,
                    located_object: position(l, &t.located_object)?,
                    located_cell: position(l, &t.located_cell)?,
                    slots,
                })
            })
            .transpose()?;
        Ok(SpatialConfig {
            steps,
            goal,
            targets,
        })
    }
}

impl SpatialConfig {
    /// The domain's headings: per domain constant that guards the agent's moves in one
    /// direction only, that direction `(dx, dy)`, in constant order. A schema moves the agent
    /// when it deletes the goal cell's atom at cell `?from` and adds it at `?to`, the same on
    /// every other argument, and a step fact of its precondition puts `?to` one step from
    /// `?from`; every constant of its other positive preconditions guards that step.
    ///
    /// Rationale: droneworld_scan's `north` ... `west` are such constants: `heading-north-forward`
    /// needs `(drone-to north)` and `(adjacent-north ?from ?to)`. A constant that guards moves
    /// in several directions (the drone itself, in `(at drone ?from)`) is no heading.
    pub fn headings(&self, domain: &Domain) -> Vec<(ObjectId, (i32, i32))> {
        let mut seen: Vec<Vec<(i32, i32)>> = vec![Vec::new(); domain.constants.len()];
        for schema in &domain.schemas {
            let Some((_, _, direction)) = self.agent_step(schema) else {
                continue;
            };
            for atom in positive(schema).filter(|a| !self.is_step(a.predicate)) {
                for term in &atom.args {
                    if let Term::Object(c) = *term {
                        seen[c].push(direction);
                    }
                }
            }
        }
        seen.into_iter()
            .enumerate()
            .filter_map(|(c, mut d)| {
                d.sort_unstable();
                d.dedup();
                match d[..] {
                    [one] => Some((c, one)),
                    _ => None,
                }
            })
            .collect()
    }

    /// What each of the domain's moves of the agent ([`SpatialConfig::headings`]) asks of
    /// the cell it enters, in schema order: its direction, and its positive preconditions of
    /// static predicates whose arguments are `?to` and domain constants (droneworld_scan's
    /// `(safe-at ?to)`). Preconditions that also name another parameter, or that a state
    /// changes, are left out, so a cell that passes may still be closed in some states.
    pub fn entries(&self, domain: &Domain) -> Vec<Entry> {
        let fixed = domain.static_predicates();
        domain
            .schemas
            .iter()
            .filter_map(|schema| {
                let (_, to, direction) = self.agent_step(schema)?;
                let guards = positive(schema)
                    .filter(|a| fixed[a.predicate] && !self.is_step(a.predicate))
                    .filter(|a| a.args.contains(&to))
                    .filter_map(|a| {
                        let args = a
                            .args
                            .iter()
                            .map(|&t| match t {
                                Term::Object(c) => Some(Some(c)),
                                t if t == to => Some(None),
                                Term::Param(_) => None,
                            })
                            .collect::<Option<Vec<_>>>()?;
                        Some((a.predicate, args))
                    })
                    .collect();
                Some(Entry { direction, guards })
            })
            .collect()
    }

    fn is_step(&self, predicate: PredicateId) -> bool {
        self.steps.iter().any(|s| s.predicate == predicate)
    }

    /// The cells `(?from, ?to)` between which `schema` moves the agent ([`agent_move`]) and
    /// the direction of the one step fact of its precondition between them.
    fn agent_step(&self, schema: &Schema) -> Option<(Term, Term, (i32, i32))> {
        let (from, to) = agent_move(schema, self.goal.as_ref()?)?;
        let mut directions: Vec<(i32, i32)> = positive(schema)
            .flat_map(|atom| {
                self.steps
                    .iter()
                    .filter(move |s| s.predicate == atom.predicate)
                    .filter_map(move |s| {
                        let (a, b) = (atom.args[s.from], atom.args[s.to]);
                        if (a, b) == (from, to) {
                            Some((s.dx, s.dy))
                        } else if (a, b) == (to, from) {
                            Some((-s.dx, -s.dy))
                        } else {
                            None
                        }
                    })
            })
            .collect();
        directions.sort_unstable();
        directions.dedup();
        match directions[..] {
            [direction] => Some((from, to, direction)),
            _ => None,
        }
    }
}

/// The positive atoms of `schema`'s precondition.
fn positive(schema: &Schema) -> impl Iterator<Item = &Atom> {
    schema.precondition.iter().filter_map(|l| match l {
        Literal::Atom {
            atom,
            positive: true,
        } => Some(atom),
        _ => None,
    })
}

/// What a move of the agent in `direction` asks of the cell it enters
/// ([`SpatialConfig::entries`]): every atom of `guards` holds in the initial state, with the
/// entered cell at the arguments that are `None`.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub direction: (i32, i32),
    pub guards: Vec<(PredicateId, Vec<Option<ObjectId>>)>,
}

/// The cells `(?from, ?to)` between which `schema` moves the agent: it deletes the goal
/// cell's atom with `?from` at the cell and adds it with `?to`, the same on every other
/// argument.
fn agent_move(schema: &Schema, goal: &GoalCell) -> Option<(Term, Term)> {
    schema
        .delete
        .iter()
        .filter(|d| d.predicate == goal.predicate)
        .find_map(|d| {
            let a = schema.add.iter().find(|a| {
                a.predicate == goal.predicate
                    && a.args[goal.cell] != d.args[goal.cell]
                    && (0..a.args.len()).all(|i| i == goal.cell || a.args[i] == d.args[i])
            })?;
            Some((d.args[goal.cell], a.args[goal.cell]))
        })
}

/// Why a problem cannot be laid out on a grid.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GridError {
    #[error("the direction facts place cell `{}` at two different coordinates", excerpt(.cell))]
    Inconsistent { cell: String },
    #[error("the goal names {count} goal cells; the goal-aware features need at most one")]
    ManyGoalCells { count: usize },
}

/// Normalized coordinates of a problem's cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Per object: `(x, y)` scaled by the grid's larger side, or `None` for an object the
    /// direction facts do not place.
    pub coords: Vec<Option<(f32, f32)>>,
    /// The larger side of the laid-out component, in cells.
    pub side: usize,
    pub goal_cell: Option<ObjectId>,
    /// Per object: its cell's `(x, y)` in cells from the laid-out component's south-west
    /// corner, or `None` (as `coords`).
    pub cells: Vec<Option<(i64, i64)>>,
    /// The goal atom that names the goal cell, and the argument that is the cell: a fluent
    /// that agrees with it on every other argument places the agent.
    pub agent: Option<(GroundAtom, usize)>,
    /// The target objects, ordered by their initial cell (row, then column), then by id.
    pub targets: Vec<ObjectId>,
    /// Each target's cell in the initial state (where a static locator keeps it).
    pub target_cells: Vec<Option<ObjectId>>,
    /// Per object: the cells one step away from it by the direction facts.
    pub neighbours: Vec<Vec<ObjectId>>,
    /// The moves' distances to some cells, once [`Grid::lay_paths`] laid them.
    paths: Option<Paths>,
}

/// Distances in moves of the agent ([`Grid::lay_paths`]).
#[derive(Clone, Debug, PartialEq)]
struct Paths {
    /// Per object: the neighbours the agent may step to from it.
    exits: Vec<Vec<ObjectId>>,
    /// Per cell distances were laid to: per object, the fewest moves from it to a neighbour of
    /// the cell or onto it ([`UNREACHED`] if none).
    to: Vec<(ObjectId, Vec<u32>)>,
}

/// The distance of a cell from which no moves lead to the point.
const UNREACHED: u32 = u32::MAX;

impl Paths {
    /// Per object, its distance in moves to `cell`, if it was laid.
    fn to(&self, cell: ObjectId) -> Option<&[u32]> {
        self.to
            .iter()
            .find(|&&(c, _)| c == cell)
            .map(|(_, d)| &d[..])
    }
}

impl Grid {
    pub fn new(config: &SpatialConfig, problem: &Problem) -> Result<Grid, GridError> {
        let n = problem.objects.len();
        let mut adjacent: Vec<Vec<(ObjectId, i32, i32)>> = vec![Vec::new(); n];
        let mut is_cell = vec![false; n];
        for atom in &problem.init {
            for s in config
                .steps
                .iter()
                .filter(|s| s.predicate == atom.predicate)
            {
                let (a, b) = (atom.args[s.from], atom.args[s.to]);
                adjacent[a].push((b, s.dx, s.dy));
                adjacent[b].push((a, -s.dx, -s.dy));
                is_cell[a] = true;
                is_cell[b] = true;
            }
        }
        let goal_cells: Vec<ObjectId> = config
            .goal
            .as_ref()
            .map_or(Vec::new(), |g| goal_arguments(problem, g.predicate, g.cell));
        if goal_cells.len() > 1 {
            return Err(GridError::ManyGoalCells {
                count: goal_cells.len(),
            });
        }
        let goal_cell = goal_cells.first().copied();
        let anchor = goal_cell
            .filter(|&c| is_cell[c])
            .or_else(|| is_cell.iter().position(|&c| c));
        let mut raw: Vec<Option<(i64, i64)>> = vec![None; n];
        if let Some(anchor) = anchor {
            raw[anchor] = Some((0, 0));
            let mut queue = VecDeque::from([anchor]);
            while let Some(c) = queue.pop_front() {
                let (x, y) = raw[c].expect("queued cells are placed");
                for &(d, dx, dy) in &adjacent[c] {
                    let at = (x + i64::from(dx), y + i64::from(dy));
                    match raw[d] {
                        None => {
                            raw[d] = Some(at);
                            queue.push_back(d);
                        }
                        Some(p) if p != at => {
                            return Err(GridError::Inconsistent {
                                cell: problem.objects[d].name.clone(),
                            })
                        }
                        Some(_) => {}
                    }
                }
            }
        }
        let placed = || raw.iter().flatten();
        let (min_x, max_x) = (
            placed().map(|p| p.0).min().unwrap_or(0),
            placed().map(|p| p.0).max().unwrap_or(0),
        );
        let (min_y, max_y) = (
            placed().map(|p| p.1).min().unwrap_or(0),
            placed().map(|p| p.1).max().unwrap_or(0),
        );
        let side = (max_x - min_x + 1).max(max_y - min_y + 1).max(1) as usize;
        let scale = side as f32;
        let coords: Vec<Option<(f32, f32)>> = raw
            .iter()
            .map(|p| p.map(|(x, y)| ((x - min_x) as f32 / scale, (y - min_y) as f32 / scale)))
            .collect();
        let (targets, target_cells) = match &config.targets {
            None => (Vec::new(), Vec::new()),
            Some(t) => {
                let mut targets = goal_arguments(problem, t.predicate, t.object);
                let cell_of = |o: ObjectId| {
                    problem
                        .init
                        .iter()
                        .find(|a| a.predicate == t.located_by && a.args[t.located_object] == o)
                        .map(|a| a.args[t.located_cell])
                };
                targets.sort_by_key(|&o| (cell_of(o).and_then(|c| raw[c]).map(|(x, y)| (y, x)), o));
                let cells = targets.iter().map(|&o| cell_of(o)).collect();
                (targets, cells)
            }
        };
        let agent = config.goal.as_ref().and_then(|g| {
            problem
                .goal
                .iter()
                .find(|l| l.positive && l.atom.predicate == g.predicate)
                .map(|l| (l.atom.clone(), g.cell))
        });
        let cells = raw
            .iter()
            .map(|p| p.map(|(x, y)| (x - min_x, y - min_y)))
            .collect();
        let neighbours = adjacent
            .into_iter()
            .map(|a| {
                let mut cells: Vec<ObjectId> = a.into_iter().map(|(c, _, _)| c).collect();
                cells.sort_unstable();
                cells.dedup();
                cells
            })
            .collect();
        Ok(Grid {
            coords,
            side,
            goal_cell,
            cells,
            agent,
            targets,
            target_cells,
            neighbours,
            paths: None,
        })
    }
}

impl Grid {
    /// Writes the descriptors of cell `to` seen from object `from` under `scale` into `out`
    /// ([`SpatialScale::descriptors`]), all zeros when either has no coordinates; the
    /// scale-free `step` is left at zero ([`Grid::steps`] belongs to the agent's state).
    pub fn describe(
        &self,
        scale: SpatialScale,
        from: ObjectId,
        to: Option<ObjectId>,
        out: &mut [f32],
    ) {
        out.fill(0.0);
        match scale {
            SpatialScale::Side => {
                let (Some((x, y)), Some((tx, ty))) =
                    (self.coords[from], to.and_then(|t| self.coords[t]))
                else {
                    return;
                };
                let (dx, dy) = (tx - x, ty - y);
                out.copy_from_slice(&[dx, dy, (dx * dx + dy * dy).sqrt(), dy.atan2(dx)]);
            }
            SpatialScale::Cells { horizon, .. } => {
                let (Some((x, y)), Some((tx, ty))) =
                    (self.cells[from], to.and_then(|t| self.cells[t]))
                else {
                    return;
                };
                let (dx, dy) = ((tx - x) as f32, (ty - y) as f32);
                let h = horizon as f32;
                let capped = |d: f32| d.clamp(-h, h) / h;
                let length = (dx * dx + dy * dy).sqrt();
                let unit = |d: f32| if length > 0.0 { d / length } else { 0.0 };
                out.copy_from_slice(&[
                    dx.signum() * f32::from(dx != 0.0),
                    dy.signum() * f32::from(dy != 0.0),
                    capped(dx),
                    capped(dy),
                    (dx.abs() + dy.abs()).min(h) / h,
                    unit(dx),
                    unit(dy),
                    0.0,
                ]);
            }
        }
    }

    /// Lays the distances in moves of the agent ([`SpatialConfig::entries`], whose guards
    /// are read in `problem`'s initial state) from every cell to each cell of `cells`: a
    /// move from a cell to its neighbour in a direction is open when the guards of some move
    /// in that direction hold at the neighbour; the distance to a cell is the fewest open
    /// moves to the cell or to one of its neighbours (a target is scanned from beside it, and
    /// may lie where the agent cannot go). Nothing is laid without entries.
    ///
    /// Rationale: counted in cells, `step` says a move nearer is one that leaves an obstacle
    /// between the agent and its goal, and a policy that follows it walks into the pocket
    /// behind the obstacle; counted in moves it says which neighbour starts a shortest path,
    /// at any size. Each distance is one breadth-first pass over the problem's cells, laid
    /// once per problem.
    pub fn lay_paths(&mut self, entries: &[Entry], problem: &Problem, cells: &[ObjectId]) {
        if entries.is_empty() {
            return;
        }
        let guards: std::collections::HashSet<GroundAtomRef<'_>> = problem
            .init
            .iter()
            .filter(|a| {
                entries
                    .iter()
                    .flat_map(|e| &e.guards)
                    .any(|g| g.0 == a.predicate)
            })
            .collect();
        let open = |next: ObjectId, (dx, dy): (i64, i64)| {
            entries
                .iter()
                .filter(|e| (i64::from(e.direction.0), i64::from(e.direction.1)) == (dx, dy))
                .any(|e| {
                    e.guards.iter().all(|(predicate, args)| {
                        let args: Vec<ObjectId> = args.iter().map(|a| a.unwrap_or(next)).collect();
                        guards.contains(&GroundAtomRef {
                            predicate: *predicate,
                            args: &args,
                        })
                    })
                })
        };
        let exits: Vec<Vec<ObjectId>> = (0..self.cells.len())
            .map(|from| {
                let Some((x, y)) = self.cells[from] else {
                    return Vec::new();
                };
                self.neighbours[from]
                    .iter()
                    .copied()
                    .filter(|&next| {
                        self.cells[next].is_some_and(|(nx, ny)| open(next, (nx - x, ny - y)))
                    })
                    .collect()
            })
            .collect();
        let mut to: Vec<(ObjectId, Vec<u32>)> = Vec::new();
        for &cell in cells {
            if to.iter().any(|&(c, _)| c == cell) {
                continue;
            }
            let mut distance = vec![UNREACHED; self.cells.len()];
            distance[cell] = 0;
            let mut queue = VecDeque::from([cell]);
            while let Some(c) = queue.pop_front() {
                for &from in &self.neighbours[c] {
                    if distance[from] == UNREACHED && (c == cell || exits[from].contains(&c)) {
                        distance[from] = distance[c] + 1;
                        queue.push_back(from);
                    }
                }
            }
            to.push((cell, distance));
        }
        self.paths = Some(Paths { exits, to });
    }

    /// How much nearer to cell `to` a step of the agent from cell `agent` to its neighbour
    /// `next` brings it: in moves when [`Grid::lay_paths`] laid `to` and reaches it from
    /// `agent` (`-1` for a move that is not open), else in Manhattan cells; `None` when the
    /// cells have no coordinates.
    fn step(&self, agent: ObjectId, next: ObjectId, to: ObjectId) -> Option<f32> {
        let laid = self.paths.as_ref().and_then(|p| {
            let distance = p.to(to)?;
            (distance[agent] != UNREACHED).then_some((p, distance))
        });
        if let Some((paths, distance)) = laid {
            let open = paths.exits[agent].contains(&next) && distance[next] != UNREACHED;
            return Some(if open {
                distance[agent] as f32 - distance[next] as f32
            } else {
                -1.0
            });
        }
        Some(self.manhattan(agent, to)? as f32 - self.manhattan(next, to)? as f32)
    }

    /// The Manhattan distance in cells between the cells of `a` and `b`, if both have one.
    fn manhattan(&self, a: ObjectId, b: ObjectId) -> Option<u64> {
        let ((x, y), (tx, ty)) = (self.cells[a]?, self.cells[b]?);
        Some(x.abs_diff(tx) + y.abs_diff(ty))
    }

    /// Per neighbour of the agent's cell `agent` with coordinates: how much nearer to cell
    /// `to` a step to it brings the agent ([`Grid::step`]).
    pub fn steps(
        &self,
        agent: ObjectId,
        to: ObjectId,
    ) -> impl Iterator<Item = (ObjectId, f32)> + '_ {
        self.neighbours[agent]
            .iter()
            .filter_map(move |&next| Some((next, self.step(agent, next, to)?)))
    }

    /// Per heading `(constant, (dx, dy))` ([`SpatialConfig::headings`]) whose neighbour of
    /// the agent's cell lies in the grid: the constant, and how much nearer to cell `to` a
    /// step to that neighbour brings the agent ([`Grid::step`]).
    pub fn heading_steps<'a>(
        &'a self,
        agent: ObjectId,
        to: ObjectId,
        headings: &'a [(ObjectId, (i32, i32))],
    ) -> impl Iterator<Item = (ObjectId, f32)> + 'a {
        headings.iter().filter_map(move |&(c, (dx, dy))| {
            let (x, y) = self.cells[agent]?;
            let at = (x + i64::from(dx), y + i64::from(dy));
            let next = *self.neighbours[agent]
                .iter()
                .find(|&&next| self.cells[next] == Some(at))?;
            Some((c, self.step(agent, next, to)?))
        })
    }

    /// The agent's cell if `atom` places it: it agrees with the goal atom that names the goal
    /// cell on every argument but the cell.
    pub fn agent_cell(&self, atom: GroundAtomRef<'_>) -> Option<ObjectId> {
        let (pattern, cell) = self.agent.as_ref()?;
        let same = atom.predicate == pattern.predicate
            && atom.args.len() == pattern.args.len()
            && (0..atom.args.len()).all(|i| i == *cell || atom.args[i] == pattern.args[i]);
        same.then(|| atom.args[*cell])
    }

    /// The cells of the targets that are not `done`, nearest first from `agent`'s cell
    /// (in moves where [`Grid::lay_paths`] laid the target's cell, else in Manhattan cells;
    /// `cell_of` gives a target's cell), ties and targets without a distance in the order of
    /// `targets`.
    ///
    /// Rationale: a policy that reads the nearest open targets in fixed slots reads a mission
    /// of any number of targets the way it read its training missions, and the slot it should
    /// head for is the first; slots in the problem's order would tie the policy to the count
    /// it was trained with and leave it to find the nearest open target itself.
    pub fn open_targets(
        &self,
        agent: Option<ObjectId>,
        done: impl Fn(ObjectId) -> bool,
        cell_of: impl Fn(usize) -> Option<ObjectId>,
    ) -> Vec<Option<ObjectId>> {
        let mut open: Vec<(u64, usize, Option<ObjectId>)> = self
            .targets
            .iter()
            .enumerate()
            .filter(|&(_, &t)| !done(t))
            .map(|(i, _)| {
                let cell = cell_of(i);
                let laid = self.paths.as_ref().and_then(|p| Some(p.to(cell?)?[agent?]));
                let distance = match laid {
                    Some(UNREACHED) => u64::MAX,
                    Some(d) => u64::from(d),
                    None => agent
                        .zip(cell)
                        .and_then(|(a, c)| self.manhattan(a, c))
                        .unwrap_or(u64::MAX),
                };
                (distance, i, cell)
            })
            .collect();
        open.sort_unstable_by_key(|&(d, i, _)| (d, i));
        open.into_iter().map(|(_, _, c)| c).collect()
    }
}

/// The distinct objects at argument `position` of the positive goal atoms of `predicate`, in
/// id order.
fn goal_arguments(problem: &Problem, predicate: PredicateId, position: usize) -> Vec<ObjectId> {
    let mut objects: Vec<ObjectId> = problem
        .goal
        .iter()
        .filter(|l| l.positive && l.atom.predicate == predicate)
        .map(|l| l.atom.args[position])
        .collect();
    objects.sort_unstable();
    objects.dedup();
    objects
}
