//! A memo of the planner's answers to blind questions, shared by the
//! episodes of one process.
//!
//! A condition blind to the people (`none`, the separation monitor's
//! `reactive`) hands the planner no forecasts, so its plan is a function
//! of the planner (arm, configuration, cell), the warm start, the arm's
//! state and the goal alone. Under `none` every episode of a suite asks the
//! same questions at the same ticks (the arm never reacts, so its path is
//! the same whoever walks by), and `reactive` asks them wherever the
//! separation monitor has held or slowed the arm the same way. The memo
//! answers a question asked bit for bit before with the outcome computed
//! the first time, its timings included (latency figures still measure the
//! planner), so sharing changes no episode; it saves the work.
//!
//! Only planners whose budgets are iteration counts take part: a time
//! budget makes the answer depend on the machine's speed.

use std::hash::{Hash, Hasher};
use std::sync::Mutex;

use super::planner::PlanOutcome;
use super::{Plan, PlanSource, RobotState};
use crate::memo::ExactMemo;

/// What the memo keeps by default: a blind question and its answer take
/// about 4 kB (50 waypoints of a 7-joint arm), so this is some 60,000
/// replans, a suite's `none` and `reactive` many times over.
pub const DEFAULT_CAPACITY_BYTES: usize = 256 << 20;

/// Blind plans already computed, keyed by the exact question.
pub struct PlanMemo {
    /// The planners seen (their full description), by index.
    planners: Mutex<Vec<String>>,
    answers: ExactMemo<Question, PlanOutcome>,
}

impl std::fmt::Debug for PlanMemo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let planners = self.planners.lock().map_or(0, |p| p.len());
        f.debug_struct("PlanMemo")
            .field("planners", &planners)
            .field("answers", &self.answers)
            .finish()
    }
}

impl Default for PlanMemo {
    fn default() -> Self {
        PlanMemo::new(DEFAULT_CAPACITY_BYTES)
    }
}

/// Which planner a question is put to: an index the memo gave its
/// description.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlannerId(usize);

/// A blind question, every number as its bits: the planner, the state, the
/// goal, the protective stop's hold pose and the warm start.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Question(Vec<u64>);

impl Question {
    /// The question `planner` is asked from `state` toward `goal`, with
    /// the hold pose `last_q` and the warm start `previous`.
    pub fn new(
        planner: PlannerId,
        state: &RobotState,
        goal: &[f64],
        last_q: &[f64],
        previous: Option<&Plan>,
    ) -> Self {
        let mut words = vec![planner.0 as u64, state.time.to_bits()];
        // Each list after its length, so that no two questions share words.
        let mut list = |v: &[f64]| {
            words.push(v.len() as u64);
            words.extend(v.iter().map(|x| x.to_bits()));
        };
        list(&state.q);
        list(&state.qd);
        list(goal);
        list(last_q);
        match previous {
            None => words.push(0),
            Some(p) => {
                words.extend([1, source_tag(p.source), p.t0.to_bits(), p.dt.to_bits()]);
                words.push(p.q.len() as u64);
                for row in &p.q {
                    words.push(row.len() as u64);
                    words.extend(row.iter().map(|x| x.to_bits()));
                }
            }
        }
        Question(words)
    }

    fn hash_key(&self) -> u64 {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.hash(&mut h);
        h.finish()
    }
}

fn source_tag(s: PlanSource) -> u64 {
    match s {
        PlanSource::Optimised => 0,
        PlanSource::ProtectiveStop => 1,
        PlanSource::SlowDown => 2,
        PlanSource::ReactiveInflated => 3,
        PlanSource::ConstantVelocityFallback => 4,
    }
}

/// The bytes an entry holds, roughly.
fn entry_bytes(q: &Question, o: &PlanOutcome) -> usize {
    let plan: usize = o.plan.q.iter().map(|r| r.len() * 8 + 24).sum();
    q.0.len() * 8 + plan + 512
}

impl PlanMemo {
    /// An empty memo keeping at most about `capacity_bytes` of answers
    /// (past it, new answers are computed and returned but not kept).
    pub fn new(capacity_bytes: usize) -> Self {
        PlanMemo {
            planners: Mutex::new(Vec::new()),
            answers: ExactMemo::new(capacity_bytes),
        }
    }

    /// The id of the planner `description` describes completely (its arm,
    /// configuration and cell): equal descriptions get the same id.
    pub fn planner_id(&self, description: String) -> Option<PlannerId> {
        let mut planners = self.planners.lock().ok()?;
        let at = match planners.iter().position(|d| *d == description) {
            Some(at) => at,
            None => {
                planners.push(description);
                planners.len() - 1
            }
        };
        Some(PlannerId(at))
    }

    /// The outcome of `question`, if it was asked before.
    pub fn lookup(&self, question: &Question) -> Option<PlanOutcome> {
        self.answers.lookup(question.hash_key(), |q| q == question)
    }

    /// Keeps `outcome` as the answer to `question` (unless the memo is full
    /// or another worker kept it first).
    pub fn keep(&self, question: Question, outcome: &PlanOutcome) {
        let (hash, bytes) = (question.hash_key(), entry_bytes(&question, outcome));
        self.answers.keep(hash, question, outcome.clone(), bytes);
    }

    /// `(hits, misses)` so far.
    pub fn counts(&self) -> (u64, u64) {
        self.answers.counts()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(t: f64) -> RobotState {
        RobotState {
            q: vec![0.1, -0.2],
            qd: vec![0.0, 0.0],
            time: t,
        }
    }

    #[test]
    fn equal_descriptions_share_an_id_and_different_ones_do_not() {
        let memo = PlanMemo::default();
        let a = memo.planner_id("arm A".into()).unwrap();
        let b = memo.planner_id("arm B".into()).unwrap();
        assert_eq!(memo.planner_id("arm A".into()), Some(a));
        assert_ne!(a, b);
    }

    #[test]
    fn a_question_differs_by_any_bit_of_its_inputs() {
        let id = PlannerId(0);
        let base = Question::new(id, &state(0.2), &[1.0, 1.0], &[0.1, -0.2], None);
        assert_eq!(
            base,
            Question::new(id, &state(0.2), &[1.0, 1.0], &[0.1, -0.2], None)
        );
        let mut moved = state(0.2);
        moved.qd[1] = -0.0;
        let plan = Plan {
            t0: 0.0,
            dt: 0.04,
            q: vec![vec![0.1, -0.2]],
            source: PlanSource::Optimised,
        };
        for other in [
            Question::new(PlannerId(1), &state(0.2), &[1.0, 1.0], &[0.1, -0.2], None),
            Question::new(id, &state(0.4), &[1.0, 1.0], &[0.1, -0.2], None),
            Question::new(id, &moved, &[1.0, 1.0], &[0.1, -0.2], None),
            Question::new(id, &state(0.2), &[1.0, 1.5], &[0.1, -0.2], None),
            Question::new(id, &state(0.2), &[1.0, 1.0], &[0.1, -0.2], Some(&plan)),
        ] {
            assert_ne!(base, other);
        }
    }
}
