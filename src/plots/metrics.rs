//! Reading a run's `metrics.jsonl`: one JSON object a line, one line an iteration, as `gasp
//! train` writes them.
//!
//! Every field of the format is required and checked (whole numbers, fractions from 0 to 1,
//! numbers; the `eval_*` fields may be `null`, on iterations without an evaluation); fields
//! beyond the format are ignored. Only the fields the figures draw are kept. A bad line is an
//! error naming `file:line` and the field. Blank lines are skipped.
//!
//! Invariant: the iterations kept have strictly increasing numbers.
//!
//! Rationale: a last line cut short inside its JSON (no newline after it, and the text ends
//! before the object does) is skipped, not refused: `gasp train` replaces the file atomically,
//! but a copy of a run still being made (rsync from a cluster, say) can end in the middle of
//! a line. Any other bad line, the last one included, is an error.

use serde_json::{Map, Value};

use super::PlotError;

/// What the figures draw of one iteration.
#[derive(Clone, Debug, PartialEq)]
pub struct Iteration {
    pub iteration: u64,
    /// The curriculum's size (with random sizes, the largest drawn).
    pub size: u64,
    pub train_success: f64,
    pub train_mean_reward: f64,
    pub eval_success: Option<f64>,
    pub eval_mean_reward: Option<f64>,
    pub eval_plan_length: Option<f64>,
    pub eval_larger_success: Option<f64>,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub kl: f64,
    pub entropy: f64,
    /// Environment steps of this iteration alone.
    pub env_steps: u64,
    pub steps_per_s: f64,
    /// Seconds since the run started.
    pub elapsed_s: f64,
}

/// A metrics file read.
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    /// At least one.
    pub iterations: Vec<Iteration>,
    /// The 1-based number of a last line skipped as cut short (a live run writing it).
    pub partial_line: Option<usize>,
}

/// Reads the text of the metrics file `name`.
pub fn parse(name: &str, text: &str) -> Result<Metrics, PlotError> {
    let mut iterations: Vec<Iteration> = Vec::new();
    let mut partial_line = None;
    let lines: Vec<&str> = text.split('\n').collect();
    let last = lines.len() - 1;
    for (index, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let bad = |message: String| PlotError::Line {
            path: name.into(),
            line: index + 1,
            message,
        };
        let object = match serde_json::from_str::<Value>(line) {
            Ok(Value::Object(object)) => object,
            Ok(other) => {
                return Err(bad(format!(
                    "expected a JSON object, found {}",
                    kind(&other)
                )))
            }
            Err(e) if index == last && e.classify() == serde_json::error::Category::Eof => {
                partial_line = Some(index + 1);
                continue;
            }
            Err(e) => return Err(bad(json_error(&e))),
        };
        let it = iteration(&Fields(&object)).map_err(bad)?;
        if let Some(before) = iterations.last() {
            if it.iteration <= before.iteration {
                return Err(bad(format!(
                    "iteration {} after iteration {}: iterations must increase",
                    it.iteration, before.iteration
                )));
            }
        }
        iterations.push(it);
    }
    if iterations.is_empty() {
        return Err(PlotError::Empty { path: name.into() });
    }
    Ok(Metrics {
        iterations,
        partial_line,
    })
}

/// serde_json's message with its position as a column of the line (its "line 1" is the
/// file's line already named).
fn json_error(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let message = text.split(" at line ").next().unwrap_or(&text);
    format!("invalid JSON at column {}: {message}", e.column())
}

/// The iteration of a line, its fields checked in the order of the format.
fn iteration(f: &Fields) -> Result<Iteration, String> {
    let iteration = f.whole("iteration")?;
    let size = f.whole("size")?;
    f.whole("size_min")?;
    f.whole("episodes")?;
    let train_success = f.fraction("train_success")?;
    let train_mean_reward = f.number("train_mean_reward")?;
    f.optional("eval_size", Fields::whole)?;
    let eval_success = f.optional("eval_success", Fields::fraction)?;
    let eval_mean_reward = f.optional("eval_mean_reward", Fields::number)?;
    let eval_plan_length = f.optional("eval_plan_length", Fields::number)?;
    f.optional("eval_larger_size", Fields::whole)?;
    let eval_larger_success = f.optional("eval_larger_success", Fields::fraction)?;
    f.optional("eval_larger_mean_reward", Fields::number)?;
    f.optional("eval_larger_plan_length", Fields::number)?;
    let policy_loss = f.number("policy_loss")?;
    let value_loss = f.number("value_loss")?;
    let kl = f.number("kl")?;
    let entropy = f.number("entropy")?;
    f.whole("gradient_steps")?;
    let env_steps = f.whole("env_steps")?;
    let steps_per_s = f.number("steps_per_s")?;
    f.number("wall_s")?;
    let elapsed_s = f.number("elapsed_s")?;
    Ok(Iteration {
        iteration,
        size,
        train_success,
        train_mean_reward,
        eval_success,
        eval_mean_reward,
        eval_plan_length,
        eval_larger_success,
        policy_loss,
        value_loss,
        kl,
        entropy,
        env_steps,
        steps_per_s,
        elapsed_s,
    })
}

