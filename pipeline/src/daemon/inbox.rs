//! The inbox: what counts as a shot, when it is ready, what it is called, and where a shot
//! leaves to.
//!
//! A shot is a `.usd`/`.usda`/`.usdc`/`.usdz` file at the top of the inbox, or a folder there
//! holding a `shot.json`. Hidden names (`.x`), `*.tmp`, `*.part`, `*~`, `*.ready` sentinels and
//! the `failed/` and `done/` folders are never shots. A shot is **ready** when any of:
//! - a sentinel `<entry>.ready` sits beside it;
//! - it was renamed into the inbox (an atomic `mv`/`rename` from a temporary name: the event
//!   says so, and nothing wrote to it since);
//! - its size and modification time (for a folder: of every file in it) have not changed for
//!   the settle time (`--settle`, default 3 s) — for copies with no sentinel.
//!
//! Names are sanitised ([`sanitise`]): an output folder name keeps ASCII letters, digits, `-`,
//! `_` and `.` (no leading dot), so no name can reach outside the output root. Symlinks in the
//! inbox are refused: a link could point the daemon at files it should not move or read.

use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

/// Folders of the inbox the daemon manages.
pub const FAILED: &str = "failed";
pub const DONE: &str = "done";

/// What an inbox entry is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EntryKind {
    /// A USD file.
    File,
    /// A folder with a `shot.json`.
    Folder,
    /// A symbolic link (refused).
    Symlink,
}

/// An inbox entry that may be a shot.
#[derive(Clone, Debug)]
pub struct Entry {
    pub path: PathBuf,
    pub file_name: String,
    pub kind: EntryKind,
    /// Total size and latest modification time (of every file, for a folder).
    pub size: u64,
    pub mtime: SystemTime,
}

impl Entry {
    /// What identifies this version of the shot.
    pub fn fingerprint(&self) -> String {
        let ns = self
            .mtime
            .duration_since(SystemTime::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        format!("{}:{}:{ns}", self.file_name, self.size)
    }
}

fn is_usd(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    [".usd", ".usda", ".usdc", ".usdz"]
        .iter()
        .any(|e| lower.ends_with(e))
}

fn ignored(name: &str) -> bool {
    name.starts_with('.')
        || name.ends_with(".tmp")
        || name.ends_with(".part")
        || name.ends_with('~')
        || name.ends_with(".ready")
        || name.ends_with(".report.txt")
        || name == FAILED
        || name == DONE
}

/// Size and latest mtime of every file under `dir` (symlinks not followed).
fn tree_stats(dir: &Path) -> (u64, SystemTime) {
    let mut size = 0;
    let mut latest = SystemTime::UNIX_EPOCH;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        if let Ok(m) = std::fs::symlink_metadata(&d)
            && let Ok(t) = m.modified()
        {
            latest = latest.max(t);
        }
        for e in entries.flatten() {
            let Ok(m) = e.metadata() else { continue };
            if m.is_dir() {
                stack.push(e.path());
            } else {
                size += m.len();
                if let Ok(t) = m.modified() {
                    latest = latest.max(t);
                }
            }
        }
    }
    (size, latest)
}

/// The entries of `inbox` that may be shots.
pub fn scan(inbox: &Path) -> std::io::Result<Vec<Entry>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(inbox)? {
        let e = e?;
        let file_name = e.file_name().to_string_lossy().into_owned();
        if ignored(&file_name) {
            continue;
        }
        let Ok(meta) = std::fs::symlink_metadata(e.path()) else {
            continue;
        };
        let (kind, size, mtime) = if meta.file_type().is_symlink() {
            (
                EntryKind::Symlink,
                0,
                meta.modified().unwrap_or(SystemTime::UNIX_EPOCH),
            )
        } else if meta.is_dir() {
            if !e.path().join("shot.json").is_file() {
                continue;
            }
            let (size, mtime) = tree_stats(&e.path());
            (EntryKind::Folder, size, mtime)
        } else if meta.is_file() && is_usd(&file_name) {
            (
                EntryKind::File,
                meta.len(),
                meta.modified().unwrap_or(SystemTime::UNIX_EPOCH),
            )
        } else {
            continue;
        };
        out.push(Entry {
            path: e.path(),
            file_name,
            kind,
            size,
            mtime,
        });
    }
    out.sort_by(|a, b| a.file_name.cmp(&b.file_name));
    Ok(out)
}

