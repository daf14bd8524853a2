//! The tick bell: one futex word in a shared page that wakes every agent at once, and an
//! answer counter that lets only the last answer of a tick wake the world.
//!
//! iceoryx2 events have no broadcast: a notifier sends one wake-up datagram per listener, so
//! with an event the world paid one `sendto` per agent per tick (about 0.5 ms of its time per
//! tick at 100 agents, on the critical path of every lockstep tick), and each agent paid an
//! `epoll_wait` and a `recvfrom` to take it. The bell replaces that with a counter in shared
//! memory: the world bumps it after publishing a snapshot and calls `FUTEX_WAKE` once for all
//! waiters; an agent sleeps in `FUTEX_WAIT` on the value it last saw. A wake-up cannot be lost:
//! `FUTEX_WAIT` returns at once when the counter already moved on.
//!
//! The way back is counted too. Every agent bumps `answers` after publishing a state; the world
//! stores in `want` the count at which the answers it misses may all be in, and only the agent
//! whose bump reaches `want` sends the world a `ready` event (the world keeps sleeping in its
//! WaitSet, on `ready` and on the agents' pidfds). Before, every answer sent one datagram and
//! the world woke about 17 times a tick at 100 agents, each time preempting an agent.
//! Both sides use sequentially consistent operations: the world stores `want`, then reads
//! `answers`; an agent bumps `answers`, then reads `want`. Either the world sees the last
//! answer, or that agent sees the world's `want`, so the last answer is never slept through.
//!
//! The page lives in the run's root folder (`tick.bell`, on tmpfs), so it is one of the run's
//! files: [`RunSpace::leftovers`] lists it and [`RunSpace::remove_all`] removes it. The world
//! creates it (a fresh inode each time: a stale bell of a crashed world is unlinked first, so an
//! agent still mapping it can never fault). Agents map it writable (they count their answers);
//! a misbehaving agent that scribbles on it can cause early or late wake-ups, never a hang:
//! the world's waits all have a timeout, and it drains every answer that is in whatever the
//! counters say. (A process that truncates the file makes every process that maps it fault:
//! the same holds for iceoryx2's own shared-memory files; the run's files are only as safe as
//! the user account that owns them.) The page records the pid of the world that created it,
//! which agents compare with the snapshot's `world_pid` to notice a bell of an earlier world.

use std::fs::{File, OpenOptions};
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use crate::{Error, RunSpace};

/// Marks an initialised bell page ("DCTB"); written last by the world.
const MAGIC: u32 = 0x4443_5442;
/// Layout version of the page.
pub(crate) const VERSION: u32 = 1;
/// Size of the mapping (one page).
pub(crate) const PAGE: usize = 4096;

/// The shared page. Each counter sits on its own cache line. Every field is atomic (the padding
/// too): other processes write this memory.
#[repr(C, align(64))]
struct Page {
    magic: AtomicU32,
    version: AtomicU32,
    world_pid: AtomicU32,
    _header: [AtomicU32; 13],
    /// Bumped once per published snapshot; the futex word.
    rings: AtomicU32,
    _rings_line: [AtomicU32; 15],
    /// Bumped by agents, once per published state.
    answers: AtomicU32,
    _answers_line: [AtomicU32; 15],
    /// The world's wake-up mark: the `answers` value whose bump sends `ready`.
    want: AtomicU32,
}

const _: () = assert!(std::mem::size_of::<Page>() <= PAGE);
const _: () = assert!(std::mem::offset_of!(Page, rings) == 64);
const _: () = assert!(std::mem::offset_of!(Page, answers) == 128);
const _: () = assert!(std::mem::offset_of!(Page, want) == 192);

/// A mapped tick bell: the world's (which rings) or an agent's (which waits and counts its
/// answers).
#[derive(Debug)]
pub struct TickBell {
    page: *const Page,
    path: PathBuf,
    owner: bool,
}

// SAFETY: the page is only accessed through atomics; the mapping lives as long as the value.
unsafe impl Send for TickBell {}
// SAFETY: as above; every access is an atomic operation on shared memory.
unsafe impl Sync for TickBell {}