/// The fields of one line; each getter's error names the field.
struct Fields<'a>(&'a Map<String, Value>);

impl Fields<'_> {
    fn get(&self, name: &str) -> Result<&Value, String> {
        self.0
            .get(name)
            .ok_or_else(|| format!("missing field `{name}`"))
    }

    fn number(&self, name: &str) -> Result<f64, String> {
        let value = self.get(name)?;
        value
            .as_f64()
            .ok_or_else(|| format!("field `{name}`: expected a number, found {}", kind(value)))
    }

    fn whole(&self, name: &str) -> Result<u64, String> {
        let value = self.get(name)?;
        value.as_u64().ok_or_else(|| {
            format!(
                "field `{name}`: expected a whole number (0 or more), found {}",
                kind(value)
            )
        })
    }

    fn fraction(&self, name: &str) -> Result<f64, String> {
        let value = self.number(name)?;
        if (0.0..=1.0).contains(&value) {
            Ok(value)
        } else {
            Err(format!(
                "field `{name}`: expected a fraction from 0 to 1, found {value}"
            ))
        }
    }

    /// `get` of a field that may be `null` (but not missing).
    fn optional<T>(
        &self,
        name: &str,
        get: fn(&Self, &str) -> Result<T, String>,
    ) -> Result<Option<T>, String> {
        match self.get(name)? {
            Value::Null => Ok(None),
            _ => get(self, name).map(Some),
        }
    }
}