/// Decides when an entry is ready (see the module docs).
pub struct Readiness {
    settle: Duration,
    /// Per entry name: its last (size, mtime) and since when it has been unchanged.
    seen: HashMap<String, ((u64, SystemTime), Instant)>,
    /// Entries renamed into the inbox, with their (size, mtime) at that moment.
    renamed: HashMap<String, Option<(u64, SystemTime)>>,
}

impl Readiness {
    pub fn new(settle: Duration) -> Self {
        Self {
            settle,
            seen: HashMap::new(),
            renamed: HashMap::new(),
        }
    }

    /// A rename into the inbox named `file_name`.
    pub fn renamed_in(&mut self, file_name: &str) {
        self.renamed.insert(file_name.to_string(), None);
    }

    /// Anything was written to `file_name` (a rename no longer vouches for it).
    pub fn written(&mut self, file_name: &str) {
        self.renamed.remove(file_name);
    }

    /// Whether `entry` is ready now.
    pub fn ready(&mut self, entry: &Entry, inbox: &Path) -> bool {
        let stats = (entry.size, entry.mtime);
        if inbox.join(format!("{}.ready", entry.file_name)).exists() {
            return true;
        }
        if let Some(at) = self.renamed.get_mut(&entry.file_name) {
            match at {
                None => {
                    *at = Some(stats);
                    return true;
                }
                Some(s) if *s == stats => return true,
                Some(_) => {
                    self.renamed.remove(&entry.file_name);
                }
            }
        }
        let now = Instant::now();
        let slot = self
            .seen
            .entry(entry.file_name.clone())
            .or_insert((stats, now));
        if slot.0 != stats {
            *slot = (stats, now);
        }
        now.duration_since(slot.1) >= self.settle
    }

    /// Forgets an entry that has been taken or left.
    pub fn forget(&mut self, file_name: &str) {
        self.seen.remove(file_name);
        self.renamed.remove(file_name);
    }
}

/// A name safe as one path component under the output root: ASCII letters, digits, `-`, `_`
/// and `.`, everything else (separators, `..`, control characters, any non-ASCII) `_`, no
/// leading dot, at most 100 bytes; never empty.
pub fn sanitise(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    while s.contains("..") {
        s = s.replace("..", "_");
    }
    let s = s.trim_start_matches(['.', '_']).to_string();
    let s: String = s.chars().take(100).collect();
    if s.is_empty() || s == "." {
        "shot".into()
    } else {
        s
    }
}

/// The shot name of an inbox entry: a file's (or link's) name without its USD extension, a
/// folder's name.
pub fn shot_name(entry: &Entry) -> String {
    let stem = match entry.kind {
        EntryKind::File | EntryKind::Symlink if is_usd(&entry.file_name) => {
            Path::new(&entry.file_name)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        }
        _ => entry.file_name.clone(),
    };
    sanitise(&stem)
}

/// A relative path that stays inside the folder it is joined to: only plain components (no
/// `..`, no root, no drive), and no empty one. `what` names it in the error.
pub fn contained(rel: &str, what: &str) -> Result<PathBuf, String> {
    let p = Path::new(rel);
    if rel.is_empty() {
        return Err(format!("{what} is empty"));
    }
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::Normal(n) => out.push(n),
            Component::CurDir => {}
            Component::ParentDir => {
                return Err(format!(
                    "{what} `{rel}` leaves its folder (`..`); give a path inside it"
                ));
            }
            Component::RootDir | Component::Prefix(_) => {
                return Err(format!(
                    "{what} `{rel}` is absolute; give a path relative to the shot's output folder"
                ));
            }
        }
    }
    Ok(out)
}

