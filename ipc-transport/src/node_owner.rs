//! [`RunSpace::node_holder`]: which process the kernel says holds an iceoryx2 node of the run.
//!
//! iceoryx2 keeps a node alive by an `fcntl` write lock that its process holds on the node's
//! monitor file (`<root>/nodes/<prefix><node id>.node_monitor`) for as long as the node exists.
//! `F_GETLK` on that file returns the holder's pid as the kernel knows it, translated into the
//! asking process's pid namespace: not a number the process reported about itself. The world
//! identifies the sender of a hello this way (the sample header names the sending node).

use std::fs::OpenOptions;
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::PathBuf;

use crate::RunSpace;

impl RunSpace {
    /// The monitor file of node `node_id` (an iceoryx2 `UniqueNodeId` value) of this run.
    pub fn node_monitor_path(&self, node_id: u128) -> PathBuf {
        self.root()
            .join("nodes")
            .join(format!("{}{node_id}.node_monitor", self.prefix()))
    }

    /// The pid of the process that holds node `node_id` of this run, as the kernel reports the
    /// holder of its monitor lock; `None` when the node has no monitor file, nobody holds its
    /// lock (the node is dead), or the holder is not visible from this pid namespace. Asked
    /// from the process that holds the node itself, it is `None` too (a process's own locks
    /// never conflict with its own probe).
    pub fn node_holder(&self, node_id: u128) -> Option<u32> {
        let file = OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
            .open(self.node_monitor_path(node_id))
            .ok()?;
        // SAFETY: a zeroed flock is a valid value; fcntl(F_GETLK) only writes into it.
        let mut probe: libc::flock = unsafe { std::mem::zeroed() };
        probe.l_type = libc::F_WRLCK as _;
        probe.l_whence = libc::SEEK_SET as _;
        // SAFETY: the descriptor is open for the call's duration; `probe` is a valid flock.
        if unsafe { libc::fcntl(file.as_raw_fd(), libc::F_GETLK, &mut probe) } != 0 {
            return None;
        }
        (probe.l_type != libc::F_UNLCK as _ && probe.l_pid > 0).then_some(probe.l_pid as u32)
    }
}

#[cfg(test)]
mod tests {
    use std::ffi::CString;

    use super::*;
    use crate::quiet_logs;

    #[test]
    fn the_kernel_names_the_process_that_holds_a_node() {
        quiet_logs();
        let space = RunSpace::new(&format!("nh{}", std::process::id())).unwrap();
        // A node of this very process: its own lock never conflicts with its own probe.
        let mine = space.node("mine").unwrap();
        assert_eq!(space.node_holder(mine.id().value()), None);
        assert_eq!(space.node_holder(12345), None, "no such node");
        // Another process holding the write lock on a node's monitor file, as iceoryx2 does.
        let path = space.node_monitor_path(777);
        std::fs::write(&path, b"").unwrap();
        let cpath = CString::new(path.to_str().unwrap()).unwrap();
        let mut pipe = [0i32; 2];
        // SAFETY: pipe writes two descriptors into the array.
        assert_eq!(unsafe { libc::pipe(pipe.as_mut_ptr()) }, 0);
        // SAFETY: the child only makes async-signal-safe calls (open, fcntl, write, pause)
        // before it is killed; the parent waits for it.
        let child = unsafe { libc::fork() };
        assert!(child >= 0);
        if child == 0 {
            unsafe {
                let fd = libc::open(cpath.as_ptr(), libc::O_RDWR);
                let mut lock: libc::flock = std::mem::zeroed();
                lock.l_type = libc::F_WRLCK as _;
                lock.l_whence = libc::SEEK_SET as _;
                let ok = fd >= 0 && libc::fcntl(fd, libc::F_SETLK, &lock) == 0;
                libc::write(pipe[1], [ok as u8].as_ptr().cast(), 1);
                loop {
                    libc::pause();
                }
            }
        }
        let mut ok = [0u8; 1];
        // SAFETY: reading one byte into a one-byte buffer.
        assert_eq!(unsafe { libc::read(pipe[0], ok.as_mut_ptr().cast(), 1) }, 1);
        assert_eq!(ok[0], 1, "the child holds the lock");
        let held = space.node_holder(777);
        // SAFETY: the child is ours; killing and reaping it.
        unsafe {
            libc::kill(child, libc::SIGKILL);
            libc::waitpid(child, std::ptr::null_mut(), 0);
            libc::close(pipe[0]);
            libc::close(pipe[1]);
        }
        assert_eq!(held, Some(child as u32));
        assert_eq!(space.node_holder(777), None, "a dead holder's lock is gone");
        drop(mine);
        space.remove_all().unwrap();
    }
}
