//! Staged outputs and their commit: every file is written to a temporary beside its final
//! path, and a job's files are renamed into place together, or (on any failure) none of them,
//! the files they would have replaced restored. A symlinked output is written through: the
//! temporary goes beside the link's target and is renamed onto it, so the link stays. Stale
//! temporaries of ours (their process gone, a `kill -9` say) are swept on the next run into
//! their directory.

use std::collections::HashSet;
use std::fs::{self, File};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use crate::{Error, Result};

/// A file written completely to a temporary beside its final path, waiting for
/// [`commit`](Self::commit) (or [`commit_all`]) to rename it into place; dropped uncommitted,
/// it is deleted. Staging every output of a job first and committing them together means that
/// a failure in any of them (a full disk at the report, say) leaves none of them behind.
#[derive(Debug)]
#[must_use = "a staged file is deleted unless committed"]
pub struct StagedFile {
    temp: PathBuf,
    /// The path as named, for messages.
    path: PathBuf,
    /// Where the rename goes: `path`, or the file its symlink chain points to.
    target: PathBuf,
    committed: bool,
}

impl StagedFile {
    /// The final path, as named.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Renames the file into place, replacing any file there (through a symlink, onto its
    /// target).
    pub fn commit(mut self) -> Result<()> {
        fs::rename(&self.temp, &self.target).map_err(|e| self.error(e.to_string()))?;
        self.committed = true;
        Ok(())
    }

    fn error(&self, reason: String) -> Error {
        Error::Output {
            path: self.path.clone(),
            reason,
        }
    }
}

impl Drop for StagedFile {
    fn drop(&mut self) {
        if !self.committed {
            // Best effort: the error that got us here is the one worth reporting.
            let _ = fs::remove_file(&self.temp);
        }
    }
}

/// Commits a job's staged files together. First every destination is checked (none may be a
/// directory, device or other non-regular file); then each is renamed into place, any file it
/// replaces kept under a backup name until all renames succeeded. If one fails, the files
/// already renamed are put back as they were (the replaced ones restored, the new ones
/// removed), the rest deleted, and the error returned.
pub fn commit_all(files: Vec<StagedFile>) -> Result<()> {
    for file in &files {
        if let Some(problem) = output_kind_problem(&file.target) {
            return Err(file.error(problem));
        }
    }
    rename_all(files)
}

/// One rename done by [`rename_all`]: its target, and the backup of the file it replaced.
struct Replaced {
    target: PathBuf,
    backup: Option<PathBuf>,
}

fn rename_all(files: Vec<StagedFile>) -> Result<()> {
    let mut done: Vec<Replaced> = Vec::with_capacity(files.len());
    for mut file in files {
        match replace(&file) {
            Ok(backup) => {
                file.committed = true;
                done.push(Replaced {
                    target: file.target.clone(),
                    backup,
                });
            }
            Err(e) => {
                // `file` and the ones after it are dropped here: their temporaries go.
                roll_back(done);
                return Err(e);
            }
        }
    }
    for replaced in done {
        if let Some(backup) = replaced.backup {
            let _ = fs::remove_file(backup);
        }
    }
    Ok(())
}

/// Renames `file` onto its target, first keeping a regular file there as a backup (a hard
/// link, so the target is never missing; a copy where links are not supported).
fn replace(file: &StagedFile) -> Result<Option<PathBuf>> {
    let backup = match fs::symlink_metadata(&file.target) {
        Ok(m) if m.is_file() => {
            let backup = temp_path(&file.target)
                .ok_or_else(|| file.error("the path does not name a file".into()))?;
            fs::hard_link(&file.target, &backup)
                .or_else(|_| fs::copy(&file.target, &backup).map(|_| ()))
                .map_err(|e| file.error(format!("cannot keep the old file: {e}")))?;
            Some(backup)
        }
        _ => None,
    };
    if let Err(e) = fs::rename(&file.temp, &file.target) {
        if let Some(backup) = &backup {
            let _ = fs::remove_file(backup);
        }
        return Err(file.error(e.to_string()));
    }
    Ok(backup)
}

/// Undoes `done`, last first: each replaced file restored from its backup, each new one
/// removed.
fn roll_back(done: Vec<Replaced>) {
    for replaced in done.into_iter().rev() {
        let _ = match replaced.backup {
            Some(backup) => fs::rename(&backup, &replaced.target),
            None => fs::remove_file(&replaced.target),
        };
    }
}

