//! The scenario's digest: what every process compares before it takes part in an episode.

use std::path::PathBuf;

use super::Scenario;

impl Scenario {
    /// A 64-bit digest (FNV-1a) of everything that decides the episode: the checked values with
    /// overrides applied, the map's cells, the start cells and the task list. File paths count
    /// by their file name only, so processes started from other folders agree. Every agent
    /// sends it and the world refuses an agent whose digest differs from its own.
    pub fn digest(&self) -> u64 {
        let mut file = self.file.clone();
        for p in [
            &mut file.map.path,
            &mut file.policy.weights,
            &mut file.robots.scen,
            &mut file.tasks.file,
        ] {
            *p = p.file_name().map(PathBuf::from).unwrap_or_default();
        }
        let mut h = Fnv1a::default();
        h.write(
            serde_json::to_string(&file)
                .expect("a scenario file serializes")
                .as_bytes(),
        );
        let m = &self.map;
        h.write_u64(m.width as u64);
        h.write_u64(m.height as u64);
        h.write(&m.cell_size.to_le_bytes());
        for row in 0..m.height {
            for col in 0..m.width {
                h.write(&[m.is_free((col, row)) as u8]);
            }
        }
        for &(c, r) in self.starts.iter().flatten() {
            h.write_u64(c as u64);
            h.write_u64(r as u64);
        }
        for t in self.task_list.iter().flatten() {
            h.write_u64(t.id as u64);
            for v in [t.origin.x, t.origin.y, t.destination.x, t.destination.y] {
                h.write(&v.to_le_bytes());
            }
            h.write(&t.release_s.to_le_bytes());
        }
        h.0
    }
}

/// FNV-1a, 64 bits: a stable digest (the same on every machine and build).
struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.write(&v.to_le_bytes());
    }
}
