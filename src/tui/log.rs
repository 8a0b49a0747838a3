//! The message log: every notice, warning and error of the session, in full, in order. The
//! message line at the bottom shows the newest one (cut to the width, with a marker when there
//! is more: `L` opens the log, where each message is wrapped).

/// Severity of a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Warn,
    Error,
}

impl Level {
    pub fn name(self) -> &'static str {
        match self {
            Level::Info => "info",
            Level::Warn => "warning",
            Level::Error => "error",
        }
    }
}

/// One message.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    pub level: Level,
    pub text: String,
    /// Seconds since the console started (wall clock), when known.
    pub at_s: Option<f64>,
}

/// Most messages kept; older ones are dropped (and counted).
pub const CAPACITY: usize = 5000;

/// The log.
#[derive(Clone, Debug, Default)]
pub struct Log {
    pub entries: Vec<Entry>,
    /// Messages dropped from the front (past [`CAPACITY`]).
    pub dropped: usize,
    /// Number of entries when the operator last pressed a key: newer ones are "unseen".
    pub seen: usize,
    /// Errors and warnings among the unseen entries.
    pub unseen_errors: usize,
}

impl Log {
    pub fn push(&mut self, level: Level, text: String, at_s: Option<f64>) {
        if level != Level::Info {
            self.unseen_errors += 1;
        }
        self.entries.push(Entry { level, text, at_s });
        if self.entries.len() > CAPACITY {
            let n = self.entries.len() - CAPACITY;
            self.entries.drain(..n);
            self.dropped += n;
            self.seen = self.seen.saturating_sub(n);
        }
    }

    /// Entries that arrived since the last key.
    pub fn unseen(&self) -> usize {
        self.entries.len() - self.seen.min(self.entries.len())
    }

    /// The operator pressed a key: what is shown counts as seen.
    pub fn mark_seen(&mut self) {
        self.seen = self.entries.len();
        self.unseen_errors = 0;
    }

    pub fn last(&self) -> Option<&Entry> {
        self.entries.last()
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The longest message (layout tests show it in full).
    pub fn longest(&self) -> Option<&Entry> {
        self.entries.iter().max_by_key(|e| e.text.chars().count())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_capacity() {
        let mut l = Log::default();
        l.push(Level::Info, "a".into(), None);
        l.push(Level::Error, "bb".into(), Some(1.0));
        assert_eq!((l.unseen(), l.unseen_errors), (2, 1));
        l.mark_seen();
        assert_eq!((l.unseen(), l.unseen_errors), (0, 0));
        assert_eq!(l.longest().map(|e| e.text.as_str()), Some("bb"));
        for i in 0..CAPACITY + 3 {
            l.push(Level::Info, i.to_string(), None);
        }
        assert_eq!(l.len(), CAPACITY);
        assert_eq!(l.dropped, 5);
        assert_eq!(l.unseen(), CAPACITY);
    }
}
