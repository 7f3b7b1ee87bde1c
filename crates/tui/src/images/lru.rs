//! A least-recently-used map bounded by the bytes of its values (decoded sources on the
//! workers, encoded images and depth in the app).

use std::collections::HashMap;
use std::hash::Hash;

/// A least-recently-used map bounded by the bytes of its values.
#[derive(Debug)]
pub struct ByteLru<K, V> {
    map: HashMap<K, (V, usize, u64)>,
    bytes: usize,
    limit: usize,
    clock: u64,
}

impl<K: Hash + Eq + Clone, V: Clone> ByteLru<K, V> {
    /// An empty cache holding at most `limit` bytes.
    pub fn new(limit: usize) -> Self {
        ByteLru {
            map: HashMap::new(),
            bytes: 0,
            limit,
            clock: 0,
        }
    }

    /// The value for `k`, marking it recently used.
    pub fn get(&mut self, k: &K) -> Option<V> {
        self.clock += 1;
        let clock = self.clock;
        self.map.get_mut(k).map(|e| {
            e.2 = clock;
            e.0.clone()
        })
    }

    /// The value for `k` without touching its age.
    pub fn peek(&self, k: &K) -> Option<&V> {
        self.map.get(k).map(|e| &e.0)
    }

    /// Inserts, evicting the least recently used entries beyond the limit.
    pub fn put(&mut self, k: K, v: V, bytes: usize) {
        self.clock += 1;
        if let Some(old) = self.map.insert(k, (v, bytes, self.clock)) {
            self.bytes -= old.1;
        }
        self.bytes += bytes;
        while self.bytes > self.limit && self.map.len() > 1 {
            // Entries number in the hundreds at most: a scan is cheaper than a linked list.
            let oldest = self
                .map
                .iter()
                .min_by_key(|(_, e)| e.2)
                .map(|(k, _)| k.clone())
                .expect("non-empty");
            if let Some(e) = self.map.remove(&oldest) {
                self.bytes -= e.1;
            }
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.bytes
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.map.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lru_evicts_the_oldest_beyond_the_byte_limit() {
        let mut c = ByteLru::new(10);
        c.put(1, "a", 4);
        c.put(2, "b", 4);
        assert_eq!(c.get(&1), Some("a"));
        c.put(3, "c", 4);
        assert_eq!(c.peek(&2), None, "2 was the least recently used");
        assert_eq!(c.peek(&1), Some(&"a"));
        assert_eq!(c.bytes(), 8);
        assert_eq!(c.len(), 2);
    }
}
