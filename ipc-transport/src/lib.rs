//! The iceoryx2 side of DC-MRTA, shared by the `world` and `agent` processes.
//!
//! - [`RunSpace`]: where a run's files live. Every run has its own id, its own root folder on
//!   tmpfs (`/dev/shm/dcmrta/<run-id>/`, for iceoryx2's files and sockets) and its own shared-memory
//!   prefix (`dcmrta_<run-id>_`, since POSIX shm objects always live flat in `/dev/shm`), so
//!   runs and tests never collide and "nothing left behind" is a listing of two places.
//! - [`Services`]: the services of `ipc_schema::service` (`state` in [`STATE_SHARDS`] shards),
//!   opened with QoS sized for `MAX_ROBOTS` plus a margin (iceoryx2's defaults of 2–16 fail at
//!   a few robots), automatic dead-node scans off (they make start and stop O(N²)), signal
//!   handling left to us.
//! - [`TickBell`]: the futex word in a shared page that wakes every agent for a new snapshot
//!   with one system call (iceoryx2 events have no broadcast).
//! - [`PidFd`]: a process handle the world puts in its WaitSet, so an agent's death wakes it
//!   at once.
//!
//! Lessons measured with a prototype are built in: root on tmpfs (a node starts in ~1 ms
//! instead of ~0.5 s on disk), explicit cleanup in one place ([`RunSpace::remove_stale`]), and
//! a raised fd limit for the world ([`raise_fd_limit`]; the world needs ~6 fds per agent and
//! running out is silent in iceoryx2).

use std::path::{Path, PathBuf};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use ipc_schema::{AgentState, MAX_ROBOTS, WorldSnapshot, service};

pub use iceoryx2;

mod bell;
pub use bell::{Ring, TickBell};

/// Ports beyond `MAX_ROBOTS` that every service admits (tools, tests, a second world attempt).
pub const PORT_MARGIN: usize = 16;

/// Event id of the `ready` service: a new state is out.
pub const EVENT_READY: EventId = EventId::new(0);
/// Largest event id of the `ready` service. It uses id 0 only; a small maximum matters because
/// a listener's wait scans one counter per possible id (iceoryx2's default is 255, which made
/// that scan the largest user-space cost of an idle agent's tick when ticks were events too).
const EVENT_ID_MAX: usize = 1;

/// Boxed error of the transport layer (iceoryx2's errors are many distinct types).
pub type Error = Box<dyn std::error::Error + Send + Sync>;

/// Where one run's iceoryx2 resources live.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunSpace {
    /// The run id: `[a-z0-9-]`, at most 24 characters.
    pub run_id: String,
}

