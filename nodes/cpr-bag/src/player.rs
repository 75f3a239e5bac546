//! `cpr-bag play`: the bag player is its own program, `cpr-play` (crate `cpr-recorder`),
//! so that this offline tool links no DDS. `cpr-bag play ARGS...` runs `cpr-play ARGS...`
//! in its place (exec: the player's output, signals and exit code are the command's own).

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// The player program.
pub const PLAYER: &str = "cpr-play";

/// Where the executable `name` is: in `exe_dir` (the directory of this `cpr-bag`: a cargo
/// target dir or an install prefix, as `cpr-launch` finds its nodes), else in the first
/// directory of `path` (a `PATH` value; empty entries are skipped) that holds it.
pub fn locate(name: &str, exe_dir: Option<&Path>, path: Option<&OsStr>) -> Option<PathBuf> {
    let next_to = exe_dir.map(|d| d.join(name));
    let on_path = path
        .into_iter()
        .flat_map(std::env::split_paths)
        .filter(|d| !d.as_os_str().is_empty())
        .map(|d| d.join(name));
    next_to
        .into_iter()
        .chain(on_path)
        .find(|p| is_executable(p))
}

/// A regular file (or a link to one) that someone may execute.
fn is_executable(p: &Path) -> bool {
    let Ok(meta) = std::fs::metadata(p) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        meta.is_file() && meta.permissions().mode() & 0o111 != 0
    }
    #[cfg(not(unix))]
    {
        meta.is_file()
    }
}

/// The one line printed when the player cannot be found (exit 2).
pub fn not_found_line(exe_dir: Option<&Path>) -> String {
    let here = exe_dir
        .map(|d| d.display().to_string())
        .unwrap_or_else(|| "cpr-bag's directory".into());
    format!(
        "play needs {PLAYER}, the bag player, which is neither in {here} nor on PATH; build it \
with `cargo build --release -p cpr-recorder --bin {PLAYER}` (it lands next to cpr-bag in \
target/release)"
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::OsString;

    fn program(dir: &Path, name: &str, executable: bool) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, "#!/bin/sh\n").unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = if executable { 0o755 } else { 0o644 };
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
        }
        p
    }

    #[test]
    fn the_player_next_to_cpr_bag_comes_before_path() {
        let (here, on_path) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let mine = program(here.path(), PLAYER, true);
        let other = program(on_path.path(), PLAYER, true);
        let path = std::env::join_paths([on_path.path()]).unwrap();
        assert_eq!(
            locate(PLAYER, Some(here.path()), Some(&path)),
            Some(mine.clone())
        );
        std::fs::remove_file(&mine).unwrap();
        assert_eq!(locate(PLAYER, Some(here.path()), Some(&path)), Some(other));
    }

    #[test]
    fn path_is_searched_in_order_skipping_what_cannot_run() {
        let dirs: Vec<_> = (0..3).map(|_| tempfile::tempdir().unwrap()).collect();
        // Not executable, then a directory of that name, then the real one.
        program(dirs[0].path(), PLAYER, false);
        std::fs::create_dir(dirs[1].path().join(PLAYER)).unwrap();
        let real = program(dirs[2].path(), PLAYER, true);
        let mut entries: Vec<OsString> = vec![OsString::new()];
        entries.extend(dirs.iter().map(|d| d.path().as_os_str().to_owned()));
        let path = std::env::join_paths(entries).unwrap();
        assert_eq!(locate(PLAYER, None, Some(&path)), Some(real));
        assert_eq!(locate(PLAYER, None, None), None);
        let empty = tempfile::tempdir().unwrap();
        let path = std::env::join_paths([empty.path()]).unwrap();
        assert_eq!(locate(PLAYER, Some(empty.path()), Some(&path)), None);
    }

    #[test]
    fn the_not_found_line_names_the_player_and_how_to_build_it() {
        let line = not_found_line(Some(Path::new("/opt/cpr/bin")));
        assert_eq!(line.lines().count(), 1);
        for part in [
            PLAYER,
            "/opt/cpr/bin",
            "PATH",
            "cargo build",
            "-p cpr-recorder",
        ] {
            assert!(line.contains(part), "{part}: {line}");
        }
    }
}
