//! Hash maps and sets keyed by cell or robot ids (`u32`), with a one-multiply hasher instead of
//! SipHash: the protocol builds several per robot and tick, and its keys are not chosen by an
//! adversary (they are map cells and robot ids the world admitted).

use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// Fibonacci hashing of one `u32` key.
#[derive(Clone, Copy, Debug, Default)]
pub struct IdHasher(u64);

impl Hasher for IdHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ b as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        }
    }

    fn write_u32(&mut self, n: u32) {
        self.0 = (self.0 ^ n as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }

    fn write_usize(&mut self, n: usize) {
        self.0 = (self.0 ^ n as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

/// A map from cell or robot ids.
pub type IdMap<V> = HashMap<u32, V, BuildHasherDefault<IdHasher>>;
/// A set of cell or robot ids.
pub type IdSet = HashSet<u32, BuildHasherDefault<IdHasher>>;

/// A set of cell ids as one bit per cell, grown as needed: the cells a step must not enter,
/// built once per tick from every body of the snapshot, where a hash set cost one insertion
/// per body.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CellSet {
    bits: Vec<u64>,
}

impl CellSet {
    /// Whether `cell` is in the set.
    pub fn contains(&self, cell: &u32) -> bool {
        let c = *cell as usize;
        self.bits
            .get(c / 64)
            .is_some_and(|w| w >> (c % 64) & 1 == 1)
    }

    /// Adds `cell`.
    pub fn insert(&mut self, cell: u32) {
        let c = cell as usize;
        if c / 64 >= self.bits.len() {
            self.bits.resize(c / 64 + 1, 0);
        }
        self.bits[c / 64] |= 1 << (c % 64);
    }

    /// Empties the set, keeping its memory.
    pub fn clear(&mut self) {
        self.bits.fill(0);
    }
}

impl FromIterator<u32> for CellSet {
    fn from_iter<I: IntoIterator<Item = u32>>(iter: I) -> Self {
        let mut s = Self::default();
        for c in iter {
            s.insert(c);
        }
        s
    }
}

impl Extend<u32> for CellSet {
    fn extend<I: IntoIterator<Item = u32>>(&mut self, iter: I) {
        for c in iter {
            self.insert(c);
        }
    }
}