/// Writes `path`'s content to a temporary file beside it (beside its target, where `path` is a
/// symlink) and syncs it, without renaming it into place yet (see [`StagedFile`]). Refuses a
/// `path` that is a directory, device or other non-regular file. Errors as for
/// [`write_atomically`](super::write_atomically).
pub fn stage_file(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
) -> Result<StagedFile> {
    let output_error = |reason: String| Error::Output {
        path: path.to_owned(),
        reason,
    };
    let target = link_target(path);
    if let Some(problem) = output_kind_problem(&target) {
        return Err(output_error(problem));
    }
    sweep_once(&target);
    let temp =
        temp_path(&target).ok_or_else(|| output_error("the path does not name a file".into()))?;
    let result = (|| {
        // create_new: never clobber (or later delete) a file this call did not create.
        let file = File::options().write(true).create_new(true).open(&temp)?;
        // From here on the staged file's drop removes the temporary, on an error or a panic.
        let staged = StagedFile {
            temp: temp.clone(),
            path: path.to_owned(),
            target: target.clone(),
            committed: false,
        };
        let mut writer = BufWriter::new(file);
        write(&mut writer)?;
        let file = writer.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        Ok(staged)
    })();
    result.map_err(|e| match e {
        Error::Io(io) => output_error(io.to_string()),
        other => other,
    })
}

/// Why an output may not be written at `path`: it exists (through symlinks) and is a
/// directory, or not a regular file (a device, FIFO or socket). `None` where it is a regular
/// file or does not exist.
pub fn output_kind_problem(path: &Path) -> Option<String> {
    let meta = fs::metadata(path).ok()?;
    if meta.is_dir() {
        Some("is a directory; name a file".into())
    } else if !meta.is_file() {
        Some(
            "exists and is not a regular file (a device, FIFO or socket); cubefilter replaces \
             only regular files"
                .into(),
        )
    } else {
        None
    }
}

/// The end of `path`'s symlink chain (relative links resolved against their directory);
/// `path` itself where it is no symlink.
fn link_target(path: &Path) -> PathBuf {
    let mut p = path.to_owned();
    // A loop of links ends here too; the write then fails naming the path.
    for _ in 0..40 {
        match fs::read_link(&p) {
            Ok(target) => p = p.parent().unwrap_or(Path::new("")).join(target),
            Err(_) => break,
        }
    }
    p
}

/// `path` as the file system will see it, for telling whether two paths name one file: its
/// symlinks followed, and the nearest existing directory above it made canonical (the rest of
/// the path appended as written).
pub fn resolve_path(path: &Path) -> PathBuf {
    let target = link_target(path);
    if let Ok(canonical) = fs::canonicalize(&target) {
        return canonical;
    }
    let Some(name) = target.file_name() else {
        return target;
    };
    let parent = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    resolve_path(parent).join(name)
}

/// `<dir>/.<name>.<pid>-<n>.tmp`: same directory (so the rename is atomic, never a copy across
/// file systems), hidden, and unique per process and call. Backups of replaced files during
/// [`commit_all`] are named the same way.
fn temp_path(path: &Path) -> Option<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name()?.to_string_lossy();
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    Some(path.with_file_name(format!(".{name}.{}-{n}.tmp", std::process::id())))
}

/// The process id in a name [`temp_path`] makes, `.<name>.<pid>-<n>.tmp`; `None` for any other
/// name.
fn temp_pid(file_name: &str) -> Option<u32> {
    let rest = file_name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (stem, id) = rest.rsplit_once('.')?;
    let (pid, n) = id.split_once('-')?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if stem.is_empty() || !digits(pid) || !digits(n) {
        return None;
    }
    pid.parse().ok()
}

/// Sweeps `path`'s directory (see [`sweep_stale_temp_files`]) once per process.
fn sweep_once(path: &Path) {
    static SWEPT: Mutex<Option<HashSet<PathBuf>>> = Mutex::new(None);
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut swept = SWEPT.lock().unwrap_or_else(|e| e.into_inner());
    if swept
        .get_or_insert_with(HashSet::new)
        .insert(dir.to_owned())
    {
        sweep_stale_temp_files(dir);
    }
}