/// Base folder of all runs' root folders (tmpfs).
pub const SHM_BASE: &str = "/dev/shm/dcmrta";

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
            return Err(
                format!("run id {run_id:?}: must be 1-24 characters of a-z, 0-9 and '-'").into(),
            );
        }
        Ok(Self {
            run_id: run_id.to_string(),
        })
    }

    /// A fresh run id from the process id and the clock.
    pub fn fresh_id() -> String {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        format!("{:x}-{:x}", std::process::id(), (nanos as u64) & 0xff_ffff)
    }

    /// The run's root folder for iceoryx2 files and sockets.
    pub fn root(&self) -> PathBuf {
        Path::new(SHM_BASE).join(&self.run_id)
    }

    /// The run's prefix of shared-memory objects in `/dev/shm`.
    pub fn prefix(&self) -> String {
        format!("dcmrta_{}_", self.run_id.replace('-', "_"))
    }

    /// The iceoryx2 configuration of this run: root and prefix as above, no automatic
    /// dead-node cleanup.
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
        Ok(NodeBuilder::new()
            .name(&NodeName::new(name)?)
            .config(&self.config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()?)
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

    /// Removes the resources of dead nodes of this run (a process killed without cleanup).
    /// Returns the number of dead nodes cleaned. Off the tick path: call it at start, on stop,
    /// or from `dcmrta clean`.
    pub fn remove_stale(&self) -> Result<usize, Error> {
        if !self.root().exists() {
            return Ok(0);
        }
        let mut cleaned = 0;
        Node::<ipc::Service>::list(&self.config(), |state| {
            if let NodeState::Dead(view) = state
                && view.try_remove_stale_resources().is_ok()
            {
                cleaned += 1;
            }
            CallbackProgression::Continue
        })?;
        Ok(cleaned)
    }

    /// Number of alive nodes of this run (processes still attached).
    pub fn alive_nodes(&self) -> Result<usize, Error> {
        if !self.root().exists() {
            return Ok(0);
        }
        let mut alive = 0;
        Node::<ipc::Service>::list(&self.config(), |state| {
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
            std::fs::remove_dir_all(&root)?;
        }
        // The shared base folder goes when the last run's folder is gone.
        let _ = std::fs::remove_dir(SHM_BASE);
        Ok(())
    }

    /// The ids of every run with a root folder or shared-memory objects on this machine.
    pub fn list_runs() -> Vec<String> {
        let mut ids: Vec<String> = std::fs::read_dir(SHM_BASE)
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

/// How many `state` services a run has. Robot `K` publishes on shard `K % STATE_SHARDS`
/// ([`state_shard`]). iceoryx2's `Subscriber::receive` scans the publisher connections from the
/// first one on every call, so draining `N` states from one service costs about `N²/2` scans
/// (at 1000 agents that was 20 ms of the world's time per tick); over `S` shards it is `N²/2S`.
pub const STATE_SHARDS: usize = 16;

/// The `state` shard robot `robot_id` publishes on.
pub fn state_shard(robot_id: u32) -> usize {
    robot_id as usize % STATE_SHARDS
}

/// The name of `state` shard `shard` (`state-3`).
fn state_service(shard: usize) -> String {
    format!("{}-{shard}", service::STATE)
}

/// The run's services, opened (or created) with QoS sized for `MAX_ROBOTS`: the `state`
/// shards, `snapshot` and `ready`. (The world → agents wake-up is the [`TickBell`].)
pub struct Services {
    /// Agents → world, one service per shard; `None` for the shards not opened
    /// ([`Services::open_for_robot`] opens only its robot's).
    pub state: Vec<Option<PubSubFactory<ipc::Service, AgentState, ()>>>,
    /// World → agents.
    pub snapshot: PubSubFactory<ipc::Service, WorldSnapshot, ()>,
    /// Agents → world: ready event.
    pub ready: EventFactory<ipc::Service>,
    space: RunSpace,
}

impl Services {
    /// Opens every service of `space` through `node`, creating them if they do not exist (the
    /// world, and tools that watch a run).
    pub fn open(space: &RunSpace, node: &Node<ipc::Service>) -> Result<Self, Error> {
        Self::open_shards(space, node, |_| true)
    }

    /// Opens the services an agent for robot `robot_id` needs: its own `state` shard and the
    /// shared ones.
    pub fn open_for_robot(
        space: &RunSpace,
        node: &Node<ipc::Service>,
        robot_id: u32,
    ) -> Result<Self, Error> {
        Self::open_shards(space, node, |k| k == state_shard(robot_id))
    }

    fn open_shards(
        space: &RunSpace,
        node: &Node<ipc::Service>,
        wanted: impl Fn(usize) -> bool,
    ) -> Result<Self, Error> {
        let n = MAX_ROBOTS + PORT_MARGIN;
        let per_shard = MAX_ROBOTS.div_ceil(STATE_SHARDS) + PORT_MARGIN;
        let name = |s: &str| ServiceName::new(&service::name(&space.run_id, s));
        let mut state = Vec::with_capacity(STATE_SHARDS);
        for shard in 0..STATE_SHARDS {
            if !wanted(shard) {
                state.push(None);
                continue;
            }
            state.push(Some(
                node.service_builder(&name(&state_service(shard))?)
                    .publish_subscribe::<AgentState>()
                    .max_publishers(per_shard)
                    .max_subscribers(2)
                    .max_nodes(per_shard + 2)
                    .history_size(0)
                    .subscriber_max_buffer_size(1)
                    .subscriber_max_borrowed_samples(1)
                    .enable_safe_overflow(true)
                    .open_or_create()?,
            ));
        }
        let snapshot = node
            .service_builder(&name(service::SNAPSHOT)?)
            .publish_subscribe::<WorldSnapshot>()
            .max_publishers(2)
            .max_subscribers(n)
            .max_nodes(n + 2)
            .history_size(1)
            .subscriber_max_buffer_size(1)
            .subscriber_max_borrowed_samples(1)
            .enable_safe_overflow(true)
            .open_or_create()?;
        let ready = node
            .service_builder(&name(service::READY)?)
            .event()
            .event_id_max_value(EVENT_ID_MAX)
            .max_notifiers(n)
            .max_listeners(2)
            .max_nodes(n + 2)
            .open_or_create()?;
        Ok(Self {
            state,
            snapshot,
            ready,
            space: space.clone(),
        })
    }
}

/// The world's ports.
pub struct WorldPorts {
    /// Wakes the agents for a new snapshot; counts their answers.
    pub bell: TickBell,
    /// Publishes snapshots.
    pub snapshot: Publisher<ipc::Service, WorldSnapshot, ()>,
    /// Receives agents' states, one subscriber per `state` shard.
    pub state: Vec<Subscriber<ipc::Service, AgentState, ()>>,
    /// Wakes the world when the answers it waits for may all be in ([`TickBell::want`]).
    pub ready: Listener<ipc::Service>,
}

impl WorldPorts {
    /// Creates the world's ports on `services`, with the run's `bell` (create the bell before
    /// the services, so an agent that finds the services finds the bell).
    pub fn new(services: &Services, bell: TickBell) -> Result<Self, Error> {
        Ok(Self {
            bell,
            snapshot: services
                .snapshot
                .publisher_builder()
                .max_loaned_samples(1)
                .create()?,
            state: services
                .state
                .iter()
                .enumerate()
                .map(|(k, f)| match f {
                    Some(f) => Ok(f.subscriber_builder().create()?),
                    None => Err(Error::from(format!("state shard {k} is not open"))),
                })
                .collect::<Result<_, Error>>()?,
            ready: services.ready.listener_builder().create()?,
        })
    }

    /// Publishes a snapshot written in place by `fill` (no 80 KiB copy on the stack). `fill`
    /// gets a zeroed snapshot. Returns the number of subscribers reached.
    pub fn publish(&self, fill: impl FnOnce(&mut WorldSnapshot)) -> Result<usize, Error> {
        let mut sample = self.snapshot.loan_uninit()?;
        let p: *mut WorldSnapshot = sample.payload_mut().as_mut_ptr();
        // SAFETY: the chunk is at least size_of::<WorldSnapshot>() and aligned for it; all-zero
        // bytes are a valid WorldSnapshot (plain integers and floats only), so after the write it
        // is initialised and `fill` may treat it as a normal value.
        let sample = unsafe {
            std::ptr::write_bytes(p, 0, 1);
            fill(&mut *p);
            sample.assume_init()
        };
        Ok(sample.send()?)
    }

    /// Rings the bell after a [`WorldPorts::publish`]: every waiting agent wakes.
    pub fn ring(&self) -> Result<(), Error> {
        self.bell.ring().map(|_| ())
    }
}

/// An agent's ports.
pub struct AgentPorts {
    /// Publishes this robot's state.
    pub state: Publisher<ipc::Service, AgentState, ()>,
    /// Receives snapshots.
    pub snapshot: Subscriber<ipc::Service, WorldSnapshot, ()>,
    /// Tells the world its missing answers may all be in (only the answer that completes them).
    pub ready: Notifier<ipc::Service>,
    /// The run's bell: wait on it for snapshots, count answers on it.
    pub bell: TickBell,
}

impl AgentPorts {
    /// Creates the ports of the agent for robot `robot_id` on `services` (which must hold its
    /// `state` shard, e.g. from [`Services::open_for_robot`]) and opens the run's bell.
    pub fn new(services: &Services, robot_id: u32) -> Result<Self, Error> {
        let shard = state_shard(robot_id);
        let Some(state) = &services.state[shard] else {
            return Err(format!("state shard {shard} of robot {robot_id} is not open").into());
        };
        Ok(Self {
            state: state.publisher_builder().max_loaned_samples(1).create()?,
            snapshot: services.snapshot.subscriber_builder().create()?,
            ready: services
                .ready
                .notifier_builder()
                .default_event_id(EVENT_READY)
                .create()?,
            bell: TickBell::open(&services.space)?,
        })
    }

    /// Publishes `state`, counts it on the bell, and notifies the world when it completes the
    /// answers the world waits for.
    pub fn send(&self, state: &AgentState) -> Result<(), Error> {
        self.state.send_copy(*state)?;
        if self.bell.answered() {
            // A missed-deadline error still delivers; there is no deadline on `ready`.
            self.ready.notify()?;
        }
        Ok(())
    }
}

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
    fds: std::cell::RefCell<std::collections::BTreeMap<u32, PidFd>>,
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
            fds: std::cell::RefCell::new(std::collections::BTreeMap::new()),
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

/// Raises the soft `RLIMIT_NOFILE` to the hard limit; returns the new soft limit.
pub fn raise_fd_limit() -> u64 {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: plain getrlimit/setrlimit on a local struct.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) != 0 {
            return 0;
        }
        lim.rlim_cur = lim.rlim_max;
        libc::setrlimit(libc::RLIMIT_NOFILE, &lim);
        libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim);
    }
    lim.rlim_cur
}