/// What [`TickBell::wait`] saw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ring {
    /// The counter moved past the value waited on.
    Rang,
    /// The timeout passed with no ring.
    TimedOut,
}

impl TickBell {
    /// The bell's file in `space`.
    pub fn path(space: &RunSpace) -> PathBuf {
        space.root().join("tick.bell")
    }

    /// Creates the bell of `space` for the world: a new zeroed page (replacing any bell an
    /// earlier, dead world left), stamped with this process's pid. Fails while the world that
    /// made the existing bell is still alive: a second world must not take over its agents.
    pub fn create(space: &RunSpace) -> Result<Self, Error> {
        let path = Self::path(space);
        std::fs::create_dir_all(space.root()).map_err(|source| Error::Io {
            action: "create",
            path: space.root(),
            source,
        })?;
        if let Ok(old) = Self::open(space) {
            let pid = old.world_pid();
            if pid != std::process::id() && crate::PidFd::open(pid).is_ok_and(|p| !p.has_exited()) {
                return Err(Error::BellLiveWorld {
                    run_id: space.run_id.clone(),
                    pid,
                });
            }
        }
        let _ = std::fs::remove_file(&path);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&path)
            .map_err(|source| io_error("create the tick bell", &path, source))?;
        file.set_len(PAGE as u64)
            .map_err(|source| io_error("size the tick bell", &path, source))?;
        let page = map(&file).map_err(|source| io_error("map", &path, source))?;
        let bell = Self {
            page,
            path,
            owner: true,
        };
        let p = bell.page();
        p.version.store(VERSION, Ordering::Relaxed);
        p.world_pid.store(std::process::id(), Ordering::Relaxed);
        p.magic.store(MAGIC, Ordering::Release);
        Ok(bell)
    }

    /// Opens the bell of `space` for an agent. Fails while the world has not created it yet, or
    /// when the file is not a bell of this version.
    pub fn open(space: &RunSpace) -> Result<Self, Error> {
        let path = Self::path(space);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|source| io_error("open the tick bell", &path, source))?;
        let len = file.metadata().map(|m| m.len()).unwrap_or(0);
        if len < PAGE as u64 {
            return Err(Error::BellTooShort { path, len });
        }
        let page = map(&file).map_err(|source| io_error("map", &path, source))?;
        let bell = Self {
            page,
            path,
            owner: false,
        };
        let p = bell.page();
        if p.magic.load(Ordering::Acquire) != MAGIC {
            return Err(Error::BellUninitialised {
                path: bell.path.clone(),
            });
        }
        let version = p.version.load(Ordering::Relaxed);
        if version != VERSION {
            return Err(Error::BellVersion {
                path: bell.path.clone(),
                version,
            });
        }
        Ok(bell)
    }

    fn page(&self) -> &Page {
        // SAFETY: `page` points to a live mapping of PAGE bytes for as long as `self`.
        unsafe { &*self.page }
    }

    /// The pid of the world that created this bell.
    pub fn world_pid(&self) -> u32 {
        self.page().world_pid.load(Ordering::Relaxed)
    }

    /// The current ring count. Read it *before* looking for a new snapshot, then
    /// [`TickBell::wait`] on it: a ring in between makes the wait return at once.
    pub fn rings(&self) -> u32 {
        self.page().rings.load(Ordering::Acquire)
    }

    /// Rings the bell (world only): bumps the counter and wakes every waiting agent with one
    /// system call. Returns how many waiters were woken.
    pub fn ring(&self) -> Result<usize, Error> {
        if !self.owner {
            return Err(Error::BellNotOwner {
                path: self.path.clone(),
            });
        }
        let word = &self.page().rings;
        word.fetch_add(1, Ordering::Release);
        // SAFETY: FUTEX_WAKE on a valid, aligned u32 of a shared mapping.
        let woken = unsafe {
            libc::syscall(
                libc::SYS_futex,
                word.as_ptr(),
                libc::FUTEX_WAKE,
                i32::MAX,
                std::ptr::null::<libc::timespec>(),
                std::ptr::null::<u32>(),
                0u32,
            )
        };
        if woken < 0 {
            // Read errno before anything else can touch it.
            let source = std::io::Error::last_os_error();
            return Err(Error::BellWake {
                path: self.path.clone(),
                source,
            });
        }
        Ok(woken as usize)
    }

    /// Sleeps until the ring count differs from `seen` or `timeout` passes. Returns at once
    /// when it already differs. A signal (SIGTERM) also ends the wait early, as `Rang`.
    pub fn wait(&self, seen: u32, timeout: Duration) -> Ring {
        let word = &self.page().rings;
        if word.load(Ordering::Acquire) != seen {
            return Ring::Rang;
        }
        let ts = libc::timespec {
            tv_sec: timeout.as_secs() as libc::time_t,
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        // SAFETY: FUTEX_WAIT on a valid, aligned u32 of a shared mapping, with a relative
        // timeout that lives across the call.
        let rc = unsafe {
            libc::syscall(
                libc::SYS_futex,
                word.as_ptr(),
                libc::FUTEX_WAIT,
                seen,
                &ts as *const libc::timespec,
                std::ptr::null::<u32>(),
                0u32,
            )
        };
        if rc == 0 {
            return Ring::Rang;
        }
        match std::io::Error::last_os_error().raw_os_error() {
            Some(libc::ETIMEDOUT) => Ring::TimedOut,
            // EAGAIN: the counter moved before the call; EINTR: a signal.
            _ => Ring::Rang,
        }
    }
}

