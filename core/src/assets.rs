//! Where the shipped assets (URDFs, task config, fault scenarios) live.

use std::path::PathBuf;

/// The `assets/` folder: `$FTC_ASSETS` if set; else, for an executable
/// installed by the ament package (`<prefix>/lib/ftc/NAME`, see
/// `ament/ftc/`), `<prefix>/share/ftc/assets`; else the repository's
/// `assets/` (this checkout's, where cargo built the binary).
pub fn assets_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("FTC_ASSETS") {
        return PathBuf::from(dir);
    }
    installed_assets()
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets"))
}

/// `<prefix>/share/ftc/assets` when this process's executable is
/// `<prefix>/lib/ftc/NAME` and that folder exists (the ament install
/// layout, where `ros2 run ftc NAME` finds it).
fn installed_assets() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let package_lib = exe.parent()?;
    let lib = package_lib.parent()?;
    if package_lib.file_name()? != "ftc" || lib.file_name()? != "lib" {
        return None;
    }
    let dir = lib.parent()?.join("share/ftc/assets");
    dir.is_dir().then_some(dir)
}

/// A file in [`assets_dir`].
pub fn asset(name: &str) -> PathBuf {
    assets_dir().join(name)
}
