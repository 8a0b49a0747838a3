//! Shell-side helpers that touch the file system (the engine itself never does): the usual
//! profile [`Loader`](super::Loader).

use super::{LoadedProfile, Loader};
use crate::bat::BatProfile;
use crate::pitch::PitcherProfile;
use crate::profile::resolve;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Which kind a profile argument names: a `pitchers` directory component means a pitcher,
/// anything else a bat.
fn is_pitcher_path(p: &Path) -> bool {
    p.components().any(|c| c.as_os_str() == "pitchers")
}

/// Resolve and load `arg` (`bats/wood-rod`, `pitchers/dlr-pitcher`, `wood-rod`, a path).
/// A bare name is looked up among the bats first, then the pitchers.
pub fn load_profile(arg: &str) -> Result<LoadedProfile, String> {
    let as_bat = resolve(arg, "bats");
    let as_pitcher = resolve(arg, "pitchers");
    let path: PathBuf = if as_bat.is_file() {
        as_bat
    } else if as_pitcher.is_file() {
        as_pitcher
    } else {
        return Err(format!(
            "profile `{arg}` not found: expected a file, or a name under {}/bats or {}/pitchers \
             (looked for {} and {})",
            crate::profile::profiles_dir().display(),
            crate::profile::profiles_dir().display(),
            as_bat.display(),
            as_pitcher.display()
        ));
    };
    if is_pitcher_path(&path) {
        PitcherProfile::load(&path)
            .map(|p| LoadedProfile::Pitcher(Arc::new(p)))
            .map_err(|e| e.to_string())
    } else {
        BatProfile::load(&path)
            .map(|p| LoadedProfile::Bat(Arc::new(p)))
            .map_err(|e| e.to_string())
    }
}

/// The loader the shells use.
pub fn fs_loader() -> Loader {
    Box::new(load_profile)
}
