//! CSV export of one topic, laid out the way pandas or a spreadsheet loads it.
//!
//! - **Long form for arrays of samples.** When a message holds arrays of one length (a signal's
//!   `torque_nm` and `angle_rad`, a trajectory's `t_s`, `tau`, …, a spectrum's `freq_hz` and
//!   `power`), or a list of records (`/pitcher/margins`' `margins`), or one array longer than
//!   [`WIDE_MAX`] values, those arrays become rows: one row per sample, with the sample index
//!   `i` and one column per array (`torque_nm`; `margins.name`, `margins.peak` for records).
//!   The message's other fields repeat on each of its rows. For `/hitter/signal`:
//!   `log_time_ns,swing,…,i,t_s,torque_nm,angle_rad`, then one row per sample.
//! - **One row per message otherwise** (scalar and per-sample topics): the log time first
//!   (`log_time_ns`), then the JSON fields flattened with dot notation, short arrays indexed
//!   (`coefficients.0` … `coefficients.3`).
//!
//! The layout is derived from the messages themselves, not from a fixed topic list: a field is
//! a sample column if it is one in any message of the topic. Columns are the union over all
//! messages (first appearance; a known topic's fields in the order of its table entry); a
//! field a message lacks, or a sample past the end of a shorter array, is an empty cell.
//! Numbers are written as in the JSON (shortest round-trip form), strings raw, `null` as an
//! empty cell. Quoting follows RFC 4180. Two passes over the topic (layout, then rows), each
//! decoding one message at a time.

use super::reader::{ReadError, Recording};
use super::topics;
use serde_json::Value;
use std::collections::{HashMap, HashSet};
use std::io::Write;

/// A single array longer than this becomes rows even when no other array has its length: as
/// columns it would make a table of more than 32 columns per array, which nobody reads.
pub const WIDE_MAX: usize = 32;

/// Errors of the export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{path}: no messages on topic `{topic}` (topics in the file: {available})")]
    NoSuchTopic {
        path: String,
        topic: String,
        available: String,
    },
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("writing the CSV failed: {0}")]
    Write(#[from] std::io::Error),
}

/// What the export wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExportReport {
    pub rows: usize,
    pub columns: usize,
    /// Messages exported.
    pub messages: usize,
    /// Long form (one row per sample).
    pub long: bool,
}

/// Flattens a JSON value into (dotted key, cell text) pairs, in order.
pub fn flatten(v: &Value) -> Vec<(String, String)> {
    let mut out = Vec::new();
    flatten_into("", v, &mut out);
    out
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

fn flatten_into(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                flatten_into(&join(prefix, k), x, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten_into(&join(prefix, &i.to_string()), x, out);
            }
        }
        Value::Null => out.push((prefix.to_string(), String::new())),
        Value::String(s) => out.push((prefix.to_string(), s.clone())),
        Value::Bool(b) => out.push((prefix.to_string(), b.to_string())),
        Value::Number(n) => out.push((prefix.to_string(), n.to_string())),
    }
}

/// One CSV cell, quoted when it holds a comma, a quote or a line break (RFC 4180).
pub fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The top-level fields of a message, in the topic table's order for a known topic (unknown
/// keys keep their order, last). A message that is not an object is one field named `""`.
fn fields<'a>(topic: &str, v: &'a Value) -> Vec<(&'a str, &'a Value)> {
    let Value::Object(m) = v else {
        return vec![("", v)];
    };
    let mut out: Vec<(&str, &Value)> = m.iter().map(|(k, x)| (k.as_str(), x)).collect();
    if let Some(t) = topics::topic(topic) {
        let pos = |k: &str| {
            t.fields
                .iter()
                .position(|f| f.name == k)
                .unwrap_or(usize::MAX)
        };
        out.sort_by_key(|(k, _)| pos(k)); // stable
    }
    out
}