impl TickBell {
    /// The agents' answer count (world). Read it *before* draining the answers: every answer
    /// counted before that read is then drained, so [`TickBell::want`] never waits for one
    /// too many.
    pub fn answers(&self) -> u32 {
        self.page().answers.load(Ordering::SeqCst)
    }

    /// Asks for a `ready` event once the answer count reaches `mark` (world). Returns true when
    /// it already has: then no event will come, and the world should drain at once.
    pub fn want(&self, mark: u32) -> bool {
        let p = self.page();
        p.want.store(mark, Ordering::SeqCst);
        reached(p.answers.load(Ordering::SeqCst), mark)
    }

    /// Asks for no `ready` at all (world, realtime: it drains at the deadline).
    pub fn want_nothing(&self) {
        let p = self.page();
        p.want.store(
            p.answers.load(Ordering::SeqCst).wrapping_add(1 << 31),
            Ordering::SeqCst,
        );
    }

    /// Counts one published answer (agent; call it after the publish). Returns true when this
    /// answer reaches the world's mark: the caller then sends the `ready` event.
    pub fn answered(&self) -> bool {
        let p = self.page();
        let n = p.answers.fetch_add(1, Ordering::SeqCst).wrapping_add(1);
        n == p.want.load(Ordering::SeqCst)
    }
}

/// `count` has reached `mark`, on a wrapping counter.
fn reached(count: u32, mark: u32) -> bool {
    (count.wrapping_sub(mark) as i32) >= 0
}

impl Drop for TickBell {
    fn drop(&mut self) {
        // SAFETY: unmapping the mapping made in `map`, which nothing references any more.
        unsafe {
            libc::munmap(self.page as *mut libc::c_void, PAGE);
        }
    }
}

/// The [`Error::Io`] of `action` on the bell's file `path`.
fn io_error(action: &'static str, path: &Path, source: std::io::Error) -> Error {
    Error::Io {
        action,
        path: path.to_path_buf(),
        source,
    }
}

