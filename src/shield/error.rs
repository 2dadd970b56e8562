//! Why a shield could not be built.

/// Errors setting up a shield.
#[derive(Debug, thiserror::Error)]
pub enum ShieldError {
    /// The robot lacks what the braking model needs.
    #[error(
        "{robot}: joint '{joint}' has {what}; the shield's braking model needs finite positive velocity and effort limits in the URDF"
    )]
    Limits {
        /// Robot name.
        robot: String,
        /// Joint name.
        joint: String,
        /// What is missing.
        what: String,
    },
    /// The arm's proxies could not be built.
    #[error("{0}")]
    Robot(String),
    /// The settling split names a joint the arm does not have.
    #[error(
        "{robot}: the settling split (shield.settle_away.joint = {joint}) names joint {joint}, but the arm has {dof} moving joints (0-based indices 0..{dof})"
    )]
    SettleJoint {
        /// Robot name.
        robot: String,
        /// The joint index given.
        joint: usize,
        /// The arm's moving joints.
        dof: usize,
    },
}