/// The fields of one message whose arrays are its samples (see the module docs).
fn sample_fields<'a>(fs: &[(&'a str, &'a Value)]) -> Vec<&'a str> {
    let arrays: Vec<(&str, &Vec<Value>)> = fs
        .iter()
        .filter_map(|(k, v)| v.as_array().map(|a| (*k, a)))
        .filter(|(k, _)| !k.is_empty())
        .collect();
    // The largest group of two or more arrays of one length (≥ 2), the longer on a tie.
    let mut by_len: HashMap<usize, Vec<&str>> = HashMap::new();
    for (k, a) in &arrays {
        if a.len() >= 2 {
            by_len.entry(a.len()).or_default().push(k);
        }
    }
    if let Some((_, group)) = by_len
        .into_iter()
        .filter(|(_, g)| g.len() >= 2)
        .max_by_key(|(len, g)| (g.len(), *len))
    {
        return fs
            .iter()
            .map(|(k, _)| *k)
            .filter(|k| group.contains(k))
            .collect();
    }
    // A list of records, or one array too long for columns.
    let records = arrays
        .iter()
        .filter(|(_, a)| !a.is_empty() && a.iter().all(Value::is_object))
        .max_by_key(|(_, a)| a.len());
    if let Some((k, _)) = records {
        return vec![k];
    }
    arrays
        .iter()
        .filter(|(_, a)| a.len() > WIDE_MAX)
        .max_by_key(|(_, a)| a.len())
        .map(|(k, _)| vec![*k])
        .unwrap_or_default()
}

/// Columns in first-appearance order.
#[derive(Default)]
struct Columns {
    names: Vec<String>,
    seen: HashSet<String>,
}

impl Columns {
    fn add(&mut self, k: String) {
        if !self.seen.contains(&k) {
            self.seen.insert(k.clone());
            self.names.push(k);
        }
    }
}

/// What pass 1 learns about one top-level field.
#[derive(Default)]
struct FieldLayout {
    /// Columns as a per-message (wide) field.
    wide: Columns,
    /// Columns as a sample field (the flattened elements).
    long: Columns,
    sample: bool,
}

/// Flattens element `x` of sample field `field` (a scalar gives the column `field`).
fn flatten_element(field: &str, x: &Value) -> Vec<(String, String)> {
    let mut out = Vec::new();
    flatten_into(field, x, &mut out);
    out
}

fn flatten_field(field: &str, v: &Value) -> Vec<(String, String)> {
    let mut out = Vec::new();
    flatten_into(field, v, &mut out);
    out
}

