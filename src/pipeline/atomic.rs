//! Atomic file writes: a temporary file in the target's folder, fsync, rename; what every
//! writer of the pipeline (the store, the hash memo, the figures) goes through, so that a crash
//! or kill leaves either the old file or the new one, never half of one.

use anyhow::{Context, Result};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Where a write to `path` lands: a symbolic link is followed to its final target (so the
/// link stays and its target is updated); anything there that is not a regular file (a
/// folder, a device, a socket) is refused.
pub fn write_target(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match fs::symlink_metadata(&p) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(p),
            Err(e) => return Err(anyhow::anyhow!("cannot inspect {}: {e}", p.display())),
            Ok(m) if m.file_type().is_symlink() => {
                let t = fs::read_link(&p).with_context(|| format!("reading the link {}", p.display()))?;
                p = if t.is_absolute() { t } else { p.parent().unwrap_or(Path::new(".")).join(t) };
            }
            Ok(m) if m.is_file() => return Ok(p),
            Ok(m) => {
                let what = if m.is_dir() { "a folder" } else { "a device, socket or pipe" };
                anyhow::bail!("expected a regular file or a new path at {}, found {what}", p.display());
            }
        }
    }
    anyhow::bail!("{}: more than 40 symbolic links in a chain", path.display())
}

/// Write bytes to `path` atomically: temp file in the same folder, fsync, rename. A link is
/// written through to its target; a folder or device at the path is refused; a failed write
/// leaves no temp file behind, and the error names the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let path = &write_target(path)?;
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let tmp =
        dir.join(format!(".{}.tmp{}", path.file_name().and_then(|s| s.to_str()).unwrap_or("file"), unique_suffix()));
    let done = (|| -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if let Err(e) = done {
        let _ = fs::remove_file(&tmp);
        return Err(anyhow::anyhow!("writing {}: {e}", path.display()));
    }
    Ok(())
}

/// A suffix no other temporary name of this process has (process id, counter).
pub fn unique_suffix() -> String {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    format!("{}-{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed))
}
