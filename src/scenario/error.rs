//! Why an episode could not run: one variant per source, each naming the
//! scenario.

/// Why an episode could not run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The episode names a condition that does not exist.
    #[error("scenario {scenario}: condition: {problem}")]
    Condition {
        /// Scenario name.
        scenario: String,
        /// What is wrong.
        problem: String,
    },
    /// The arm or an environment object (URDF, meshes, base pose) could not
    /// be loaded (`robot.*`, `environment`).
    #[error("scenario {scenario}: robot: {problem}")]
    Robot {
        /// Scenario name.
        scenario: String,
        /// What is wrong.
        problem: String,
    },
    /// The task's goals are wrong (`task.goals`).
    #[error("scenario {scenario}: task: {problem}")]
    Task {
        /// Scenario name.
        scenario: String,
        /// What is wrong.
        problem: String,
    },
    /// A person's motion could not be loaded or placed (`humans`).
    #[error("scenario {scenario}: human: {problem}")]
    Human {
        /// Scenario name.
        scenario: String,
        /// What is wrong.
        problem: String,
    },
    /// The predictor could not be loaded or failed (`predictor.*`).
    #[error("scenario {scenario}: model: {problem}")]
    Model {
        /// Scenario name.
        scenario: String,
        /// What is wrong.
        problem: String,
    },
    /// The planner could not be set up (`planner.*`).
    #[error("scenario {scenario}: planner: {problem}")]
    Planner {
        /// Scenario name.
        scenario: String,
        /// What is wrong.
        problem: String,
    },
    /// The physics world could not be built, or diverged while running.
    #[error("scenario {scenario}: world: {problem}")]
    World {
        /// Scenario name.
        scenario: String,
        /// What is wrong.
        problem: String,
    },
    /// The Rerun recording could not be written.
    #[error("scenario {scenario}: recording: {problem}")]
    Recording {
        /// Scenario name.
        scenario: String,
        /// What is wrong.
        problem: String,
    },
}

/// Which [`RunError`] variant a problem belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// [`RunError::Condition`].
    Condition,
    /// [`RunError::Robot`].
    Robot,
    /// [`RunError::Task`].
    Task,
    /// [`RunError::Human`].
    Human,
    /// [`RunError::Model`].
    Model,
    /// [`RunError::Planner`].
    Planner,
    /// [`RunError::World`].
    World,
    /// [`RunError::Recording`].
    Recording,
}

impl RunError {
    /// The error of `source` in `scenario`.
    pub fn new(source: Source, scenario: &str, problem: impl std::fmt::Display) -> Self {
        let (scenario, problem) = (scenario.to_string(), problem.to_string());
        match source {
            Source::Condition => RunError::Condition { scenario, problem },
            Source::Robot => RunError::Robot { scenario, problem },
            Source::Task => RunError::Task { scenario, problem },
            Source::Human => RunError::Human { scenario, problem },
            Source::Model => RunError::Model { scenario, problem },
            Source::Planner => RunError::Planner { scenario, problem },
            Source::World => RunError::World { scenario, problem },
            Source::Recording => RunError::Recording { scenario, problem },
        }
    }
}

/// `result`'s error as a [`RunError`] of `source` in `scenario`.
pub trait OrRunError<T> {
    /// Maps the error.
    fn or_run_error(self, source: Source, scenario: &str) -> Result<T, RunError>;
}

impl<T, E: std::fmt::Display> OrRunError<T> for Result<T, E> {
    fn or_run_error(self, source: Source, scenario: &str) -> Result<T, RunError> {
        self.map_err(|e| RunError::new(source, scenario, e))
    }
}
