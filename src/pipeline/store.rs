//! The content-addressed store under `data/cache/`.
//!
//! Layout:
//! - `entries/<key>/out/...`   the stage's output files
//! - `entries/<key>/preimage.json`  what the key was computed over (for `explain`)
//! - `entries/<key>/spec.json`      how to run it again (`exec-stage <key>`)
//! - `entries/<key>/manifest.json`  sizes and sha256 of every output; written last
//! - `tmp/`     work folders of running stages; renamed into `entries/` when complete
//! - `locks/<key>.lock`  one advisory lock per key
//! - `nodes/<hash of node name>.json`  the last key built for each node name (for `explain`)
//! - `specs/<key>.json`  planned-but-not-built stages, so `exec-stage <key>` can run them
//!
//! An entry is valid only when its folder was renamed into place (atomic) with its manifest
//! inside, and (when checked in full) every file matches the manifest's sha256. A killed stage
//! leaves only a folder under `tmp/`, which `gc` removes.

use super::atomic::unique_suffix;
pub use super::atomic::{write_atomic, write_target};
use super::hash::{canonical_json, sha256_file, sha256_hex};
use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::{Path, PathBuf};

/// A cache key: sha256 of a preimage, as hex.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct CacheKey(pub String);

impl CacheKey {
    pub fn short(&self) -> &str {
        &self.0[..12.min(self.0.len())]
    }
}

impl std::fmt::Display for CacheKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FileRecord {
    pub name: String,
    pub size: u64,
    pub sha256: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub key: CacheKey,
    pub node: String,
    pub stage: String,
    /// Hash over the (name, size, sha256) of every output file: what downstream keys use.
    pub output_hash: String,
    pub files: Vec<FileRecord>,
    /// Wall seconds the stage took (informative; not part of any hash).
    pub seconds: f64,
    /// CPU seconds of the process while the stage ran (user + system, from /proc/self/stat),
    /// at most the wall seconds times the threads of the pool it ran on (stages side by side
    /// share the process's count); informative, not hashed; absent where /proc is unavailable.
    #[serde(default)]
    pub cpu_seconds: Option<f64>,
}

/// User + system CPU seconds of this process so far (Linux /proc; None elsewhere).
pub fn process_cpu_seconds() -> Option<f64> {
    let s = fs::read_to_string("/proc/self/stat").ok()?;
    // fields after the parenthesised command name; utime and stime are fields 14 and 15
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let (u, st): (f64, f64) = (f.get(11)?.parse().ok()?, f.get(12)?.parse().ok()?);
    // USER_HZ is 100 on every Linux ABI Rust targets
    Some((u + st) / 100.0)
}

/// How to run a stage from its key alone (`exec-stage`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Spec {
    pub node: String,
    pub stage: String,
    pub version: u32,
    pub params: serde_json::Value,
    /// role -> the key of the entry that feeds it
    pub inputs: Vec<(String, CacheKey)>,
}

/// The last build of a node name, kept so `explain` can say what changed.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct NodeRecord {
    pub node: String,
    pub key: CacheKey,
    pub preimage: serde_json::Value,
}

#[derive(Debug, Clone)]
pub struct Store {
    pub root: PathBuf,
}

/// Hash over an entry's file records (sorted by name).
pub fn output_hash(files: &[FileRecord]) -> String {
    let mut s = String::new();
    for f in files {
        s.push_str(&format!("{}\t{}\t{}\n", f.name, f.size, f.sha256));
    }
    sha256_hex(s.as_bytes())
}

/// A held per-key lock; released on drop.
#[derive(Debug)]
pub struct KeyLock {
    _file: fs::File,
}

