//! A bounded, thread-safe memo of exact answers: the mechanism behind the
//! prediction memo ([`crate::predict::memo`]) and the plan memo
//! ([`crate::plan::memo`]). Each says what a question is and how to hash it;
//! this keeps the answers, finds one only for an equal question, counts the
//! hits and misses, and stops keeping once its byte budget is spent.

use std::collections::HashMap;
use std::sync::Mutex;

/// Answers `V` to questions `K`, found by a caller's hash and an exact test.
pub struct ExactMemo<K, V> {
    capacity_bytes: usize,
    state: Mutex<State<K, V>>,
}

struct State<K, V> {
    /// Entries by the hash of their question; a bucket holds the rare collisions.
    entries: HashMap<u64, Vec<(K, V)>>,
    bytes: usize,
    hits: u64,
    misses: u64,
}

impl<K, V> std::fmt::Debug for ExactMemo<K, V> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (hits, misses) = self.counts();
        f.debug_struct("ExactMemo")
            .field("capacity_bytes", &self.capacity_bytes)
            .field("hits", &hits)
            .field("misses", &misses)
            .finish()
    }
}

impl<K, V> ExactMemo<K, V> {
    /// An empty memo keeping at most about `capacity_bytes` of answers
    /// (past it, answers are still counted but not kept).
    pub fn new(capacity_bytes: usize) -> Self {
        ExactMemo {
            capacity_bytes,
            state: Mutex::new(State {
                entries: HashMap::new(),
                bytes: 0,
                hits: 0,
                misses: 0,
            }),
        }
    }

    /// `(hits, misses)` so far.
    pub fn counts(&self) -> (u64, u64) {
        self.state
            .lock()
            .map(|s| (s.hits, s.misses))
            .unwrap_or((0, 0))
    }
}

impl<K: PartialEq, V: Clone> ExactMemo<K, V> {
    /// The answer kept under `hash` whose question `is_it` accepts, if any.
    pub fn lookup(&self, hash: u64, is_it: impl Fn(&K) -> bool) -> Option<V> {
        let mut state = self.state.lock().ok()?;
        let found = state
            .entries
            .get(&hash)?
            .iter()
            .find(|(k, _)| is_it(k))
            .map(|(_, v)| v.clone())?;
        state.hits += 1;
        Some(found)
    }

    /// Counts a computed answer as a miss and keeps it under `hash`, as
    /// `bytes` of the budget, unless the memo is full or holds the question
    /// already (another worker computed it too).
    pub fn keep(&self, hash: u64, question: K, answer: V, bytes: usize) {
        let Ok(mut state) = self.state.lock() else {
            return;
        };
        state.misses += 1;
        if state.bytes + bytes > self.capacity_bytes {
            return;
        }
        let bucket = state.entries.entry(hash).or_default();
        if bucket.iter().any(|(k, _)| *k == question) {
            return;
        }
        bucket.push((question, answer));
        state.bytes += bytes;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_answer_is_found_only_for_its_question_and_a_full_memo_keeps_nothing() {
        let memo: ExactMemo<&str, u32> = ExactMemo::new(10);
        assert_eq!(memo.lookup(1, |k| *k == "a"), None);
        memo.keep(1, "a", 7, 6);
        // A colliding hash holds both; each finds only its own.
        memo.keep(1, "b", 8, 4);
        assert_eq!(memo.lookup(1, |k| *k == "a"), Some(7));
        assert_eq!(memo.lookup(1, |k| *k == "b"), Some(8));
        assert_eq!(memo.lookup(2, |k| *k == "a"), None);
        // The budget is spent: counted, not kept.
        memo.keep(3, "c", 9, 1);
        assert_eq!(memo.lookup(3, |k| *k == "c"), None);
        assert_eq!(memo.counts(), (2, 3));
    }
}
