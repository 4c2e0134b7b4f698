//! Whose is an output directory? A plan is written only into a directory that is empty,
//! missing, or holds a previous plan of sortie's and nothing else; the previous plan's files
//! are removed once the new ones are in, so the directory always holds exactly one plan.
//!
//! A previous plan's files are the ones its `plan.json` names — `<sortie>.waypoints` and
//! `<sortie>.plan` for each of its sorties — plus `plan.json`, `report.md`, `map.svg` and
//! `plan.geojson`. Anything else in the directory (a `.waypoints` file of no sortie of that
//! plan, a note, a subdirectory) is someone else's: the directory is refused, untouched.

use super::flight_files::{FormatsError, file_stem, read_plan};
use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The files every plan directory holds besides its missions.
pub const PLAN_FILES: [&str; 4] = ["plan.json", "report.md", "map.svg", "plan.geojson"];

#[derive(Debug, Error)]
pub enum OutDirError {
    #[error("{}: exists and is not a directory", .0.display())]
    NotADirectory(PathBuf),
    #[error(
        "{}: holds {} that sortie did not write ({}): sortie writes a plan only into an empty directory or one holding a previous plan of its own; move {} or choose another --out",
        dir.display(),
        if strays.len() == 1 { "a file" } else { "files" },
        list(strays),
        if strays.len() == 1 { "it" } else { "them" }
    )]
    Strays { dir: PathBuf, strays: Vec<String> },
    #[error(
        "{}: its plan.json is not a plan sortie can read, so what else in it is a plan's is unknown: {source}",
        dir.display()
    )]
    Unreadable {
        dir: PathBuf,
        #[source]
        source: FormatsError,
    },
    #[error("{}: cannot be created: {source}", dir.display())]
    CannotCreate {
        dir: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

fn list(names: &[String]) -> String {
    const SHOWN: usize = 10;
    let mut s = names
        .iter()
        .take(SHOWN)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(" and {} more", names.len() - SHOWN));
    }
    s
}

/// A directory a plan may be written into, and the previous plan's files in it.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanDir {
    pub dir: PathBuf,
    /// File names of the previous plan present in `dir` (empty for a new or empty directory).
    pub previous: Vec<String>,
}

impl PlanDir {
    /// Remove the previous plan's files that the new plan (`written`, file names) did not
    /// replace. Nothing else is touched.
    pub fn remove_previous(&self, written: &[String]) -> Result<(), OutDirError> {
        for name in self.previous.iter().filter(|p| !written.contains(p)) {
            let path = self.dir.join(name);
            match fs::remove_file(&path) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(source) => return Err(OutDirError::Io { path, source }),
            }
        }
        Ok(())
    }
}

/// Whether a directory `dir` (missing) could be made, found before any planning time is
/// spent: a directory is made and removed where its nearest existing ancestor is, the place
/// the write will need.
fn can_create(dir: &Path) -> std::io::Result<()> {
    let absolute = std::path::absolute(dir)?;
    let mut base = absolute.as_path();
    while !base.exists() {
        base = base.parent().unwrap_or(Path::new("/"));
    }
    if !base.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::NotADirectory,
            format!("{} is a file", base.display()),
        ));
    }
    let probe = base.join(format!(".sortie-probe-{}", std::process::id()));
    fs::create_dir(&probe)?;
    fs::remove_dir(&probe)
}

/// Whether a plan may be written into `dir`; what of it is the previous plan's.
pub fn claim(dir: &Path) -> Result<PlanDir, OutDirError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| OutDirError::Io { path, source }
    };
    if !dir.exists() {
        can_create(dir).map_err(|source| OutDirError::CannotCreate {
            dir: dir.to_path_buf(),
            source,
        })?;
        return Ok(PlanDir {
            dir: dir.to_path_buf(),
            previous: Vec::new(),
        });
    }
    if !dir.is_dir() {
        return Err(OutDirError::NotADirectory(dir.to_path_buf()));
    }
    let mut present = BTreeSet::new();
    for entry in fs::read_dir(dir).map_err(io(dir))? {
        let entry = entry.map_err(io(dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let is_file = entry.file_type().map_err(io(&entry.path()))?.is_file();
        // A directory is never a plan's, whatever its name.
        present.insert((name, is_file));
    }
    let mut owned: BTreeSet<String> = BTreeSet::new();
    let plan_json = dir.join("plan.json");
    if present.contains(&("plan.json".to_owned(), true)) {
        let plan = read_plan(&plan_json).map_err(|source| OutDirError::Unreadable {
            dir: dir.to_path_buf(),
            source,
        })?;
        owned.extend(PLAN_FILES.iter().map(|f| f.to_string()));
        for s in &plan.sorties {
            let stem = file_stem(&s.id);
            owned.insert(format!("{stem}.waypoints"));
            owned.insert(format!("{stem}.plan"));
        }
    }
    let (previous, strays): (Vec<_>, Vec<_>) = present
        .into_iter()
        .partition(|(name, is_file)| *is_file && owned.contains(name));
    if !strays.is_empty() {
        return Err(OutDirError::Strays {
            dir: dir.to_path_buf(),
            strays: strays
                .into_iter()
                .map(|(n, is_file)| if is_file { n } else { format!("{n}/") })
                .collect(),
        });
    }
    Ok(PlanDir {
        dir: dir.to_path_buf(),
        previous: previous.into_iter().map(|(n, _)| n).collect(),
    })
}
