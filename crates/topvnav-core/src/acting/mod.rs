//! Acting (paper, "Local Policy"): the agent's step loop, the local policy that walks the
//! planned path ([`crate::planning`]) to the moving location, and the checks a goal instance
//! must pass before the agent stops.

pub mod agent;
pub mod confirm;
pub mod policy;
