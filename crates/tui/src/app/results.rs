//! Results of the image workers, kept in the app's byte-bounded caches.

use super::App;
use crate::images::WorkResult;

impl App {
    /// Keeps a worker's result; redraws when it is for what is on screen.
    pub(super) fn receive(&mut self, r: WorkResult) {
        match r {
            WorkResult::Image(key, r) => {
                self.pending.remove(&key);
                let bytes = r.as_ref().map_or(256, |x| x.bytes);
                if self.visible.contains(&key) {
                    self.dirty = true;
                }
                self.rendered.put(key, r, bytes);
            }
            WorkResult::Depth(id, key, r) => {
                self.pending_depth.remove(&(id, key));
                let bytes = r.as_ref().map_or(256, |d| d.bytes());
                if self.episode().map(|e| e.id) == Some(id) && self.key() == key {
                    self.dirty = true;
                }
                self.depth_info.put((id, key), r, bytes);
            }
        }
    }
}
