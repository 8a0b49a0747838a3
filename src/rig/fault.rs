//! Faults `swinglab rig serve --fault SPEC` injects, for tests of the console's (and a lab's
//! own client's) robustness. Each `--fault` adds one; motions are counted from 1 over the
//! server's life (reconnections included), and every numbered fault fires once.
//!
//! | SPEC | what the served rig does |
//! |---|---|
//! | `drop-after=N` | closes the connection right after the `result` of motion N |
//! | `drop-mid=N` | closes the connection halfway through motion N (the motion halts) |
//! | `kill-mid=N` | exits the whole process halfway through motion N (as a crash or `SIGKILL` would: no goodbye) |
//! | `delay=SECONDS` | waits that long before handling each request (hello, arm, motions, stop) |
//! | `nan-samples` | writes `NaN` (as Python's `json.dumps` does) into every streamed `samples` chunk |
//! | `nan-result=N` | writes `NaN` into the `result` of motion N |
//! | `garbage` | sends, at the start of every motion: a line that is not JSON, a JSON array, an unknown `type`, a line that is not UTF-8 |
//! | `oversized` | sends, at the start of every motion, one line one byte longer than [`MAX_LINE_BYTES`] |

use super::arrays::ArrayEncoding;
use super::protocol::{self, FromRig, MAX_LINE_BYTES};

/// One injected fault (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub enum Fault {
    DropAfter(u64),
    DropMid(u64),
    KillMid(u64),
    Delay(f64),
    NanSamples,
    NanResult(u64),
    Garbage,
    Oversized,
}

/// The accepted specs, for error messages and `--help`.
pub const SPECS: &str = "drop-after=N, drop-mid=N, kill-mid=N, delay=SECONDS, nan-samples, \
                         nan-result=N, garbage, oversized";

/// Longest accepted `delay`, s: longer than every timeout of the console (so each can be
/// provoked) while a typo cannot hang a test for hours.
pub const MAX_DELAY_S: f64 = 600.0;

impl std::str::FromStr for Fault {
    type Err = String;
    fn from_str(spec: &str) -> Result<Self, String> {
        let (name, value) = match spec.split_once('=') {
            Some((n, v)) => (n.trim(), Some(v.trim())),
            None => (spec.trim(), None),
        };
        let count = |v: Option<&str>| -> Result<u64, String> {
            match v.map(str::parse::<u64>) {
                Some(Ok(n)) if n >= 1 => Ok(n),
                _ => Err(format!(
                    "--fault {spec}: expected {name}=N with a motion number N >= 1"
                )),
            }
        };
        let none = |f: Fault| -> Result<Fault, String> {
            match value {
                None => Ok(f),
                Some(_) => Err(format!("--fault {spec}: `{name}` takes no value")),
            }
        };
        match name {
            "drop-after" => Ok(Fault::DropAfter(count(value)?)),
            "drop-mid" => Ok(Fault::DropMid(count(value)?)),
            "kill-mid" => Ok(Fault::KillMid(count(value)?)),
            "nan-result" => Ok(Fault::NanResult(count(value)?)),
            "delay" => match value.map(str::parse::<f64>) {
                Some(Ok(d)) if (0.0..=MAX_DELAY_S).contains(&d) => Ok(Fault::Delay(d)),
                _ => Err(format!(
                    "--fault {spec}: expected delay=SECONDS with 0 <= SECONDS <= {MAX_DELAY_S}"
                )),
            },
            "nan-samples" => none(Fault::NanSamples),
            "garbage" => none(Fault::Garbage),
            "oversized" => none(Fault::Oversized),
            _ => Err(format!(
                "--fault {spec}: unknown fault `{name}`: expected one of {SPECS}"
            )),
        }
    }
}

/// What to do to the connection (or the process) after a frame, or at mid-motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    Drop,
    Kill,
}

