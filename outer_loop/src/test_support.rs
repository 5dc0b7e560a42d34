//! What the laws' unit tests share: a reference at constant velocity and a measurement.

use crate::{Measured, RefSample};

/// D at `p`, moving at the constant velocity `v` (no acceleration).
pub(crate) fn steady(p: [f64; 2], v: [f64; 2]) -> RefSample {
    RefSample { p, v, a: [0.0; 2] }
}

/// M at `pose` with its wheels at `wheel_speed`.
pub(crate) fn at(pose: [f64; 3], wheel_speed: [f64; 2]) -> Measured {
    Measured { pose, wheel_speed }
}
