//! Where the shipped assets (URDFs, task config, fault scenarios) live.

use std::path::PathBuf;

/// The `assets/` folder: `$FTC_ASSETS` if set, else the repository's `assets/`.
pub fn assets_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("FTC_ASSETS") {
        return PathBuf::from(dir);
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

/// A file in [`assets_dir`].
pub fn asset(name: &str) -> PathBuf {
    assets_dir().join(name)
}
