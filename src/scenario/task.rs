//! The task's bookkeeping: which goal the arm is heading for, the dwell at
//! each goal, and when the task was done.

/// Reach a goal, dwell there, move on to the next; the task is done after
/// `cycles` passes over the goals.
pub struct TaskTracker {
    goals: Vec<Vec<f64>>,
    tolerance: f64,
    dwell: f64,
    index: usize,
    reached: usize,
    required: usize,
    dwell_until: Option<f64>,
    done_at: Option<f64>,
}

impl TaskTracker {
    /// A task over joint-space `goals` (at least one; the arm starts at the
    /// first and heads for the second), reached within `tolerance` rad
    /// (Euclidean), with `dwell` s at each, `cycles` times over.
    pub fn new(goals: Vec<Vec<f64>>, tolerance: f64, dwell: f64, cycles: usize) -> Self {
        let required = cycles * goals.len();
        TaskTracker {
            index: 1 % goals.len(),
            goals,
            tolerance,
            dwell,
            reached: 0,
            required,
            dwell_until: None,
            done_at: None,
        }
    }

    /// Updates the bookkeeping with the arm at `q` at time `now`.
    pub fn update(&mut self, q: &[f64], now: f64) {
        let at_goal = joint_distance(q, &self.goals[self.index]) < self.tolerance;
        match self.dwell_until {
            None if at_goal => self.dwell_until = Some(now + self.dwell),
            Some(until) if now >= until => {
                self.reached += 1;
                if self.reached == self.required {
                    self.done_at = Some(now);
                }
                self.index = (self.index + 1) % self.goals.len();
                self.dwell_until = None;
            }
            _ => {}
        }
    }

    /// Where the planner should head with the arm at `q`: the current goal,
    /// or `q` itself once the task is done.
    pub fn target(&self, q: &[f64]) -> Vec<f64> {
        match self.done_at {
            Some(_) => q.to_vec(),
            None => self.goals[self.index].clone(),
        }
    }

    /// The goal the arm heads for (its index in the task's goals), or
    /// `None` once the task is done.
    pub fn current(&self) -> Option<usize> {
        self.done_at.is_none().then_some(self.index)
    }

    /// How far `q` is from the current goal, rad (Euclidean over the
    /// joints, the reach test's measure); `None` once the task is done.
    pub fn distance_to_goal(&self, q: &[f64]) -> Option<f64> {
        self.current().map(|i| joint_distance(q, &self.goals[i]))
    }

    /// The tolerance a goal is reached within, rad.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Whether the arm is dwelling at the current goal.
    pub fn dwelling(&self) -> bool {
        self.dwell_until.is_some()
    }

    /// Goals reached so far.
    pub fn reached(&self) -> usize {
        self.reached
    }

    /// Goals the task needs.
    pub fn required(&self) -> usize {
        self.required
    }

    /// When the last required goal was left, if it was.
    pub fn done_at(&self) -> Option<f64> {
        self.done_at
    }
}

/// Euclidean distance between two joint configurations, rad.
fn joint_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}
