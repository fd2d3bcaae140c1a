//! A grid sidecar's content as a checkpoint records it: predicates by name, arguments by
//! position, under the sidecar's own keys (`step`, `goal`, `targets`).
//!
//! Rationale: a [`SpatialConfig`] holds predicate indices, which mean something only beside
//! the domain it was parsed against. By names the record resolves against any domain file of
//! the same structure, and a sidecar given beside it is compared key by key, so that a
//! disagreement is named in the sidecar's terms. Steps are compared as a set: the coordinates
//! a problem's cells get do not depend on the order of the steps.

use gasp_compiler::{excerpt, Domain, PredicateId};
use serde::{Deserialize, Serialize};

use super::spatial::{GoalCell, SpatialConfig, Step, Targets, MAX_SLOTS};

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpatialSpec {
    pub step: Vec<StepSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<GoalSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub targets: Option<TargetsSpec>,
}

/// A `[[step]]`: the fact `(predicate ...)` puts argument `to` one step of `(dx, dy)` from
/// argument `from`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepSpec {
    pub predicate: String,
    pub from: usize,
    pub to: usize,
    pub dx: i32,
    pub dy: i32,
}

/// The `[goal]`: argument `cell` of the goal atom of `predicate` is the goal cell.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    pub predicate: String,
    pub cell: usize,
}

/// The `[targets]` ([`Targets`]).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetsSpec {
    pub predicate: String,
    pub object: usize,
    pub located_by: String,
    pub located_object: usize,
    pub located_cell: usize,
    pub slots: usize,
}

/// Why a recorded specification does not apply to a domain.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SpecError {
    #[error(
        "spatial specification names predicate `{}`, which domain `{}` does not declare",
        excerpt(.predicate),
        excerpt(.domain)
    )]
    UnknownPredicate { predicate: String, domain: String },
    #[error(
        "spatial specification names argument {position} of `{}`, which has {arity} argument{}",
        excerpt(.predicate),
        if *.arity == 1 { "" } else { "s" }
    )]
    Position {
        predicate: String,
        position: usize,
        arity: usize,
    },
    #[error(
        "spatial specification's step `{}` goes from argument {position} to the same argument",
        excerpt(.predicate)
    )]
    SameArgument { predicate: String, position: usize },
    #[error(
        "spatial specification asks for {slots} target slots; from 1 to {MAX_SLOTS} are allowed"
    )]
    Slots { slots: usize },
}

/// How a sidecar disagrees with the specification a checkpoint was trained with.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SpatialDifference {
    #[error(
        "the sidecar says step `{}` from {from} to {to} is ({}, {}); the checkpoint was trained \
         with ({}, {})",
        excerpt(.predicate), .sidecar.0, .sidecar.1, .trained.0, .trained.1
    )]
    StepOffset {
        predicate: String,
        from: usize,
        to: usize,
        sidecar: (i32, i32),
        trained: (i32, i32),
    },
    #[error(
        "the sidecar says step `{}` from {from} to {to} is ({}, {}); the checkpoint was trained \
         without that step",
        excerpt(.predicate), .offset.0, .offset.1
    )]
    StepExtra {
        predicate: String,
        from: usize,
        to: usize,
        offset: (i32, i32),
    },
    #[error(
        "the sidecar has no step `{}` from {from} to {to}; the checkpoint was trained with it, \
         of ({}, {})",
        excerpt(.predicate), .offset.0, .offset.1
    )]
    StepMissing {
        predicate: String,
        from: usize,
        to: usize,
        offset: (i32, i32),
    },
    /// `sidecar` and `trained` are the first key of `section` whose values differ, as TOML.
    #[error(
        "the sidecar says `[{section}] {sidecar}`; the checkpoint was trained with `{trained}`"
    )]
    Key {
        section: &'static str,
        sidecar: String,
        trained: String,
    },
    #[error(
        "the sidecar has no `[{section}]`; the checkpoint was trained with `[{section}] {trained}`"
    )]
    SectionMissing {
        section: &'static str,
        trained: String,
    },
    #[error(
        "the sidecar has `[{section}] {sidecar}`; the checkpoint was trained without a \
         `[{section}]`"
    )]
    SectionExtra {
        section: &'static str,
        sidecar: String,
    },
    #[error(
        "the sidecar lays the domain out on a grid; the checkpoint was trained without a sidecar"
    )]
    Ungridded,
}