static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

extern "C" fn on_stop_signal(_: libc::c_int) {
    STOP.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// Installs a SIGINT/SIGTERM handler that only sets a flag ([`stop_requested`]). Without
/// `SA_RESTART`, a blocking WaitSet wait returns early, so the process stops promptly and still
/// cleans up its shared memory.
pub fn install_stop_handler() {
    // SAFETY: a zeroed sigaction with a handler that only stores to an atomic.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_stop_signal as *const () as usize;
        sa.sa_flags = 0;
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(libc::SIGINT, &sa, std::ptr::null_mut());
        libc::sigaction(libc::SIGTERM, &sa, std::ptr::null_mut());
    }
}

/// True once SIGINT or SIGTERM arrived (after [`install_stop_handler`]).
pub fn stop_requested() -> bool {
    STOP.load(std::sync::atomic::Ordering::Relaxed)
}

/// Gives the calling process (the world) real-time round-robin scheduling, so hundreds of
/// busy agent processes cannot starve the referee's tick loop of CPU; falls back to a nice
/// value of -10, then to nothing. Returns what was obtained.
pub fn raise_priority() -> &'static str {
    // SAFETY: plain scheduler calls on the calling process with a valid sched_param.
    unsafe {
        let param = libc::sched_param { sched_priority: 10 };
        if libc::sched_setscheduler(0, libc::SCHED_RR, &param) == 0 {
            return "SCHED_RR";
        }
        if libc::setpriority(libc::PRIO_PROCESS, 0, -10) == 0 {
            return "nice -10";
        }
    }
    "default"
}

