//! Process handles for a WaitSet: [`PidFd`] (one process) and [`PidWatch`] (many behind one
//! epoll fd). The world attaches a [`PidWatch`] of its agents, so an agent's death wakes it at
//! once; an agent polls a [`PidFd`] of its world.

use std::cell::RefCell;
use std::collections::BTreeMap;

use iceoryx2::prelude::*;

/// A pidfd: a file descriptor that becomes readable when the process exits. Attach it to a
/// WaitSet with `attach_notification`.
#[derive(Debug)]
pub struct PidFd {
    fd: FileDescriptor,
    /// The watched process.
    pub pid: u32,
}

impl PidFd {
    /// Opens a pidfd for `pid`; fails if the process does not exist.
    pub fn open(pid: u32) -> std::io::Result<Self> {
        // SAFETY: pidfd_open takes a pid and flags and returns a new fd or -1.
        let raw =
            unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0 as libc::c_uint) };
        if raw < 0 {
            return Err(std::io::Error::last_os_error());
        }
        let fd = FileDescriptor::new(raw as i32)
            .ok_or_else(|| std::io::Error::other("pidfd_open returned an invalid fd"))?;
        Ok(Self { fd, pid })
    }

    /// True when the process has exited (non-blocking poll of the fd).
    pub fn has_exited(&self) -> bool {
        // SAFETY: the raw fd is only used for this poll while `self` owns it.
        let raw = unsafe { self.fd.native_handle() };
        let mut pfd = libc::pollfd {
            fd: raw,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd, zero timeout.
        let n = unsafe { libc::poll(&mut pfd, 1, 0) };
        n > 0 && pfd.revents & libc::POLLIN != 0
    }
}

impl FileDescriptorBased for PidFd {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for PidFd {}

/// A set of watched processes behind one epoll fd, so a single WaitSet attachment covers all
/// agents: the fd becomes readable when any watched process exits. Level-triggered: a robot
/// stays reported by [`PidWatch::exited`] until it is [`PidWatch::unwatch`]ed.
#[derive(Debug)]
pub struct PidWatch {
    epoll: FileDescriptor,
    // Interior mutability: the WaitSet holds a shared borrow while robots come and go.
    fds: RefCell<BTreeMap<u32, PidFd>>,
}

impl PidWatch {
    /// An empty watch.
    pub fn new() -> std::io::Result<Self> {
        // SAFETY: epoll_create1 returns a new fd or -1.
        let raw = unsafe { libc::epoll_create1(libc::EPOLL_CLOEXEC) };
        if raw < 0 {
            return Err(std::io::Error::last_os_error());
        }
        let epoll = FileDescriptor::new(raw)
            .ok_or_else(|| std::io::Error::other("epoll_create1 returned an invalid fd"))?;
        Ok(Self {
            epoll,
            fds: RefCell::new(BTreeMap::new()),
        })
    }

    fn raw(fd: &FileDescriptor) -> i32 {
        // SAFETY: the raw fd is only passed to epoll_ctl/epoll_wait while its owner lives.
        unsafe { fd.native_handle() }
    }

    /// Watches process `pid` as robot `key` (replacing an earlier watch of `key`). Fails when the
    /// process does not exist.
    pub fn watch(&self, key: u32, pid: u32) -> std::io::Result<()> {
        self.unwatch(key);
        let pidfd = PidFd::open(pid)?;
        let mut ev = libc::epoll_event {
            events: libc::EPOLLIN as u32,
            u64: key as u64,
        };
        // SAFETY: valid epoll fd, valid pidfd, a live event struct.
        let rc = unsafe {
            libc::epoll_ctl(
                Self::raw(&self.epoll),
                libc::EPOLL_CTL_ADD,
                Self::raw(&pidfd.fd),
                &mut ev,
            )
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
        self.fds.borrow_mut().insert(key, pidfd);
        Ok(())
    }

    /// Stops watching robot `key`.
    pub fn unwatch(&self, key: u32) {
        let removed = self.fds.borrow_mut().remove(&key);
        if let Some(pidfd) = removed {
            // SAFETY: both fds are valid; the event argument may be null for DEL.
            unsafe {
                libc::epoll_ctl(
                    Self::raw(&self.epoll),
                    libc::EPOLL_CTL_DEL,
                    Self::raw(&pidfd.fd),
                    std::ptr::null_mut(),
                );
            }
        }
    }

    /// The watched robots whose process has exited, ascending (does not block).
    pub fn exited(&self) -> Vec<u32> {
        let mut events = [libc::epoll_event { events: 0, u64: 0 }; 64];
        let mut out = Vec::new();
        loop {
            // SAFETY: a valid epoll fd and a buffer of 64 events; zero timeout.
            let n = unsafe { libc::epoll_wait(Self::raw(&self.epoll), events.as_mut_ptr(), 64, 0) };
            if n <= 0 {
                break;
            }
            for e in &events[..n as usize] {
                out.push(e.u64 as u32);
            }
            if (n as usize) < events.len() {
                break;
            }
            // Level-triggered: a full buffer may repeat keys; stop once no new ones appear.
            if out.len() > 4 * self.len() {
                break;
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Number of watched processes.
    pub fn len(&self) -> usize {
        self.fds.borrow().len()
    }

    /// True when nothing is watched.
    pub fn is_empty(&self) -> bool {
        self.fds.borrow().is_empty()
    }

    /// The watched robots, ascending.
    pub fn keys(&self) -> Vec<u32> {
        self.fds.borrow().keys().copied().collect()
    }
}

impl FileDescriptorBased for PidWatch {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.epoll
    }
}

impl SynchronousMultiplexing for PidWatch {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pidfd_sees_a_child_exit() {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let fd = PidFd::open(child.id()).unwrap();
        child.wait().unwrap();
        assert!(fd.has_exited());
        let mut sleeper = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let fd = PidFd::open(sleeper.id()).unwrap();
        assert!(!fd.has_exited());
        sleeper.kill().unwrap();
        sleeper.wait().unwrap();
        assert!(fd.has_exited());
    }

    #[test]
    fn pidwatch_reports_exactly_the_dead() {
        let mut a = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let mut b = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let w = PidWatch::new().unwrap();
        w.watch(3, a.id()).unwrap();
        w.watch(9, b.id()).unwrap();
        assert!(w.exited().is_empty());
        b.kill().unwrap();
        b.wait().unwrap();
        assert_eq!(w.exited(), vec![9]);
        assert_eq!(w.exited(), vec![9], "level-triggered until unwatched");
        w.unwatch(9);
        assert!(w.exited().is_empty());
        assert_eq!(w.len(), 1);
        a.kill().unwrap();
        a.wait().unwrap();
        assert_eq!(w.exited(), vec![3]);
        assert!(w.watch(4, 999_999_999).is_err(), "no such process");
    }
}
