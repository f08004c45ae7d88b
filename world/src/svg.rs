//! An SVG picture of the world at one tick.
//!
//! OWNER: world-sim helper.
