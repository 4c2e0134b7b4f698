//! What can be wrong with a scenario file, said so that a person can fix it.

use std::borrow::Cow;
use std::fmt;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// One thing wrong with a scenario: where (line/column when known), which item, which field.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// The item, e.g. `airframes[1] "FY-2"` or `groups[0] "A01" targets[3] "A0104"`.
    pub item: String,
    /// The key within the item, when the problem is one field's.
    pub field: Option<String>,
    pub message: String,
}

impl Problem {
    /// The problem as a diagnostic line of `path`: `FILE:LINE:COL: item: field: what`, or
    /// `FILE: what` when it has no place in the file (a table that is missing).
    pub fn in_file(&self, path: &Path) -> String {
        match self.line {
            Some(_) => format!("{}:{self}", path.display()),
            None => format!("{}: {self}", path.display()),
        }
    }
}

impl fmt::Display for Problem {
    // Names, keys and messages quote the file; escaped, they cannot start a line of their own
    // or restyle the terminal, so every diagnostic stays one line that says where it is from.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(line) = self.line {
            write!(f, "{line}:{}: ", self.column.unwrap_or(1))?;
        }
        let parts = [Some(self.item.as_str()), self.field.as_deref()];
        for p in parts.into_iter().flatten().filter(|p| !p.is_empty()) {
            write!(f, "{}: ", printable(p))?;
        }
        write!(f, "{}", printable(&self.message))
    }
}

/// Whether `c` may not appear in a name: a control character (ESC, CR, LF, TAB, DEL, C1
/// controls), a line or paragraph separator, or a bidirectional override, embedding, isolate
/// or mark (which reorder how the text around them is shown).
pub fn unprintable(c: char) -> bool {
    c.is_control()
        || matches!(
            c,
            '\u{061C}'
                | '\u{200E}'
                | '\u{200F}'
                | '\u{2028}'
                | '\u{2029}'
                | '\u{202A}'..='\u{202E}'
                | '\u{2066}'..='\u{2069}'
        )
}

/// `s` with every [`unprintable`] character written as an escape (`\n`, `\u{1b}`).
pub fn printable(s: &str) -> Cow<'_, str> {
    if !s.chars().any(unprintable) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if unprintable(c) => out.extend(c.escape_unicode()),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// What a warning is about, so that a command which reports the same thing its own way (`plan`
/// names the sorties whose turns need too much bank) can leave the scenario's version out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WarningKind {
    /// A target farther from its group's radar than the radar sees.
    OutsideRadar,
    /// No relay airframe to plan relays with.
    NoRelay,
    /// A turn radius tighter than the airframe turns at cruise speed within its bank limit.
    Bank,
    /// More targets, in one group or in all, than `plan` takes without `--force`.
    Size,
}

/// Something doubtful in a scenario that does not stop it being planned.
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    pub kind: WarningKind,
    pub at: Problem,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.at.fmt(f)
    }
}

#[derive(Debug, Error)]
pub enum ScenarioError {
    #[error("cannot read scenario {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{}: byte {offset}: invalid UTF-8 (line {line}); a scenario is UTF-8 text",
        path.display()
    )]
    NotUtf8 {
        path: PathBuf,
        /// Offset of the first byte that is not UTF-8, from 0.
        offset: usize,
        line: usize,
    },
    #[error(
        "{}: more than {limit} bytes: refused unread, as no scenario sortie can plan is that large (a target takes about 60 bytes)",
        path.display()
    )]
    TooLarge { path: PathBuf, limit: u64 },
    #[error("{}", render_invalid(path, problems))]
    Invalid {
        path: PathBuf,
        problems: Vec<Problem>,
    },
}

fn render_invalid(path: &std::path::Path, problems: &[Problem]) -> String {
    let n = problems.len();
    let mut s = format!(
        "scenario {} has {n} problem{}:",
        path.display(),
        if n == 1 { "" } else { "s" }
    );
    // A generated file can have thousands of the same problem; the first ones tell the story.
    const SHOWN: usize = 50;
    for p in problems.iter().take(SHOWN) {
        s.push_str(&format!("\n  {}", p.in_file(path)));
    }
    if n > SHOWN {
        s.push_str(&format!("\n  ... and {} more", n - SHOWN));
    }
    s
}
