//! The world's two watchers off the tick path: the [`Janitor`] that removes dead agents'
//! shared-memory resources, and the [`NodeWatch`] that sees agents die by iceoryx2's node
//! monitor.

use std::time::Duration;

use ipc_transport::RunSpace;

/// Removes the shared-memory resources of dead agents off the tick path: a background thread,
/// woken when an agent dies, runs the (O(nodes)) dead-node cleanup at most once per
/// [`Janitor::PERIOD`]. Without it the world would keep every dead agent's connection (and its
/// file descriptors and mappings) until the end of the run.
pub(super) struct Janitor {
    tx: Option<std::sync::mpsc::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Janitor {
    const PERIOD: Duration = Duration::from_secs(2);

    pub(super) fn start(space: RunSpace) -> Self {
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("janitor".into())
            .spawn(move || {
                while rx.recv().is_ok() {
                    std::thread::sleep(Self::PERIOD);
                    while rx.try_recv().is_ok() {}
                    let _ = space.remove_stale();
                }
            })
            .ok();
        Self {
            tx: Some(tx),
            thread,
        }
    }

    pub(super) fn dead_node(&self) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(());
        }
    }
}

impl Drop for Janitor {
    fn drop(&mut self) {
        drop(self.tx.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Watches the run's agent nodes off the tick path ([`RunSpace::dead_agents`], once per
/// [`NodeWatch::PERIOD`]): an agent whose pid means nothing to the world (it reported a pid of
/// another pid namespace, or a false one) still dies in the kernel's eyes, and its robot fails.
pub(super) struct NodeWatch {
    rx: std::sync::mpsc::Receiver<u32>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl NodeWatch {
    const PERIOD: Duration = Duration::from_secs(1);

    pub(super) fn start(space: RunSpace) -> Self {
        let (tx, rx) = std::sync::mpsc::channel::<u32>();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("node-watch".into())
            .spawn(move || {
                while !flag.load(std::sync::atomic::Ordering::Relaxed) {
                    std::thread::sleep(Self::PERIOD);
                    for k in space.dead_agents().unwrap_or_default() {
                        if tx.send(k).is_err() {
                            return;
                        }
                    }
                }
            })
            .ok();
        Self { rx, stop, thread }
    }

    /// The robots whose agent node died since the last call.
    pub(super) fn dead(&self) -> Vec<u32> {
        self.rx.try_iter().collect()
    }
}

impl Drop for NodeWatch {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