/// Quiets iceoryx2's console logging to warnings and errors (`IOX2_LOG_LEVEL` overrides).
pub fn quiet_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_ids_are_checked() {
        assert!(RunSpace::new("abc-12").is_ok());
        for bad in ["", "ABC", "a/b", "a_b", &"x".repeat(25)] {
            let e = RunSpace::new(bad).unwrap_err().to_string();
            assert!(e.contains("run id"), "{e}");
        }
        let s = RunSpace::new(&RunSpace::fresh_id()).unwrap();
        assert!(s.prefix().starts_with("dcmrta_"));
        assert!(s.root().starts_with(SHM_BASE));
    }

    #[test]
    fn services_open_and_a_clean_stop_leaves_nothing() {
        quiet_logs();
        let space = RunSpace::new(&format!("t{}", std::process::id())).unwrap();
        {
            let node = space.node("world").unwrap();
            let bell = TickBell::create(&space).unwrap();
            let services = Services::open(&space, &node).unwrap();
            let world = WorldPorts::new(&services, bell).unwrap();
            let agent_node = space.node("agent-0").unwrap();
            let agent_services = Services::open_for_robot(&space, &agent_node, 2).unwrap();
            assert_eq!(agent_services.state.iter().flatten().count(), 1);
            let agent = AgentPorts::new(&agent_services, 2).unwrap();
            assert!(AgentPorts::new(&agent_services, 3).is_err());
            world
                .publish(|s| {
                    s.tick = 7;
                    s.n_bodies = 3;
                })
                .unwrap();
            let got = agent.snapshot.receive().unwrap().expect("snapshot");
            assert_eq!((got.tick, got.n_bodies), (7, 3));
            drop(got);
            let st = AgentState {
                robot_id: 2,
                tick: 7,
                ..AgentState::default()
            };
            agent.send(&st).unwrap();
            let got = world.state[state_shard(2)]
                .receive()
                .unwrap()
                .expect("state");
            assert_eq!(*got.payload(), st);
            assert!(!space.leftovers().is_empty());
        }
        space.remove_all().unwrap();
        assert_eq!(space.leftovers(), Vec::<PathBuf>::new());
    }

    #[test]
    fn states_of_every_shard_reach_the_world() {
        quiet_logs();
        let space = RunSpace::new(&format!("s{}", std::process::id())).unwrap();
        {
            let node = space.node("world").unwrap();
            let bell = TickBell::create(&space).unwrap();
            let services = Services::open(&space, &node).unwrap();
            let world = WorldPorts::new(&services, bell).unwrap();
            assert_eq!(world.state.len(), STATE_SHARDS);
            // Robots 2 and 18 share a shard, robot 3 has another.
            assert_eq!(state_shard(2), state_shard(18));
            assert_ne!(state_shard(2), state_shard(3));
            let mut agents = Vec::new();
            for id in [2u32, 18, 3] {
                let agent_node = space.node(&format!("agent-{id}")).unwrap();
                let agent_services = Services::open_for_robot(&space, &agent_node, id).unwrap();
                let ports = AgentPorts::new(&agent_services, id).unwrap();
                ports
                    .send(&AgentState {
                        robot_id: id,
                        tick: 5,
                        ..AgentState::default()
                    })
                    .unwrap();
                agents.push((agent_node, agent_services, ports));
            }
            let mut got = Vec::new();
            for (k, shard) in world.state.iter().enumerate() {
                while let Some(sample) = shard.receive().unwrap() {
                    assert_eq!(state_shard(sample.robot_id), k, "robot on its own shard");
                    got.push(sample.robot_id);
                }
            }
            got.sort_unstable();
            assert_eq!(got, vec![2, 3, 18]);
        }
        space.remove_all().unwrap();
        assert_eq!(space.leftovers(), Vec::<PathBuf>::new());
    }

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
