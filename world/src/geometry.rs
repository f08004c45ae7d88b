//! Ray casting and line of sight against boxes and robot bodies, with a spatial grid so that
//! cost grows linearly with the number of robots.
//!
//! OWNER: world-sensors helper.