/// Removes the temporaries of ours in `dir` (named `.<name>.<pid>-<n>.tmp`, regular files)
/// whose process is no longer running, as a `kill -9` during a write leaves them; returns how
/// many. Only where running processes can be told (`/proc` on Linux); elsewhere nothing is
/// removed.
pub fn sweep_stale_temp_files(dir: &Path) -> usize {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return 0;
    }
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    let me = std::process::id();
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temp_pid) else {
            continue;
        };
        if pid == me || proc.join(pid.to_string()).exists() {
            continue;
        }
        if entry.file_type().is_ok_and(|t| t.is_file()) && fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::super::test_support::scratch_dir;
    use super::*;
    use std::io::Write;

    fn staged(path: &Path, bytes: &[u8]) -> StagedFile {
        stage_file(path, |w| Ok(w.write_all(bytes)?)).unwrap()
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_failed_last_rename_restores_the_earlier_ones() {
        let dir = scratch_dir("staging-rollback");
        let (a, b, c) = (dir.join("a.bin"), dir.join("b.bin"), dir.join("c"));
        fs::write(&a, b"old a").unwrap();
        let files = vec![
            staged(&a, b"new a"),
            staged(&b, b"new b"),
            staged(&c, b"new c"),
        ];
        // `b` is new; `c` is by now a non-empty directory, which no file can be renamed onto.
        fs::create_dir(&c).unwrap();
        fs::write(c.join("inside"), b"x").unwrap();
        // The rename loop itself, past commit_all's up-front check.
        let err = rename_all(files).unwrap_err();
        assert!(
            matches!(&err, Error::Output { path, .. } if path == &c),
            "{err:?}"
        );
        assert_eq!(fs::read(&a).unwrap(), b"old a");
        assert!(!b.exists(), "the new file is removed again");
        assert_eq!(names(&dir), ["a.bin", "c"], "no temporary or backup left");
        assert_eq!(names(&c), ["inside"]);
    }

    #[test]
    fn commit_all_checks_every_destination_before_renaming() {
        let dir = scratch_dir("staging-check");
        let (a, c) = (dir.join("a.bin"), dir.join("c"));
        fs::write(&a, b"old a").unwrap();
        let files = vec![staged(&a, b"new a"), staged(&c, b"new c")];
        fs::create_dir(&c).unwrap();
        let err = commit_all(files).unwrap_err();
        assert!(err.to_string().contains("is a directory"), "{err}");
        assert_eq!(fs::read(&a).unwrap(), b"old a");
        assert_eq!(names(&dir), ["a.bin", "c"]);
    }

    #[test]
    fn commit_all_replaces_and_leaves_no_backup() {
        let dir = scratch_dir("staging-ok");
        let (a, b) = (dir.join("a.bin"), dir.join("b.bin"));
        fs::write(&a, b"old a").unwrap();
        commit_all(vec![staged(&a, b"new a"), staged(&b, b"new b")]).unwrap();
        assert_eq!(fs::read(&a).unwrap(), b"new a");
        assert_eq!(fs::read(&b).unwrap(), b"new b");
        assert_eq!(names(&dir), ["a.bin", "b.bin"]);
    }

    #[test]
    fn stage_file_refuses_a_directory() {
        let dir = scratch_dir("staging-dir");
        let err = stage_file(&dir, |w| Ok(w.write_all(b"x")?)).unwrap_err();
        assert!(err.to_string().contains("is a directory"), "{err}");
    }

    #[test]
    fn temp_names_are_recognised_exactly() {
        assert_eq!(temp_pid(".o.ktx2.123-4.tmp"), Some(123));
        assert_eq!(temp_pid(".o.ktx2.report.json.77-0.tmp"), Some(77));
        for other in [
            "o.ktx2.123-4.tmp",
            ".o.ktx2.123-4.tmpx",
            "..123-4.tmp",
            ".o.ktx2.12a-4.tmp",
            ".o.ktx2.123-.tmp",
            ".o.ktx2.123.tmp",
        ] {
            assert_eq!(temp_pid(other), None, "{other}");
        }
        let made = temp_path(Path::new("x/o.ktx2")).unwrap();
        let name = made.file_name().unwrap().to_str().unwrap();
        assert_eq!(temp_pid(name), Some(std::process::id()));
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn sweep_removes_only_dead_processes_temporaries() {
        let dir = scratch_dir("staging-sweep");
        let dead = dir.join(".o.ktx2.999999999-3.tmp");
        let mine = dir.join(format!(".o.ktx2.{}-3.tmp", std::process::id()));
        let other = dir.join("o.ktx2.999999999-3.tmp");
        for p in [&dead, &mine, &other] {
            fs::write(p, b"x").unwrap();
        }
        assert_eq!(sweep_stale_temp_files(&dir), 1);
        assert!(!dead.exists() && mine.exists() && other.exists());
    }
}