/// Writes the messages of `topic` as CSV to `out`. See the module docs for the layout.
pub fn export_csv(
    rec: &Recording,
    topic: &str,
    out: &mut dyn Write,
) -> Result<ExportReport, ExportError> {
    if rec.count(topic) == 0 {
        let mut names: Vec<String> = rec
            .topics
            .iter()
            .map(|t| format!("{} ({})", t.name, t.messages))
            .collect();
        names.sort();
        return Err(ExportError::NoSuchTopic {
            path: rec.path.display().to_string(),
            topic: topic.to_string(),
            available: if names.is_empty() {
                "none".into()
            } else {
                names.join(", ")
            },
        });
    }
    // Pass 1: the layout.
    let mut order: Vec<String> = Vec::new();
    let mut layout: HashMap<String, FieldLayout> = HashMap::new();
    for item in rec.iter(Some(topic)) {
        let (_, _, v) = item?;
        let fs = fields(topic, &v);
        let samples = sample_fields(&fs);
        for (k, x) in &fs {
            let l = layout.entry(k.to_string()).or_insert_with(|| {
                order.push(k.to_string());
                FieldLayout::default()
            });
            l.sample |= samples.contains(k);
            for (c, _) in flatten_field(k, x) {
                l.wide.add(c);
            }
            if let Some(a) = x.as_array() {
                for e in a {
                    for (c, _) in flatten_element(k, e) {
                        l.long.add(c);
                    }
                }
            }
        }
    }
    // A known topic's fields in table order even when the first message lacked some.
    if let Some(t) = topics::topic(topic) {
        let pos = |k: &str| {
            t.fields
                .iter()
                .position(|f| f.name == k)
                .unwrap_or(usize::MAX)
        };
        order.sort_by_key(|k| pos(k));
    }
    let long = order.iter().any(|k| layout[k].sample);
    let mut constant = Columns::default();
    let mut sampled = Columns::default();
    for k in &order {
        let l = &layout[k];
        if l.sample {
            l.long.names.iter().for_each(|c| sampled.add(c.clone()));
        } else {
            l.wide.names.iter().for_each(|c| constant.add(c.clone()));
        }
    }
    let index_name = if constant.seen.contains("i") || sampled.seen.contains("i") {
        "sample_index"
    } else {
        "i"
    };
    let mut header = vec!["log_time_ns".to_string()];
    header.extend(constant.names.iter().map(|c| csv_cell(c)));
    if long {
        header.push(index_name.to_string());
        header.extend(sampled.names.iter().map(|c| csv_cell(c)));
    }
    let at: HashMap<&str, usize> = constant
        .names
        .iter()
        .enumerate()
        .map(|(i, c)| (c.as_str(), i))
        .collect();
    let at_sample: HashMap<&str, usize> = sampled
        .names
        .iter()
        .enumerate()
        .map(|(i, c)| (c.as_str(), i))
        .collect();

    // Pass 2: the rows.
    let mut w = std::io::BufWriter::new(out);
    writeln!(w, "{}", header.join(","))?;
    let mut rows = 0;
    let mut messages = 0;
    let mut cells = vec![String::new(); constant.names.len()];
    let mut sample_cells = vec![String::new(); sampled.names.len()];
    let mut line = String::new();
    for item in rec.iter(Some(topic)) {
        let (_, t, v) = item?;
        messages += 1;
        cells.iter_mut().for_each(String::clear);
        let fs = fields(topic, &v);
        let mut arrays: Vec<(&str, &Vec<Value>)> = Vec::new();
        for (k, x) in &fs {
            if layout.get(*k).is_some_and(|l| l.sample) {
                if let Some(a) = x.as_array() {
                    arrays.push((k, a));
                }
                continue;
            }
            for (c, cell) in flatten_field(k, x) {
                if let Some(&i) = at.get(c.as_str()) {
                    cells[i] = csv_cell(&cell);
                }
            }
        }
        line.clear();
        line.push_str(&t.to_string());
        for c in &cells {
            line.push(',');
            line.push_str(c);
        }
        if !long {
            writeln!(w, "{line}")?;
            rows += 1;
            continue;
        }
        let n = arrays.iter().map(|(_, a)| a.len()).max().unwrap_or(0);
        if n == 0 {
            // No samples: the message's fields still get their row.
            writeln!(w, "{line},{}", ",".repeat(sampled.names.len()))?;
            rows += 1;
            continue;
        }
        for i in 0..n {
            sample_cells.iter_mut().for_each(String::clear);
            for (k, a) in &arrays {
                if let Some(x) = a.get(i) {
                    for (c, cell) in flatten_element(k, x) {
                        if let Some(&j) = at_sample.get(c.as_str()) {
                            sample_cells[j] = csv_cell(&cell);
                        }
                    }
                }
            }
            write!(w, "{line},{i}")?;
            for c in &sample_cells {
                write!(w, ",{c}")?;
            }
            writeln!(w)?;
            rows += 1;
        }
    }
    w.flush()?;
    Ok(ExportReport {
        rows,
        columns: header.len(),
        messages,
        long,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn flattening_uses_dots_and_indices() {
        let v = json!({"b": [1.5, 2], "a": {"x": "p,q", "y": null}, "m": [{"n": "tau"}]});
        let f = flatten(&v);
        let keys: Vec<&str> = f.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["a.x", "a.y", "b.0", "b.1", "m.0.n"]);
        assert_eq!(f[2].1, "1.5");
        assert_eq!(f[1].1, "");
    }

    #[test]
    fn known_topics_keep_the_table_order() {
        let v = json!({"source": "tui", "line": "swing 1"});
        let f = fields("/command", &v);
        assert_eq!(f[0].0, "line");
        assert_eq!(f[1].0, "source");
    }

    #[test]
    fn sample_arrays_are_recognised_from_the_message() {
        let f = |v: &Value| {
            let fs = fields("/x", v);
            sample_fields(&fs)
                .into_iter()
                .map(str::to_string)
                .collect::<Vec<_>>()
        };
        // Two arrays of one length: samples; a short odd one stays wide.
        let v = json!({"swing": 1, "t_s": [0, 1, 2], "torque_nm": [3, 4, 5], "modes": [1, 2]});
        assert_eq!(f(&v), ["t_s", "torque_nm"]);
        // One short array (a fit's coefficients): wide.
        assert!(f(&json!({"coefficients": [1, 2, 3, 4], "x": 1})).is_empty());
        // A list of records.
        assert_eq!(
            f(&json!({"margins": [{"name": "tau"}, {"name": "qm"}]})),
            ["margins"]
        );
        // One long array.
        let long: Vec<u32> = (0..40).collect();
        assert_eq!(f(&json!({"samples": long, "n": 40})), ["samples"]);
        // The larger group wins over a longer pair.
        let v = json!({"a": [1, 2], "b": [1, 2], "c": [1, 2], "d": [1, 2, 3], "e": [1, 2, 3]});
        assert_eq!(f(&v), ["a", "b", "c"]);
    }

    #[test]
    fn cells_are_quoted_per_rfc4180() {
        assert_eq!(csv_cell("plain"), "plain");
        assert_eq!(csv_cell("a,b"), "\"a,b\"");
        assert_eq!(csv_cell("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_cell("two\nlines"), "\"two\nlines\"");
    }
}
