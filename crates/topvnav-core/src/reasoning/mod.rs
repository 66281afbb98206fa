//! Reasoning (paper, "Potential Target Driven"): the questions a reasoner answers, PTD's
//! fusion into a value map, the decision seam between the agent and who decides, and
//! TopV-Nav's decision that ties them together.

pub mod decision;
pub mod ptd;
pub mod reasoner;
pub mod topv;
