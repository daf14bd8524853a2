//! [`RunSpace`]: where one run's iceoryx2 resources live, and their removal.
//!
//! Every run has its own id, its own root folder on tmpfs (`/dev/shm/dcmrta-<uid>/<run-id>/`,
//! for iceoryx2's files and sockets and the tick bell) and its own shared-memory prefix
//! (`dcmrta_<run-id>_`, since POSIX shm objects always live flat in `/dev/shm`), so runs and
//! tests never collide and "nothing left behind" is a listing of two places. The root is on
//! tmpfs because a node starts there in ~1 ms instead of ~0.5 s on disk.
//!
//! **Other users.** The base folder is per user (`dcmrta-<uid>`), created 0700 and checked
//! before every use without following links: a folder of this user, not a symlink, open to
//! nobody else ([`Error::UnsafeRunSpace`] otherwise), so another user can neither read, plant
//! nor rename anything under it. Run ids carry 48 random bits, so the flat shm names cannot be
//! planted ahead either. iceoryx2 creates its shm objects 0600, except its global management
//! segment, which it makes 0666 on purpose; [`RunSpace::restrict`] takes that back to 0600.

use std::path::{Path, PathBuf};

use iceoryx2::node::NodeView as _;
use iceoryx2::prelude::*;

use crate::Error;

/// Where one run's iceoryx2 resources live.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunSpace {
    /// The run id: `[a-z0-9-]`, at most 24 characters.
    pub run_id: String,
}

/// The environment variable that carries a run's secret from `dcmrta run` to its processes.
pub const RUN_SECRET_ENV: &str = "DCMRTA_RUN_SECRET";

/// 64 random bits from the kernel (the clock if it has none).
fn random_u64() -> u64 {
    let mut bytes = [0u8; 8];
    // SAFETY: getrandom writes at most `bytes.len()` bytes into the buffer.
    let got = unsafe { libc::getrandom(bytes.as_mut_ptr().cast(), bytes.len(), 0) };
    if got == bytes.len() as isize {
        u64::from_le_bytes(bytes)
    } else {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(1)
    }
}

/// A fresh run secret: 64 random bits from the kernel (never 0, which means "none").
pub fn fresh_secret() -> u64 {
    random_u64().max(1)
}

/// This process's run secret, from [`RUN_SECRET_ENV`] (16 hex digits); `None` if unset or not
/// one.
pub fn run_secret_from_env() -> Option<u64> {
    let v = std::env::var(RUN_SECRET_ENV).ok()?;
    u64::from_str_radix(v.trim(), 16).ok().filter(|&s| s != 0)
}

/// Prefix of the base folders of all users' runs (tmpfs): `/dev/shm/dcmrta-<uid>`.
pub const SHM_BASE: &str = "/dev/shm/dcmrta";

/// The base folder of this user's runs: `/dev/shm/dcmrta-<uid>`.
pub fn shm_base() -> PathBuf {
    // SAFETY: geteuid has no preconditions.
    PathBuf::from(format!("{SHM_BASE}-{}", unsafe { libc::geteuid() }))
}

/// Creates this user's base folder (0700) if it is missing and checks it, without following
/// links: a directory, owned by us, with no permission for group or others.
fn ensure_base() -> Result<PathBuf, Error> {
    use std::os::unix::fs::{DirBuilderExt as _, MetadataExt as _};
    let base = shm_base();
    match std::fs::DirBuilder::new().mode(0o700).create(&base) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(source) => {
            return Err(Error::Io {
                action: "create",
                path: base,
                source,
            });
        }
    }
    let unsafe_because = |reason: String| Error::UnsafeRunSpace {
        path: base.clone(),
        reason,
    };
    let meta = std::fs::symlink_metadata(&base).map_err(|e| unsafe_because(e.to_string()))?;
    if meta.file_type().is_symlink() {
        return Err(unsafe_because("it is a symbolic link".into()));
    }
    if !meta.is_dir() {
        return Err(unsafe_because("it is not a folder".into()));
    }
    // SAFETY: geteuid has no preconditions.
    let me = unsafe { libc::geteuid() };
    if meta.uid() != me {
        return Err(unsafe_because(format!(
            "it belongs to uid {}, not to this user (uid {me})",
            meta.uid()
        )));
    }
    if meta.mode() & 0o077 != 0 {
        return Err(unsafe_because(format!(
            "its mode is {:o}, open to others",
            meta.mode() & 0o777
        )));
    }
    Ok(base)
}