/// What a JSON value is, for messages; a number is shown.
fn kind(value: &Value) -> String {
    match value {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(_) => "a string".into(),
        Value::Array(_) => "an array".into(),
        Value::Object(_) => "an object".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A valid line of iteration `n`, evaluated, with `edits` applied: `(field, Some(json))`
    /// sets a field to the JSON text, `(field, None)` removes it.
    fn line(n: u64, edits: &[(&str, Option<&str>)]) -> String {
        let mut object: Map<String, Value> = serde_json::from_str(&format!(
            r#"{{"iteration": {n}, "size": 5, "size_min": 5, "episodes": 32,
                "train_success": 0.5, "train_mean_reward": -1.5,
                "eval_size": 5, "eval_success": 0.25, "eval_mean_reward": -2.0,
                "eval_plan_length": 12.5, "eval_larger_size": 20, "eval_larger_success": 0.0,
                "eval_larger_mean_reward": -9.0, "eval_larger_plan_length": null,
                "policy_loss": 0.1, "value_loss": 2.0, "kl": 0.01, "entropy": 1.2,
                "gradient_steps": 8, "env_steps": 640, "steps_per_s": 320.0,
                "wall_s": 2.0, "elapsed_s": {}}}"#,
            2 * (n + 1)
        ))
        .unwrap();
        for (field, value) in edits {
            match value {
                Some(json) => object.insert(field.to_string(), serde_json::from_str(json).unwrap()),
                None => object.remove(*field),
            };
        }
        Value::Object(object).to_string()
    }

    fn lines(lines: &[String]) -> String {
        lines.iter().map(|l| format!("{l}\n")).collect()
    }

    /// What a file reads as: the iteration numbers and the skipped line, or the error.
    fn check(input: &str, expected: &str) {
        let got = match parse("m.jsonl", input) {
            Ok(m) => {
                let numbers: Vec<String> = m
                    .iterations
                    .iter()
                    .map(|it| it.iteration.to_string())
                    .collect();
                match m.partial_line {
                    Some(line) => format!("{}; skipped {line}", numbers.join(",")),
                    None => numbers.join(","),
                }
            }
            Err(e) => e.to_string(),
        };
        assert_eq!(got, expected, "input:\n{input}");
    }

    #[test]
    fn reads_the_iterations() {
        let cases: Vec<(String, &str)> = vec![
            (lines(&[line(0, &[]), line(1, &[])]), "0,1"),
            (line(0, &[]), "0"),
            (lines(&[line(0, &[]), String::new(), line(2, &[])]), "0,2"),
            (lines(&[line(0, &[])]).replace('\n', "\r\n"), "0"),
            (lines(&[line(0, &[("extra", Some("[1, \"x\"]"))])]), "0"),
            (
                lines(&[line(
                    0,
                    &[
                        ("eval_size", Some("null")),
                        ("eval_success", Some("null")),
                        ("eval_mean_reward", Some("null")),
                        ("eval_plan_length", Some("null")),
                        ("eval_larger_size", Some("null")),
                        ("eval_larger_success", Some("null")),
                        ("eval_larger_mean_reward", Some("null")),
                    ],
                )]),
                "0",
            ),
            (lines(&[line(0, &[("kl", Some("-3e-2"))])]), "0"),
        ];
        for (input, expected) in &cases {
            check(input, expected);
        }
    }

    #[test]
    fn skips_only_a_last_line_cut_short() {
        let whole = lines(&[line(0, &[]), line(1, &[])]);
        let cut = &line(2, &[])[..40];
        check(&format!("{whole}{cut}"), "0,1; skipped 3");
        check(
            &format!("{whole}{cut}\n"),
            "m.jsonl:3: invalid JSON at column 40: EOF while parsing an object",
        );
        check(
            &format!("{cut}\n{whole}"),
            "m.jsonl:1: invalid JSON at column 40: EOF while parsing an object",
        );
        check(cut, "m.jsonl: no iterations");
        check(
            &format!("{whole}{}", line(2, &[("kl", None)])),
            "m.jsonl:3: missing field `kl`",
        );
    }

    #[test]
    fn refuses_bad_lines() {
        let cases: Vec<(String, &str)> = vec![
            (String::new(), "m.jsonl: no iterations"),
            ("\n\n".into(), "m.jsonl: no iterations"),
            (
                lines(&[line(0, &[]), line(1, &[("entropy", None)])]),
                "m.jsonl:2: missing field `entropy`",
            ),
            (
                lines(&[line(0, &[("kl", Some("\"x\""))])]),
                "m.jsonl:1: field `kl`: expected a number, found a string",
            ),
            (
                lines(&[line(0, &[("policy_loss", Some("null"))])]),
                "m.jsonl:1: field `policy_loss`: expected a number, found null",
            ),
            (
                lines(&[line(0, &[("size", Some("2.5"))])]),
                "m.jsonl:1: field `size`: expected a whole number (0 or more), found 2.5",
            ),
            (
                lines(&[line(0, &[("iteration", Some("-1"))])]),
                "m.jsonl:1: field `iteration`: expected a whole number (0 or more), found -1",
            ),
            (
                lines(&[line(0, &[("gradient_steps", Some("true"))])]),
                "m.jsonl:1: field `gradient_steps`: expected a whole number (0 or more), \
                 found true",
            ),
            (
                lines(&[line(0, &[("eval_size", None)])]),
                "m.jsonl:1: missing field `eval_size`",
            ),
            (
                lines(&[line(0, &[("eval_larger_size", Some("3.5"))])]),
                "m.jsonl:1: field `eval_larger_size`: expected a whole number (0 or more), \
                 found 3.5",
            ),
            (
                lines(&[line(0, &[("train_success", Some("1.5"))])]),
                "m.jsonl:1: field `train_success`: expected a fraction from 0 to 1, found 1.5",
            ),
            (
                lines(&[line(0, &[("eval_success", Some("-0.5"))])]),
                "m.jsonl:1: field `eval_success`: expected a fraction from 0 to 1, found -0.5",
            ),
            (
                lines(&[line(0, &[("wall_s", Some("{}"))])]),
                "m.jsonl:1: field `wall_s`: expected a number, found an object",
            ),
            (
                "[1, 2]\n".into(),
                "m.jsonl:1: expected a JSON object, found an array",
            ),
            (
                "{\"iteration\": 0,}\n".into(),
                "m.jsonl:1: invalid JSON at column 17: trailing comma",
            ),
            (
                lines(&[line(1, &[]), line(1, &[])]),
                "m.jsonl:2: iteration 1 after iteration 1: iterations must increase",
            ),
            (
                lines(&[line(3, &[]), String::new(), line(2, &[])]),
                "m.jsonl:3: iteration 2 after iteration 3: iterations must increase",
            ),
        ];
        for (input, expected) in &cases {
            check(input, expected);
        }
    }
}
