//! Shell-side helpers that touch the file system (the engine itself never does): the usual
//! profile [`Loader`](super::Loader).

use super::{LoadedProfile, Loader};
use crate::bat::BatProfile;
use crate::pitch::PitcherProfile;
use crate::profile::{find, read_text};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Which kind a profile is: by its tables (`[bat]` or `[arm]`) when the text parses as TOML,
/// else by a `pitchers` directory component of its path (the typed reader then reports the
/// syntax error with file, line and key).
fn is_pitcher(path: &Path, text: &str) -> bool {
    if let Ok(t) = text.parse::<toml::Table>() {
        if t.contains_key("bat") {
            return false;
        }
        if t.contains_key("arm") || t.contains_key("discretisation") {
            return true;
        }
    }
    path.components().any(|c| c.as_os_str() == "pitchers")
}

/// Resolve and load `arg` (`bats/wood-rod`, `pitchers/dlr-pitcher`, `wood-rod`, a path).
/// A bare name is looked up among the bats first, then the pitchers. The profile's `path` is
/// the file used (the session event shows it: a name may resolve to the build tree).
pub fn load_profile(arg: &str) -> Result<LoadedProfile, String> {
    let found = match find(arg, "bats").or_else(|_| find(arg, "pitchers")) {
        Ok(f) if f.path.is_file() || f.by_name.is_none() => f,
        _ => {
            let (dir, source) = crate::profile::profiles_dir_with_source();
            let tried: Vec<String> = crate::profile::tried(arg, &["bats", "pitchers"])
                .iter()
                .map(|p| p.display().to_string())
                .collect();
            return Err(format!(
                "profile `{}` not found: expected a file, or a name under {d}/bats or \
                 {d}/pitchers ({}); looked for {}",
                crate::profile::show(arg),
                source.describe(),
                tried.join(", "),
                d = dir.display(),
            ));
        }
    };
    let path: PathBuf = found.path;
    let text = read_text(&path).map_err(|e| e.to_string())?;
    if is_pitcher(&path, &text) {
        PitcherProfile::from_toml(&text, &path)
            .map(|p| LoadedProfile::Pitcher(Arc::new(p)))
            .map_err(|e| e.to_string())
    } else {
        BatProfile::from_toml(&text, &path)
            .map(|p| LoadedProfile::Bat(Arc::new(p)))
            .map_err(|e| e.to_string())
    }
}

/// The loader the shells use.
pub fn fs_loader() -> Loader {
    Box::new(load_profile)
}