/// Maps the first page of `file`, shared and writable.
fn map(file: &File) -> std::io::Result<*const Page> {
    let prot = libc::PROT_READ | libc::PROT_WRITE;
    // SAFETY: a shared mapping of PAGE bytes of an open file of at least that size.
    let p = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            PAGE,
            prot,
            libc::MAP_SHARED,
            file.as_raw_fd(),
            0,
        )
    };
    if p == libc::MAP_FAILED {
        return Err(std::io::Error::last_os_error());
    }
    Ok(p as *const Page)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    fn space(tag: &str) -> RunSpace {
        RunSpace::new(&format!("{tag}{}", std::process::id())).unwrap()
    }

    #[test]
    fn a_ring_wakes_a_waiter_in_another_thread_and_none_is_lost() {
        let space = space("b");
        let world = TickBell::create(&space).unwrap();
        let agent = TickBell::open(&space).unwrap();
        assert_eq!(agent.world_pid(), std::process::id());
        let seen = agent.rings();
        assert_eq!(
            agent.wait(seen, Duration::from_millis(20)),
            Ring::TimedOut,
            "no ring, no wake-up"
        );
        // A ring before the wait: the wait returns at once.
        world.ring().unwrap();
        let t = Instant::now();
        assert_eq!(agent.wait(seen, Duration::from_secs(10)), Ring::Rang);
        assert!(t.elapsed() < Duration::from_secs(5));
        // A ring during the wait, from another thread.
        let seen = agent.rings();
        std::thread::scope(|s| {
            let waiter = s.spawn(|| agent.wait(seen, Duration::from_secs(30)));
            std::thread::sleep(Duration::from_millis(50));
            world.ring().unwrap();
            assert_eq!(waiter.join().unwrap(), Ring::Rang);
        });
        assert_eq!(agent.rings(), seen + 1);
        assert!(agent.ring().is_err(), "an agent's bell cannot ring");
        drop((agent, world));
        space.remove_all().unwrap();
        assert!(space.leftovers().is_empty());
    }

    #[test]
    fn only_the_answer_that_reaches_the_mark_asks_for_ready() {
        let space = space("d");
        let world = TickBell::create(&space).unwrap();
        let agents: Vec<TickBell> = (0..3).map(|_| TickBell::open(&space).unwrap()).collect();
        let mark = world.answers();
        assert!(!world.want(mark.wrapping_add(3)), "nothing answered yet");
        let asks: Vec<bool> = agents.iter().map(TickBell::answered).collect();
        assert_eq!(
            asks,
            [false, false, true],
            "the third answer completes the tick"
        );
        assert!(
            !agents[0].answered(),
            "a late extra answer asks for nothing"
        );
        assert!(
            world.want(mark.wrapping_add(4)),
            "already reached: drain at once"
        );
        // Marks compare on the wrapping counter.
        assert!(reached(2, u32::MAX));
        assert!(!reached(u32::MAX, 2));
        drop((agents, world));
        space.remove_all().unwrap();
    }

    #[test]
    fn a_missing_or_foreign_bell_is_refused() {
        let space = space("c");
        let e = TickBell::open(&space).unwrap_err();
        let bell_path = TickBell::path(&space);
        assert!(
            matches!(
                &e,
                Error::Io { action: "open the tick bell", path, .. } if *path == bell_path
            ),
            "{e:?}"
        );
        assert!(
            std::error::Error::source(&e).is_some(),
            "the io error is kept"
        );
        let e = e.to_string();
        assert!(e.contains("tick.bell"), "{e}");
        std::fs::create_dir_all(space.root()).unwrap();
        std::fs::write(TickBell::path(&space), b"not a bell").unwrap();
        let e = TickBell::open(&space).unwrap_err().to_string();
        assert!(e.contains("not a tick bell"), "{e}");
        // The world replaces whatever was there.
        let world = TickBell::create(&space).unwrap();
        let old = TickBell::open(&space).unwrap();
        world.ring().unwrap();
        // A second world (after a crash) makes a fresh bell; an agent still holding the old one
        // keeps a valid mapping of the unlinked page, and a fresh open finds the new bell.
        let world2 = TickBell::create(&space).unwrap();
        assert_eq!(old.rings(), 1, "the old page stays mapped and readable");
        assert_eq!(TickBell::open(&space).unwrap().rings(), 0, "a fresh bell");
        drop((old, world, world2));
        // A bell whose world is alive (another process) is not taken over.
        let mut other = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let world = TickBell::create(&space).unwrap();
        world.page().world_pid.store(other.id(), Ordering::Relaxed);
        let e = TickBell::create(&space).unwrap_err();
        assert!(
            matches!(&e, Error::BellLiveWorld { pid, .. } if *pid == other.id()),
            "{e:?}"
        );
        let e = e.to_string();
        assert!(e.contains("already has a live world"), "{e}");
        other.kill().unwrap();
        other.wait().unwrap();
        assert!(TickBell::create(&space).is_ok(), "its world is gone now");
        drop(world);
        space.remove_all().unwrap();
        assert!(space.leftovers().is_empty());
    }
}
