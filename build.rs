//! Tells the tests what this machine has, so a test that cannot run is
//! listed by `cargo test` as ignored, with its reason, instead of passing
//! silently:
//!
//! - `cfg(h36m)`: the Human3.6M folder is there (`$SAFEHRI_DATA`, else
//!   `../shared/data/h36m` beside the repository); its path goes to the
//!   tests as `SAFEHRI_H36M_DIR`;
//! - `cfg(plot_font)`: a TrueType font for the report plots is there
//!   (`$SAFEHRI_FONT` or one of the system places that
//!   `src/experiment/plots.rs` searches).
//!
//! Changing `SAFEHRI_DATA` or `SAFEHRI_FONT` reruns this script (and so
//! rebuilds the tests); adding the data set at its default place later
//! needs `touch build.rs` (cargo cannot watch a folder that is not there).

use std::path::{Path, PathBuf};

/// The places `src/experiment/plots.rs` (`FONT_CANDIDATES`) reads a font
/// from, after `$SAFEHRI_FONT`; keep the two lists in step.
const FONT_CANDIDATES: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo::rustc-check-cfg=cfg(h36m)");
    println!("cargo::rustc-check-cfg=cfg(plot_font)");
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());

    println!("cargo:rerun-if-env-changed=SAFEHRI_DATA");
    let data = std::env::var_os("SAFEHRI_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest.join("../shared/data/h36m"));
    if data.is_dir() {
        // Watching a missing path would rerun this script, and rebuild the
        // crate, on every build; so only an existing folder is watched.
        watch(&data);
        println!("cargo:rustc-cfg=h36m");
        println!("cargo:rustc-env=SAFEHRI_H36M_DIR={}", data.display());
    }

    println!("cargo:rerun-if-env-changed=SAFEHRI_FONT");
    let font = std::env::var_os("SAFEHRI_FONT")
        .map(PathBuf::from)
        .into_iter()
        .chain(FONT_CANDIDATES.iter().map(PathBuf::from))
        .find(|p| p.is_file());
    if let Some(font) = font {
        watch(&font);
        println!("cargo:rustc-cfg=plot_font");
    }
}

/// Reruns this script when `path` (a file, or a folder and everything in it) changes.
fn watch(path: &Path) {
    println!("cargo:rerun-if-changed={}", path.display());
}
