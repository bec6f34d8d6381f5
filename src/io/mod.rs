//! Input and output: one file per format or layout.
//!
//! Everything here sits at the edge of the system (DESIGN.md §2): readers turn files into an
//! [`Image`], [`sanitize`] makes it safe for the shaders, the layout conversions turn it into a
//! [`CubeLevel`](crate::CubeLevel), and the writers encode a [`Cubemap`](crate::Cubemap).
//! Every writer goes through [`write_atomically`], so a failed write never leaves a
//! half-written file where a good one is expected.

mod exr;
mod image;
mod ktx2;
mod layout;
mod sanitize;

pub use self::exr::{read_exr, read_exr_levels, write_exr, write_exr_levels};
pub use self::image::Image;
pub use self::ktx2::{encode_ktx2, write_ktx2, EncodeStats, OutputFormat};
pub use self::layout::{
    cross_to_cube, cube_to_cross, detect_layout, direction_to_latlong, latlong_direction,
    latlong_to_cube, Layout,
};
pub use self::sanitize::{sanitize, SanitizeOptions, SanitizeStats};

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::{Error, Result};

/// Writes `path` through a temporary file in the same directory that is renamed into place
/// only after `write` succeeded and the data reached the disk. On any failure (a panic in
/// `write` included) the temporary file is removed and an existing file at `path` is left
/// untouched.
///
/// The writer is seekable because the EXR encoder patches its offset tables. Plain I/O errors
/// (from `write` or from creating, syncing and renaming the file) become
/// [`Error::Output`] naming `path`; other errors from `write` pass through unchanged.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
) -> Result<()> {
    let output_error = |reason: String| Error::Output {
        path: path.to_owned(),
        reason,
    };
    let temp =
        temp_path(path).ok_or_else(|| output_error("the path does not name a file".into()))?;
    let result = (|| {
        // create_new: never clobber (or later delete) a file this call did not create.
        let file = File::options().write(true).create_new(true).open(&temp)?;
        let guard = RemoveOnDrop(&temp);
        let mut writer = BufWriter::new(file);
        write(&mut writer)?;
        let file = writer.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&temp, path)?;
        std::mem::forget(guard);
        Ok(())
    })();
    result.map_err(|e| match e {
        Error::Io(io) => output_error(io.to_string()),
        other => other,
    })
}

/// Deletes the temporary file unless disarmed with `mem::forget` after the rename.
struct RemoveOnDrop<'a>(&'a Path);

impl Drop for RemoveOnDrop<'_> {
    fn drop(&mut self) {
        // Best effort: the error that got us here is the one worth reporting.
        let _ = std::fs::remove_file(self.0);
    }
}

/// `<dir>/.<name>.<pid>-<n>.tmp`: same directory (so the rename is atomic, never a copy across
/// file systems), hidden, and unique per process and call.
fn temp_path(path: &Path) -> Option<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name()?.to_string_lossy();
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    Some(path.with_file_name(format!(".{name}.{}-{n}.tmp", std::process::id())))
}

#[cfg(test)]
pub(crate) mod test_support {
    use std::path::PathBuf;

    /// A fresh, empty scratch directory under `target/` for one test.
    pub fn scratch_dir(name: &str) -> PathBuf {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("target/test-io")
            .join(name);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// The shared HDRI folder, if this checkout can see it (`$CUBEFILTER_DATA`, then
    /// `shared/data` in or beside the crate). Tests that need it skip loudly without it.
    pub fn data_dir() -> Option<PathBuf> {
        let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let candidates = [
            std::env::var_os("CUBEFILTER_DATA").map(PathBuf::from),
            Some(manifest.join("shared/data")),
            Some(manifest.join("../shared/data")),
        ];
        let found = candidates
            .into_iter()
            .flatten()
            .find(|p| p.join("hdri").is_dir());
        if found.is_none() {
            eprintln!(
                "SKIP: shared/data not found (set CUBEFILTER_DATA to the folder holding hdri/)"
            );
        }
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn failed_write_leaves_old_file_and_no_temp() {
        let dir = test_support::scratch_dir("atomic");
        let path = dir.join("out.bin");
        std::fs::write(&path, b"old").unwrap();
        let err = write_atomically(&path, |w| {
            w.write_all(b"partial")?;
            Err(Error::Io(std::io::Error::other("disk on fire")))
        })
        .unwrap_err();
        match err {
            Error::Output { path: p, reason } => {
                assert_eq!(p, path);
                assert!(reason.contains("disk on fire"), "{reason}");
            }
            other => panic!("expected Error::Output, got {other:?}"),
        }
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            leftovers,
            vec![std::ffi::OsString::from("out.bin")],
            "temp file left behind"
        );

        write_atomically(&path, |w| Ok(w.write_all(b"new")?)).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
    }

    #[test]
    fn panicking_writer_leaves_no_temp_file() {
        let dir = test_support::scratch_dir("atomic-panic");
        let path = dir.join("out.bin");
        let caught = std::panic::catch_unwind(|| {
            let _ = write_atomically(&path, |w| {
                w.write_all(b"partial")?;
                panic!("encoder bug");
            });
        });
        assert!(caught.is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    }

    #[test]
    fn missing_directory_is_an_output_error() {
        let dir = test_support::scratch_dir("atomic-missing");
        let path = dir.join("no/such/dir/out.bin");
        let err = write_atomically(&path, |w| Ok(w.write_all(b"x")?)).unwrap_err();
        assert!(matches!(err, Error::Output { .. }), "{err:?}");
    }
}
