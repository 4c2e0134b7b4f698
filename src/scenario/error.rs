//! What can be wrong with a scenario file, said so that a person can fix it.

use std::fmt;
use std::path::PathBuf;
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

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(line) = self.line {
            write!(f, "{line}:{}: ", self.column.unwrap_or(1))?;
        }
        write!(f, "{}", self.item)?;
        if let Some(field) = &self.field {
            write!(f, ": {field}")?;
        }
        write!(f, ": {}", self.message)
    }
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
        s.push_str(&format!("\n  {}:{p}", path.display()));
    }
    if n > SHOWN {
        s.push_str(&format!("\n  ... and {} more", n - SHOWN));
    }
    s
}