/// Creates `root/name` as a real folder inside `root` (never through a symlink planted
/// there) and returns it.
pub fn output_folder(root: &Path, name: &str) -> std::io::Result<PathBuf> {
    let dir = root.join(name);
    match std::fs::symlink_metadata(&dir) {
        Ok(m) if m.file_type().is_symlink() || !m.is_dir() => {
            return Err(std::io::Error::other(format!(
                "{} exists and is not a folder (a symlink?); refusing to write through it",
                dir.display()
            )));
        }
        Ok(_) => {}
        Err(_) => std::fs::create_dir_all(&dir)?,
    }
    let (real_root, real_dir) = (root.canonicalize()?, dir.canonicalize()?);
    if !real_dir.starts_with(&real_root) || real_dir == real_root {
        return Err(std::io::Error::other(format!(
            "{} resolves outside {}",
            dir.display(),
            root.display()
        )));
    }
    Ok(dir)
}

/// Moves `path` into `inbox/<folder>/` (a free name there) and returns where it went.
pub fn move_into(inbox: &Path, folder: &str, path: &Path) -> std::io::Result<PathBuf> {
    let dir = inbox.join(folder);
    std::fs::create_dir_all(&dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "shot".into());
    let mut target = dir.join(&name);
    let mut k = 1;
    while std::fs::symlink_metadata(&target).is_ok() {
        target = dir.join(format!("{name}.{k}"));
        k += 1;
    }
    std::fs::rename(path, &target)?;
    // A sentinel goes along.
    let sentinel = inbox.join(format!("{name}.ready"));
    if sentinel.exists() {
        let _ = std::fs::remove_file(sentinel);
    }
    Ok(target)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_cannot_leave_the_output_root() {
        assert_eq!(sanitise("../../etc/x"), "etc_x");
        assert_eq!(sanitise("/abs/path"), "abs_path");
        assert_eq!(sanitise(".hidden"), "hidden");
        assert_eq!(sanitise("шот\u{202e}gnp"), "gnp");
        assert_eq!(sanitise("sh\u{0}ot 01"), "sh_ot_01");
        assert_eq!(sanitise(".."), "shot");
        assert_eq!(sanitise(""), "shot");
        assert!(contained("../x.exr", "output").is_err());
        assert!(contained("/etc/x.exr", "output").is_err());
        assert!(contained("a/../../x", "output").is_err());
        assert_eq!(
            contained("./sub/a.####.exr", "output").unwrap(),
            PathBuf::from("sub/a.####.exr")
        );
    }

    #[test]
    fn output_folders_refuse_planted_symlinks() {
        let root = tempfile::tempdir().unwrap();
        let elsewhere = tempfile::tempdir().unwrap();
        std::os::unix::fs::symlink(elsewhere.path(), root.path().join("shot")).unwrap();
        assert!(output_folder(root.path(), "shot").is_err());
        assert!(output_folder(root.path(), "fine").unwrap().is_dir());
    }

    #[test]
    fn an_entry_is_ready_once_it_settles_or_is_renamed_in() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.usda"), "#usda 1.0\n").unwrap();
        let mut r = Readiness::new(Duration::from_millis(200));
        let e = scan(dir.path()).unwrap().remove(0);
        assert!(!r.ready(&e, dir.path()));
        std::thread::sleep(Duration::from_millis(250));
        assert!(r.ready(&e, dir.path()));
        let mut r = Readiness::new(Duration::from_secs(100));
        r.renamed_in("a.usda");
        assert!(r.ready(&e, dir.path()));
        let mut r = Readiness::new(Duration::from_secs(100));
        std::fs::write(dir.path().join("a.usda.ready"), "").unwrap();
        assert!(r.ready(&e, dir.path()));
    }
}
