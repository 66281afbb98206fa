//! Visual prompting (paper, "Adaptive Visual Prompt Generation" and "Dynamic Map
//! Scaling"): the key-area markers, the AVPG map image drawn on a canvas, and DMS's zoom.

pub mod avpg;
pub mod canvas;
pub mod dms;
pub mod key_area;