/// The faults of a server and their counters.
#[derive(Debug, Default)]
pub struct Faults {
    list: Vec<Fault>,
    /// Motions accepted so far (the running one's number while it runs).
    motions: u64,
    fired_mid: bool,
    fired_after: bool,
}

/// A finite stand-in for NaN while encoding: its text is then replaced by `NaN`.
const NAN_STANDIN: f64 = -1.234_567_890_123_456_7e300;

impl Faults {
    pub fn new(list: Vec<Fault>) -> Self {
        Self {
            list,
            ..Self::default()
        }
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// The delay before each request, s.
    pub fn delay_s(&self) -> Option<f64> {
        self.list.iter().find_map(|f| match f {
            Fault::Delay(d) => Some(*d),
            _ => None,
        })
    }

    /// The bytes to send for `frame` (normally its line, sample arrays as `arrays`; a NaN fault
    /// writes its frame with JSON numbers, where `NaN` is what a careless peer sends), and what
    /// to do after them.
    pub fn outgoing(
        &mut self,
        frame: &FromRig,
        arrays: ArrayEncoding,
    ) -> (Vec<Vec<u8>>, Option<Action>) {
        let mut lines = Vec::new();
        let mut then = None;
        match frame {
            FromRig::Accepted(_) => {
                self.motions += 1;
                self.fired_mid = false;
                lines.push(protocol::encode_line_as(frame, arrays).into_bytes());
                if self.list.contains(&Fault::Garbage) {
                    lines.push(b"this line is not JSON\n".to_vec());
                    lines.push(b"[1, 2, 3]\n".to_vec());
                    lines.push(b"{\"type\": \"dance\", \"tempo_bpm\": 120}\n".to_vec());
                    lines.push(b"\xff\xfe not UTF-8\n".to_vec());
                }
                if self.list.contains(&Fault::Oversized) {
                    let head = br#"{"type":"samples","padding":""#;
                    let tail = b"\"}\n";
                    let pad = MAX_LINE_BYTES + 1 - head.len() - (tail.len() - 1);
                    let mut l = Vec::with_capacity(MAX_LINE_BYTES + 2);
                    l.extend_from_slice(head);
                    l.resize(head.len() + pad, b'x');
                    l.extend_from_slice(tail);
                    lines.push(l);
                }
                return (lines, None);
            }
            FromRig::Samples(c) if self.list.contains(&Fault::NanSamples) => {
                let mut c = c.clone();
                if let Some(v) = c.channels.values_mut().next().and_then(|v| v.first_mut()) {
                    *v = NAN_STANDIN;
                }
                lines.push(with_nan(&FromRig::Samples(c)));
                return (lines, None);
            }
            FromRig::Result(r) => {
                let n = self.motions;
                if self.list.contains(&Fault::NanResult(n)) {
                    let mut r = r.clone();
                    if let Some(v) = r.swing.as_mut().and_then(|s| s.torque_nm.get_mut(1)) {
                        *v = NAN_STANDIN;
                    }
                    if let Some(v) = r
                        .throw
                        .as_mut()
                        .and_then(|t| t.motor_speed_rad_s.get_mut(1))
                    {
                        *v = NAN_STANDIN;
                    }
                    lines.push(with_nan(&FromRig::Result(r)));
                } else {
                    lines.push(protocol::encode_line_as(frame, arrays).into_bytes());
                }
                if !self.fired_after && self.list.contains(&Fault::DropAfter(n)) {
                    self.fired_after = true;
                    then = Some(Action::Drop);
                }
                return (lines, then);
            }
            _ => {}
        }
        lines.push(protocol::encode_line_as(frame, arrays).into_bytes());
        (lines, then)
    }

    /// Called as a running motion passes the half of its duration: drop or kill?
    pub fn mid_motion(&mut self) -> Option<Action> {
        if self.fired_mid {
            return None;
        }
        let n = self.motions;
        let action = if self.list.contains(&Fault::KillMid(n)) {
            Some(Action::Kill)
        } else if self.list.contains(&Fault::DropMid(n)) {
            Some(Action::Drop)
        } else {
            None
        };
        if action.is_some() {
            self.fired_mid = true;
        }
        action
    }

    /// Whether any fault acts mid-motion (the pacer then tracks the motion's progress).
    pub fn acts_mid_motion(&self) -> bool {
        self.list
            .iter()
            .any(|f| matches!(f, Fault::DropMid(_) | Fault::KillMid(_)))
    }
}

/// The frame's line with the stand-in written as Python's `json.dumps` writes a NaN.
fn with_nan(frame: &FromRig) -> Vec<u8> {
    let standin = serde_json::to_string(&NAN_STANDIN).unwrap_or_default();
    protocol::encode_line(frame)
        .replace(&standin, "NaN")
        .into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::protocol::{Accepted, ErrorCode, SamplesChunk};

    #[test]
    fn specs_parse_and_bad_ones_say_what_is_expected() {
        assert_eq!("drop-after=2".parse::<Fault>(), Ok(Fault::DropAfter(2)));
        assert_eq!("delay=0.5".parse::<Fault>(), Ok(Fault::Delay(0.5)));
        assert_eq!("garbage".parse::<Fault>(), Ok(Fault::Garbage));
        let e = "drop-after=0".parse::<Fault>().unwrap_err();
        assert!(e.contains("N >= 1"), "{e}");
        let e = "explode".parse::<Fault>().unwrap_err();
        assert!(
            e.contains("unknown fault `explode`") && e.contains("kill-mid=N"),
            "{e}"
        );
        assert!("garbage=3".parse::<Fault>().is_err());
        assert!("delay=-1".parse::<Fault>().is_err());
    }

    #[test]
    fn injected_frames_are_refused_by_the_protocol_as_intended() {
        let mut f = Faults::new(vec![Fault::Garbage, Fault::Oversized, Fault::NanSamples]);
        let (lines, then) = f.outgoing(
            &FromRig::Accepted(Accepted {
                id: 1,
                time_s: 0.0,
                duration_s: 3.0,
            }),
            ArrayEncoding::F64le,
        );
        assert_eq!(then, None);
        assert_eq!(lines.len(), 6);
        let codes: Vec<ErrorCode> = lines[1..5]
            .iter()
            .map(|l| {
                let mut r = protocol::LineReader::new(&l[..]);
                match r.next_line().unwrap().unwrap() {
                    protocol::Line::Text(t) => protocol::decode_line::<FromRig>(&t).unwrap_err(),
                    other => protocol::DecodeError::of_line(&other).unwrap(),
                }
                .code
            })
            .collect();
        assert_eq!(
            codes,
            [
                ErrorCode::BadJson,
                ErrorCode::BadJson,
                ErrorCode::UnknownType,
                ErrorCode::BadJson
            ]
        );
        assert_eq!(lines[5].len(), MAX_LINE_BYTES + 2); // one byte over, plus the newline
        let mut r = protocol::LineReader::new(&lines[5][..]);
        assert_eq!(
            r.next_line().unwrap(),
            Some(protocol::Line::TooLong(MAX_LINE_BYTES + 1))
        );
        let mut ch = std::collections::BTreeMap::new();
        ch.insert("torque_nm".to_string(), vec![1.0, 2.0]);
        let (lines, _) = f.outgoing(
            &FromRig::Samples(SamplesChunk {
                id: 1,
                t0_s: 0.0,
                rate_hz: 5000.0,
                channels: ch,
            }),
            ArrayEncoding::F64le,
        );
        let text = String::from_utf8(lines[0].clone()).unwrap();
        // the NaN fault writes numbers whatever the rig's encoding
        assert!(text.contains("[NaN,2.0]"), "{text}");
        let e = protocol::decode_line::<FromRig>(text.trim_end()).unwrap_err();
        assert_eq!((e.code, e.id), (ErrorCode::BadMessage, Some(1)));
    }
}