impl Store {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Store { root: root.into() }
    }

    pub fn entry_dir(&self, key: &CacheKey) -> PathBuf {
        self.root.join("entries").join(&key.0)
    }
    pub fn out_dir(&self, key: &CacheKey) -> PathBuf {
        self.entry_dir(key).join("out")
    }

    /// Read an entry's manifest if the entry is complete (cheap: parses the manifest and checks
    /// that each file exists with its recorded size; no hashing).
    pub fn manifest(&self, key: &CacheKey) -> Option<Manifest> {
        let dir = self.entry_dir(key);
        let bytes = fs::read(dir.join("manifest.json")).ok()?;
        let m: Manifest = serde_json::from_slice(&bytes).ok()?;
        if m.key != *key {
            return None;
        }
        for f in &m.files {
            match fs::metadata(dir.join("out").join(&f.name)) {
                Ok(md) if md.len() == f.size => {}
                _ => return None,
            }
        }
        Some(m)
    }

    /// Check every file of an entry against its manifest's sha256.
    pub fn verify(&self, key: &CacheKey) -> Result<Manifest> {
        let m = self.manifest(key).ok_or_else(|| anyhow!("cache entry {} is missing or incomplete", key.short()))?;
        let out = self.out_dir(key);
        for f in &m.files {
            let (h, _) = sha256_file(&out.join(&f.name))?;
            if h != f.sha256 {
                bail!(
                    "cache entry {} ({}) is corrupt: `{}` has sha256 {} but its manifest says {}",
                    key.short(),
                    m.node,
                    f.name,
                    &h[..12],
                    &f.sha256[..12]
                );
            }
        }
        let files_hash = output_hash(&m.files);
        if files_hash != m.output_hash {
            bail!("cache entry {} ({}) has an inconsistent manifest", key.short(), m.node);
        }
        Ok(m)
    }

    /// Remove an entry (moved aside first, so a reader never sees half of it).
    pub fn remove(&self, key: &CacheKey) -> Result<()> {
        let dir = self.entry_dir(key);
        if dir.exists() {
            let trash = self.root.join("tmp").join(format!("trash-{}-{}", key.short(), unique_suffix()));
            fs::create_dir_all(self.root.join("tmp"))?;
            fs::rename(&dir, &trash)?;
            fs::remove_dir_all(&trash).ok();
        }
        Ok(())
    }

    /// Take the lock of one key, waiting if another process holds it. `on_wait` is called
    /// once if we have to wait.
    pub fn lock(&self, key: &CacheKey, on_wait: impl FnOnce()) -> Result<KeyLock> {
        let dir = self.root.join("locks");
        fs::create_dir_all(&dir)?;
        let path = dir.join(format!("{}.lock", key.0));
        let f = fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .with_context(|| format!("opening lock {}", path.display()))?;
        match f.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                on_wait();
                f.lock().with_context(|| format!("waiting for lock {}", path.display()))?;
            }
            Err(fs::TryLockError::Error(e)) => return Err(e).context("taking a cache lock"),
        }
        Ok(KeyLock { _file: f })
    }

    /// A shared lock on an entry's contents, held while they are read (a stage consuming
    /// it, `check` and `report` reading it, a build that planned to consume it): whoever would
    /// remove or replace the entry (`gc`, `--force`) needs the exclusive one.
    ///
    /// The entry is checked after the lock is taken: one removed (by `gc`) between the caller
    /// finding it and locking it is an error that says so, never a missing file later.
    pub fn read_lock(&self, key: &CacheKey) -> Result<KeyLock> {
        self.try_read_lock(key)?.ok_or_else(|| {
            anyhow!(
                "cache entry {} was removed before it could be read (a `gc` beside this command?); run it again",
                key.short()
            )
        })
    }

    /// The shared lock on an entry that is complete once locked; `None` when it is not (removed,
    /// or never committed).
    pub fn try_read_lock(&self, key: &CacheKey) -> Result<Option<KeyLock>> {
        let f = self.reader_file(key)?;
        f.lock_shared().with_context(|| format!("taking a read lock on entry {}", key.short()))?;
        Ok(self.manifest(key).is_some().then_some(KeyLock { _file: f }))
    }

    /// The exclusive lock on an entry's contents, waiting for its readers; `on_wait` once if
    /// it has to wait.
    pub fn replace_lock(&self, key: &CacheKey, on_wait: impl FnOnce()) -> Result<KeyLock> {
        let f = self.reader_file(key)?;
        match f.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                on_wait();
                f.lock().with_context(|| format!("waiting for the readers of entry {}", key.short()))?;
            }
            Err(fs::TryLockError::Error(e)) => return Err(e).context("taking a cache lock"),
        }
        Ok(KeyLock { _file: f })
    }

    /// The exclusive lock on an entry's contents if nobody reads it now.
    pub fn try_replace_lock(&self, key: &CacheKey) -> Option<KeyLock> {
        let f = self.reader_file(key).ok()?;
        f.try_lock().ok()?;
        Some(KeyLock { _file: f })
    }

    fn reader_file(&self, key: &CacheKey) -> Result<fs::File> {
        let dir = self.root.join("locks");
        fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join(format!("{}.read", key.0));
        fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .with_context(|| format!("opening lock {}", path.display()))
    }

    /// Whether any process holds the lock of a key whose hex starts with `short` (a stage is
    /// running, or waiting to). Taking and dropping the lock is the test: advisory locks of a
    /// process that died are released by the kernel.
    pub fn lock_held(&self, short: &str) -> bool {
        let dir = self.root.join("locks");
        let held = |p: &Path| {
            fs::OpenOptions::new()
                .write(true)
                .open(p)
                .is_ok_and(|f| matches!(f.try_lock(), Err(fs::TryLockError::WouldBlock)))
        };
        // a full key names its lock file; a short one (work folders) is looked up
        if short.len() == 64 {
            return held(&dir.join(format!("{short}.lock")));
        }
        let Ok(rd) = fs::read_dir(&dir) else { return false };
        rd.flatten().any(|e| e.file_name().to_string_lossy().starts_with(short) && held(&e.path()))
    }

    /// A fresh work folder under `tmp/` for a stage about to run.
    pub fn work_dir(&self, key: &CacheKey) -> Result<PathBuf> {
        let dir = self.root.join("tmp").join(format!("{}-{}", key.short(), unique_suffix()));
        fs::create_dir_all(dir.join("out"))
            .with_context(|| format!("creating the work folder {} (is the cache folder writable?)", dir.display()))?;
        Ok(dir)
    }

    #[allow(clippy::too_many_arguments)]
    /// Seal a work folder whose `out/` is complete: hash the files, write preimage and
    /// manifest (last), fsync, and rename it into `entries/<key>`. With `replace` (a forced
    /// rebuild) a valid entry already there is swapped out once its readers are done.
    pub fn commit(
        &self,
        work: &Path,
        key: &CacheKey,
        node: &str,
        stage: &str,
        preimage: &serde_json::Value,
        spec: &Spec,
        seconds: f64,
        cpu_seconds: Option<f64>,
        replace: bool,
    ) -> Result<Manifest> {
        let out = work.join("out");
        let mut names = Vec::new();
        collect_files(&out, &out, &mut names)?;
        names.sort();
        let mut files = Vec::new();
        for name in names {
            let p = out.join(&name);
            fs::File::open(&p)?.sync_all()?;
            let (sha256, size) = sha256_file(&p)?;
            files.push(FileRecord { name, size, sha256 });
        }
        let m = Manifest {
            key: key.clone(),
            node: node.to_string(),
            stage: stage.to_string(),
            output_hash: output_hash(&files),
            files,
            seconds,
            cpu_seconds,
        };
        write_atomic(&work.join("preimage.json"), &serde_json::to_vec_pretty(preimage)?)?;
        write_atomic(&work.join("spec.json"), &serde_json::to_vec_pretty(spec)?)?;
        write_atomic(&work.join("manifest.json"), &serde_json::to_vec_pretty(&m)?)?;
        let dest = self.entry_dir(key);
        fs::create_dir_all(dest.parent().unwrap())?;
        if replace && dest.exists() {
            // a forced rebuild: once no process reads the old entry, swap the new one in
            let _x = self.replace_lock(key, || {})?;
            let trash = self.root.join("tmp").join(format!("trash-{}-{}", key.short(), unique_suffix()));
            fs::rename(&dest, &trash).with_context(|| format!("moving the old entry {} aside", dest.display()))?;
            fs::rename(work, &dest).with_context(|| format!("renaming entry into {}", dest.display()))?;
            fs::remove_dir_all(&trash).ok();
            return Ok(m);
        }
        if dest.exists() {
            // Someone else (without our lock: a stale entry being replaced) got here; ours wins
            // only if theirs is not valid.
            if self.manifest(key).is_some() {
                fs::remove_dir_all(work).ok();
                return self.manifest(key).ok_or_else(|| anyhow!("entry vanished"));
            }
            self.remove(key)?;
        }
        fs::rename(work, &dest).with_context(|| format!("renaming entry into {}", dest.display()))?;
        if let Ok(d) = fs::File::open(dest.parent().unwrap()) {
            d.sync_all().ok();
        }
        Ok(m)
    }

    pub fn record_node(&self, rec: &NodeRecord) -> Result<()> {
        let path = self.node_record_path(&rec.node);
        write_atomic(&path, &serde_json::to_vec_pretty(rec)?)
    }

    pub fn node_record(&self, node: &str) -> Option<NodeRecord> {
        let bytes = fs::read(self.node_record_path(node)).ok()?;
        serde_json::from_slice(&bytes).ok()
    }

    fn node_record_path(&self, node: &str) -> PathBuf {
        self.root.join("nodes").join(format!("{}.json", &sha256_hex(node.as_bytes())[..24]))
    }

    /// Save the spec of a planned stage so `exec-stage <key>` can run it.
    pub fn save_spec(&self, key: &CacheKey, spec: &Spec) -> Result<()> {
        write_atomic(&self.root.join("specs").join(format!("{}.json", key.0)), &serde_json::to_vec_pretty(spec)?)
    }

    pub fn load_spec(&self, key: &str) -> Result<Spec> {
        for p in
            [self.root.join("specs").join(format!("{key}.json")), self.root.join("entries").join(key).join("spec.json")]
        {
            if let Ok(b) = fs::read(&p) {
                return serde_json::from_slice(&b).with_context(|| format!("reading {}", p.display()));
            }
        }
        // allow a unique prefix
        let dir = self.root.join("specs");
        let mut hits = Vec::new();
        if let Ok(rd) = fs::read_dir(&dir) {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().to_string();
                if n.starts_with(key) {
                    hits.push(e.path());
                }
            }
        }
        match hits.len() {
            1 => serde_json::from_slice(&fs::read(&hits[0])?).with_context(|| format!("reading {}", hits[0].display())),
            0 => bail!("no planned or built stage has key `{key}` in {}", self.root.display()),
            _ => bail!("key prefix `{key}` is ambiguous ({} matches)", hits.len()),
        }
    }

    /// All entry keys on disk.
    pub fn entry_keys(&self) -> Vec<CacheKey> {
        let mut v = Vec::new();
        if let Ok(rd) = fs::read_dir(self.root.join("entries")) {
            for e in rd.flatten() {
                v.push(CacheKey(e.file_name().to_string_lossy().to_string()));
            }
        }
        v.sort();
        v
    }
}

fn collect_files(base: &Path, dir: &Path, out: &mut Vec<String>) -> Result<()> {
    for e in fs::read_dir(dir)? {
        let e = e?;
        let p = e.path();
        if e.file_type()?.is_dir() {
            collect_files(base, &p, out)?;
        } else {
            let rel = p.strip_prefix(base).unwrap().to_string_lossy().replace('\\', "/");
            out.push(rel);
        }
    }
    Ok(())
}

/// The cache key of a preimage.
pub fn key_of(preimage: &serde_json::Value) -> CacheKey {
    CacheKey(sha256_hex(&canonical_json(preimage)))
}