impl RunSpace {
    /// The space of run `run_id`; the id must be 1–24 characters of `[a-z0-9-]` (it becomes
    /// part of file names and unix socket paths, which are limited to 108 bytes).
    pub fn new(run_id: &str) -> Result<Self, Error> {
        let ok = !run_id.is_empty()
            && run_id.len() <= 24
            && run_id
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-');
        if !ok {
            return Err(Error::RunId {
                run_id: run_id.to_string(),
            });
        }
        ensure_base()?;
        Ok(Self {
            run_id: run_id.to_string(),
        })
    }

    /// A fresh run id: the process id and 48 random bits (from the kernel), so that no other
    /// user can guess the names of a run's files ahead of it.
    pub fn fresh_id() -> String {
        format!(
            "{:x}-{:012x}",
            std::process::id(),
            random_u64() & 0xffff_ffff_ffff
        )
    }

    /// Takes every shm object of this run that is open to group or others back to 0600: the
    /// one iceoryx2 creates so on purpose is its global management segment. Call after this
    /// process created its node (the world does, before any agent joins).
    pub fn restrict(&self) {
        use std::os::unix::fs::{MetadataExt as _, PermissionsExt as _};
        let prefix = self.prefix();
        // SAFETY: geteuid has no preconditions.
        let me = unsafe { libc::geteuid() };
        for e in std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
        {
            if !e.file_name().to_string_lossy().starts_with(&prefix) {
                continue;
            }
            if let Ok(meta) = std::fs::symlink_metadata(e.path())
                && meta.is_file()
                && meta.uid() == me
                && meta.mode() & 0o077 != 0
            {
                let _ = std::fs::set_permissions(e.path(), std::fs::Permissions::from_mode(0o600));
            }
        }
    }

    /// The run's root folder for iceoryx2 files and sockets.
    pub fn root(&self) -> PathBuf {
        shm_base().join(&self.run_id)
    }

    /// The run's folder of complete origin fields, written by the world and mapped by the
    /// agents (`scenario::planning::shared`); inside the root, so it goes with the run.
    pub fn fields_dir(&self) -> PathBuf {
        self.root().join("fields")
    }

    /// The run's prefix of shared-memory objects in `/dev/shm`.
    pub fn prefix(&self) -> String {
        format!("dcmrta_{}_", self.run_id.replace('-', "_"))
    }

    /// The iceoryx2 configuration of this run: root and prefix as above, no automatic
    /// dead-node cleanup (it makes start and stop O(N²); [`RunSpace::remove_stale`] does it).
    pub fn config(&self) -> Config {
        let mut config = Config::default();
        let root = format!("{}/", self.root().display());
        config
            .global
            .set_root_path(&iceoryx2::prelude::Path::new(root.as_bytes()).expect("checked run id"));
        config.global.prefix = FileName::new(self.prefix().as_bytes()).expect("checked run id");
        config.global.node.cleanup_dead_nodes_on_creation = false;
        config.global.node.cleanup_dead_nodes_on_destruction = false;
        config.global.service.cleanup_dead_nodes_on_open = false;
        config
    }

    /// Creates a node named `name` in this run, with iceoryx2's own signal handling disabled
    /// (the processes install their own handlers).
    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>, Error> {
        let node_name = NodeName::new(name).map_err(|source| Error::NodeName {
            name: name.to_string(),
            source,
        })?;
        NodeBuilder::new()
            .name(&node_name)
            .config(&self.config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|source| Error::CreateNode {
                name: name.to_string(),
                source,
            })
    }