/// A sidecar section's keys and values, as TOML, in the sidecar's order.
trait Section {
    fn keys(&self) -> Vec<(&'static str, String)>;
}

fn string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

impl Section for GoalSpec {
    fn keys(&self) -> Vec<(&'static str, String)> {
        vec![
            ("predicate", string(&self.predicate)),
            ("cell", self.cell.to_string()),
        ]
    }
}

impl Section for TargetsSpec {
    fn keys(&self) -> Vec<(&'static str, String)> {
        vec![
            ("predicate", string(&self.predicate)),
            ("object", self.object.to_string()),
            ("located_by", string(&self.located_by)),
            ("located_object", self.located_object.to_string()),
            ("located_cell", self.located_cell.to_string()),
            ("slots", self.slots.to_string()),
        ]
    }
}

/// A section as one line of TOML keys: `predicate = "at", cell = 1`.
fn line(keys: &[(&str, String)]) -> String {
    keys.iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// How `section` of the sidecar (`ours`) differs from the trained one's (`theirs`).
fn section_difference<T: Section>(
    section: &'static str,
    ours: Option<&T>,
    theirs: Option<&T>,
) -> Option<SpatialDifference> {
    match (ours, theirs) {
        (None, None) => None,
        (Some(a), Some(b)) => a
            .keys()
            .into_iter()
            .zip(b.keys())
            .find(|(x, y)| x != y)
            .map(|(x, y)| SpatialDifference::Key {
                section,
                sidecar: line(&[x]),
                trained: line(&[y]),
            }),
        (None, Some(b)) => Some(SpatialDifference::SectionMissing {
            section,
            trained: line(&b.keys()),
        }),
        (Some(a), None) => Some(SpatialDifference::SectionExtra {
            section,
            sidecar: line(&a.keys()),
        }),
    }
}

impl SpatialSpec {
    /// What `config`, parsed against `domain`, says.
    pub fn of(config: &SpatialConfig, domain: &Domain) -> SpatialSpec {
        let name = |p: PredicateId| domain.predicates[p].name.clone();
        SpatialSpec {
            step: config
                .steps
                .iter()
                .map(|s| StepSpec {
                    predicate: name(s.predicate),
                    from: s.from,
                    to: s.to,
                    dx: s.dx,
                    dy: s.dy,
                })
                .collect(),
            goal: config.goal.as_ref().map(|g| GoalSpec {
                predicate: name(g.predicate),
                cell: g.cell,
            }),
            targets: config.targets.as_ref().map(|t| TargetsSpec {
                predicate: name(t.predicate),
                object: t.object,
                located_by: name(t.located_by),
                located_object: t.located_object,
                located_cell: t.located_cell,
                slots: t.slots,
            }),
        }
    }

    /// The configuration this specification makes of `domain`, checked as a sidecar is: every
    /// predicate must exist, every argument position be within its arity, a step's two
    /// arguments differ and the slots be from 1 to [`MAX_SLOTS`].
    pub fn resolve(&self, domain: &Domain) -> Result<SpatialConfig, SpecError> {
        let predicate = |name: &str| -> Result<PredicateId, SpecError> {
            domain
                .predicates
                .iter()
                .position(|p| p.name == name)
                .ok_or_else(|| SpecError::UnknownPredicate {
                    predicate: name.to_string(),
                    domain: domain.name.clone(),
                })
        };
        let position = |p: PredicateId, position: usize| -> Result<usize, SpecError> {
            let arity = domain.predicates[p].arity();
            if position < arity {
                Ok(position)
            } else {
                Err(SpecError::Position {
                    predicate: domain.predicates[p].name.clone(),
                    position,
                    arity,
                })
            }
        };
        let mut steps = Vec::with_capacity(self.step.len());
        for s in &self.step {
            let p = predicate(&s.predicate)?;
            let (from, to) = (position(p, s.from)?, position(p, s.to)?);
            if from == to {
                return Err(SpecError::SameArgument {
                    predicate: s.predicate.clone(),
                    position: from,
                });
            }
            steps.push(Step {
                predicate: p,
                from,
                to,
                dx: s.dx,
                dy: s.dy,
            });
        }
        let goal = self
            .goal
            .as_ref()
            .map(|g| -> Result<GoalCell, SpecError> {
                let p = predicate(&g.predicate)?;
                Ok(GoalCell {
                    predicate: p,
                    cell: position(p, g.cell)?,
                })
            })
            .transpose()?;
        let targets = self
            .targets
            .as_ref()
            .map(|t| -> Result<Targets, SpecError> {
                let p = predicate(&t.predicate)?;
                let l = predicate(&t.located_by)?;
                if t.slots == 0 || t.slots > MAX_SLOTS {
                    return Err(SpecError::Slots { slots: t.slots });
                }
                Ok(Targets {
                    predicate: p,
                    object: position(p, t.object)?,
                    located_by: l,
                    located_object: position(l, t.located_object)?,
                    located_cell: position(l, t.located_cell)?,
                    slots: t.slots,
                })
            })
            .transpose()?;
        Ok(SpatialConfig {
            steps,
            goal,
            targets,
        })
    }

    /// How this specification, a sidecar's, disagrees with `trained`, the one a checkpoint
    /// was trained with (`None`: without a sidecar), or `None` if they agree.
    pub fn disagreement(&self, trained: Option<&SpatialSpec>) -> Option<SpatialDifference> {
        let Some(trained) = trained else {
            return Some(SpatialDifference::Ungridded);
        };
        let same_key = |a: &StepSpec, b: &StepSpec| {
            a.predicate == b.predicate && a.from == b.from && a.to == b.to
        };
        for s in &self.step {
            if trained.step.contains(s) {
                continue;
            }
            return Some(match trained.step.iter().find(|t| same_key(s, t)) {
                Some(t) => SpatialDifference::StepOffset {
                    predicate: s.predicate.clone(),
                    from: s.from,
                    to: s.to,
                    sidecar: (s.dx, s.dy),
                    trained: (t.dx, t.dy),
                },
                None => SpatialDifference::StepExtra {
                    predicate: s.predicate.clone(),
                    from: s.from,
                    to: s.to,
                    offset: (s.dx, s.dy),
                },
            });
        }
        if let Some(t) = trained.step.iter().find(|t| !self.step.contains(t)) {
            return Some(SpatialDifference::StepMissing {
                predicate: t.predicate.clone(),
                from: t.from,
                to: t.to,
                offset: (t.dx, t.dy),
            });
        }
        section_difference("goal", self.goal.as_ref(), trained.goal.as_ref()).or_else(|| {
            section_difference("targets", self.targets.as_ref(), trained.targets.as_ref())
        })
    }
}

#[cfg(test)]
mod tests {
    use gasp_compiler::{load_domain, Domain, Source};

    use super::{SpatialDifference, SpatialSpec, SpecError};
    use crate::graph::fixtures::{SCAN, SCAN_SIDECAR, SIMPLE, SIMPLE_SIDECAR};
    use crate::graph::SpatialConfig;

    fn domain(pddl: &str) -> Domain {
        load_domain(&Source::new("d.pddl", pddl)).unwrap()
    }

    fn spec(domain: &Domain, sidecar: &str) -> SpatialSpec {
        let config = SpatialConfig::parse(&Source::new("d.toml", sidecar), domain).unwrap();
        SpatialSpec::of(&config, domain)
    }

    /// A sidecar's specification survives JSON and resolves, against the domain or a copy
    /// of it under another name, to the configuration the sidecar parses to.
    #[test]
    fn a_specification_round_trips_through_json_and_resolves_to_the_sidecars_config() {
        for (pddl, sidecar) in [(SIMPLE, SIMPLE_SIDECAR), (SCAN, SCAN_SIDECAR)] {
            let d = domain(pddl);
            let config = SpatialConfig::parse(&Source::new("d.toml", sidecar), &d).unwrap();
            let spec = SpatialSpec::of(&config, &d);
            let json = serde_json::to_string_pretty(&spec).unwrap();
            let back: SpatialSpec = serde_json::from_str(&json).unwrap();
            assert_eq!(back, spec);
            assert_eq!(back.resolve(&d).unwrap(), config);
            let copy = domain(&pddl.replacen("(domain ", "(domain my-copy-of-", 1));
            assert_eq!(back.resolve(&copy).unwrap(), config);
        }
    }

    /// A recorded specification that does not fit the domain is refused naming what it names.
    #[test]
    fn a_specification_that_does_not_fit_the_domain_is_refused() {
        let d = domain(SCAN);
        let base = spec(&d, SCAN_SIDECAR);
        let check = |edit: fn(&mut SpatialSpec), expected: SpecError| {
            let mut s = base.clone();
            edit(&mut s);
            assert_eq!(s.resolve(&d).unwrap_err(), expected);
        };
        check(
            |s| s.step[0].predicate = "north-of".into(),
            SpecError::UnknownPredicate {
                predicate: "north-of".into(),
                domain: "droneworld_scan".into(),
            },
        );
        check(
            |s| s.goal.as_mut().unwrap().cell = 2,
            SpecError::Position {
                predicate: "at".into(),
                position: 2,
                arity: 2,
            },
        );
        check(
            |s| s.step[1].to = 0,
            SpecError::SameArgument {
                predicate: "adjacent-south".into(),
                position: 0,
            },
        );
        check(
            |s| s.targets.as_mut().unwrap().slots = 0,
            SpecError::Slots { slots: 0 },
        );
        check(
            |s| s.targets.as_mut().unwrap().located_by = "where".into(),
            SpecError::UnknownPredicate {
                predicate: "where".into(),
                domain: "droneworld_scan".into(),
            },
        );
        assert_eq!(
            SpecError::Position {
                predicate: "at".into(),
                position: 2,
                arity: 2
            }
            .to_string(),
            "spatial specification names argument 2 of `at`, which has 2 arguments"
        );
    }

    /// Each way a sidecar can disagree with the specification a checkpoint was trained with,
    /// and the message naming it; the steps' order does not matter.
    #[test]
    fn a_sidecar_that_disagrees_with_the_trained_specification_is_named() {
        let d = domain(SIMPLE);
        let trained = spec(&d, SIMPLE_SIDECAR);
        let check = |sidecar: String, expected: Option<&str>| {
            let ours = spec(&d, &sidecar);
            let found = ours.disagreement(Some(&trained)).map(|e| e.to_string());
            assert_eq!(found.as_deref(), expected, "{sidecar}");
        };
        let parts = SIMPLE_SIDECAR.split("[[step]]").collect::<Vec<_>>();
        let mut shuffled = parts[0].to_string();
        for part in parts[1..].iter().rev() {
            shuffled.push_str("[[step]]");
            shuffled.push_str(part.split("# The goal").next().unwrap());
        }
        shuffled.push_str("[goal]\npredicate = \"at\"\ncell = 1\n");
        check(shuffled, None);
        check(
            SIMPLE_SIDECAR.replacen("dx = 0\ndy = 1", "dx = 0\ndy = -1", 1),
            Some(
                "the sidecar says step `north-of` from 1 to 0 is (0, -1); the checkpoint was \
                 trained with (0, 1)",
            ),
        );
        check(
            SIMPLE_SIDECAR.replacen("from = 1\nto = 0", "from = 0\nto = 1", 1),
            Some(
                "the sidecar says step `north-of` from 0 to 1 is (0, 1); the checkpoint was \
                 trained without that step",
            ),
        );
        let without_west = SIMPLE_SIDECAR.replace(
            "[[step]]\npredicate = \"west-of\"\nfrom = 1\nto = 0\ndx = -1\ndy = 0\n",
            "",
        );
        check(
            without_west,
            Some(
                "the sidecar has no step `west-of` from 1 to 0; the checkpoint was trained with \
                 it, of (-1, 0)",
            ),
        );
        check(
            SIMPLE_SIDECAR.replace("cell = 1", "cell = 0"),
            Some("the sidecar says `[goal] cell = 0`; the checkpoint was trained with `cell = 1`"),
        );
        let goal = SIMPLE_SIDECAR.find("[goal]").unwrap();
        check(
            SIMPLE_SIDECAR[..goal].to_string(),
            Some(
                "the sidecar has no `[goal]`; the checkpoint was trained with `[goal] predicate \
                 = \"at\", cell = 1`",
            ),
        );
        let ungoaled = spec(&d, &SIMPLE_SIDECAR[..goal]);
        assert_eq!(
            trained.disagreement(Some(&ungoaled)).unwrap().to_string(),
            "the sidecar has `[goal] predicate = \"at\", cell = 1`; the checkpoint was trained \
             without a `[goal]`"
        );
        assert_eq!(
            trained.disagreement(None),
            Some(SpatialDifference::Ungridded)
        );
        let s = domain(SCAN);
        let scan = spec(&s, SCAN_SIDECAR);
        let fewer = spec(&s, &SCAN_SIDECAR.replace("slots = 4", "slots = 3"));
        assert_eq!(
            fewer.disagreement(Some(&scan)).unwrap().to_string(),
            "the sidecar says `[targets] slots = 3`; the checkpoint was trained with `slots = 4`"
        );
    }
}