    /// Every file and shared-memory object of this run that still exists.
    pub fn leftovers(&self) -> Vec<PathBuf> {
        let mut out = Vec::new();
        let root = self.root();
        if root.exists() {
            let mut stack = vec![root];
            while let Some(dir) = stack.pop() {
                out.push(dir.clone());
                if let Ok(rd) = std::fs::read_dir(&dir) {
                    for e in rd.flatten() {
                        let p = e.path();
                        if p.is_dir() {
                            stack.push(p);
                        } else {
                            out.push(p);
                        }
                    }
                }
            }
        }
        let prefix = self.prefix();
        if let Ok(rd) = std::fs::read_dir("/dev/shm") {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    out.push(e.path());
                }
            }
        }
        out.sort();
        out
    }

    /// Calls `f` on the state of every node of this run.
    fn list_nodes(
        &self,
        f: impl FnMut(NodeState<ipc::Service>) -> CallbackProgression,
    ) -> Result<(), Error> {
        Node::<ipc::Service>::list(&self.config(), f).map_err(|source| Error::ListNodes {
            run_id: self.run_id.clone(),
            source,
        })
    }

    /// Removes the resources of dead nodes of this run (a process killed without cleanup).
    /// Returns the number of dead nodes cleaned. Off the tick path: call it at start, on stop,
    /// or from `dcmrta clean`.
    pub fn remove_stale(&self) -> Result<usize, Error> {
        if !self.root().exists() {
            return Ok(0);
        }
        let mut cleaned = 0;
        self.list_nodes(|state| {
            if let NodeState::Dead(view) = state
                && view.try_remove_stale_resources().is_ok()
            {
                cleaned += 1;
            }
            CallbackProgression::Continue
        })?;
        Ok(cleaned)
    }

    /// The robots whose agent process is dead by iceoryx2's node monitor (a lock the kernel
    /// drops with the process, whatever pid namespace it ran in): every node named
    /// `agent-K` is dead and none alive. Their stale resources are removed, so each death is
    /// reported once.
    pub fn dead_agents(&self) -> Result<Vec<u32>, Error> {
        if !self.root().exists() {
            return Ok(Vec::new());
        }
        let robot = |name: &str| {
            name.strip_prefix("agent-")
                .and_then(|k| k.parse::<u32>().ok())
        };
        let mut alive = std::collections::BTreeSet::new();
        let mut dead = Vec::new();
        self.list_nodes(|state| {
            match state {
                NodeState::Alive(view) => {
                    if let Some(k) = view
                        .details()
                        .as_ref()
                        .and_then(|d| robot(d.name().as_str()))
                    {
                        alive.insert(k);
                    }
                }
                NodeState::Dead(view) => {
                    if let Some(k) = view
                        .details()
                        .as_ref()
                        .and_then(|d| robot(d.name().as_str()))
                    {
                        dead.push((k, view));
                    }
                }
                _ => {}
            }
            CallbackProgression::Continue
        })?;
        let mut out = Vec::new();
        for (k, view) in dead {
            if !alive.contains(&k) {
                let _ = view.try_remove_stale_resources();
                out.push(k);
            }
        }
        out.sort_unstable();
        out.dedup();
        Ok(out)
    }

    /// Number of alive nodes of this run (processes still attached).
    pub fn alive_nodes(&self) -> Result<usize, Error> {
        if !self.root().exists() {
            return Ok(0);
        }
        let mut alive = 0;
        self.list_nodes(|state| {
            if let NodeState::Alive(_) = state {
                alive += 1;
            }
            CallbackProgression::Continue
        })?;
        Ok(alive)
    }

    /// Removes everything of this run that is left. Only call when no process of the run is
    /// alive (after a clean stop, or from `dcmrta clean` after a crash).
    pub fn remove_all(&self) -> Result<(), Error> {
        self.remove_stale()?;
        // SAFETY: no process of this run (same root and prefix) is running, as required above.
        let _ = unsafe {
            iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&self.config())
        };
        for p in self.leftovers() {
            if p.starts_with("/dev/shm") && p.parent() == Some(Path::new("/dev/shm")) {
                let _ = std::fs::remove_file(&p);
            }
        }
        let root = self.root();
        if root.exists() {
            std::fs::remove_dir_all(&root).map_err(|source| Error::Io {
                action: "remove",
                path: root.clone(),
                source,
            })?;
        }
        // This user's base folder stays, empty and private: removing it could race with a run
        // starting beside us, whose files iceoryx2 would then create in a base folder of its
        // own making (0750), which the checks refuse.
        Ok(())
    }

    /// The ids of every run with a root folder on this machine (the names of shared-memory
    /// objects do not give the id back: their prefix has `_` for `-`).
    pub fn list_runs() -> Vec<String> {
        let mut ids: Vec<String> = std::fs::read_dir(shm_base())
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        ids.sort();
        ids.dedup();
        ids
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_ids_are_checked() {
        assert!(RunSpace::new("abc-12").is_ok());
        for bad in ["", "ABC", "a/b", "a_b", &"x".repeat(25)] {
            let e = RunSpace::new(bad).unwrap_err();
            assert!(
                matches!(&e, Error::RunId { run_id } if run_id == bad),
                "{e:?}"
            );
            let e = e.to_string();
            assert!(e.contains("run id"), "{e}");
        }
        let s = RunSpace::new(&RunSpace::fresh_id()).unwrap();
        assert!(s.prefix().starts_with("dcmrta_"));
        assert!(s.root().starts_with(shm_base()));
        assert!(RunSpace::fresh_id().len() <= 24);
        assert_ne!(RunSpace::fresh_id(), RunSpace::fresh_id());
        use std::os::unix::fs::PermissionsExt as _;
        let mode = std::fs::metadata(shm_base()).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o700, "{mode:o}");
    }
}
