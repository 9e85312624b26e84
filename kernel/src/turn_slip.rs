//! How often an in-place turn of the reference's foot-bot falls short.
//!
//! The reference's physics engine (ARGoS dynamics2d: each robot's body is
//! dragged by velocity constraints, solved over 10 sub-steps per control
//! step) does not always turn a body by exactly what its wheels were told:
//! measured on 26,500 turns of 27 reference runs (both arenas, both
//! policies, camera 0.5 m; the harness's turn log, docs/model.md section 4)
//! the body ends a turn 0.6 degrees short now and then, and otherwise
//! within 0.06 degrees of the command. Which turns fall short depends on
//! what the controller does, and on the fraction `f` of a control step the
//! turn's last step takes:
//!
//! | turn | measured | modelled |
//! | --- | --- | --- |
//! | a random-walk turn (Search) | 40 of 11,060 short | never |
//! | a side-step's turn, one step, f in [0.15, 0.5) | 281 of 298 | 0.95 |
//! | a side-step's turn, 2 to 5 steps, f in [0.15, 0.5) | about half | 0.5 |
//! | any other side-step's turn | about 3 % | 0.03 |
//! | a turn toward the goal (ends on whole steps, then steers) | 4,139 of 8,609 | 0.48 |
//!
//! It matters because the reference's free-heading rule lands a turning
//! robot exactly on the edge of what its sensors allow: with exact turns a
//! robot wedged between two standing robots can rock between two headings
//! for minutes, with the slip it creeps out (ablation in docs/model.md).

use crate::world::AfterTurn;

/// The chance that a turn of `steps` control steps (real-valued: the last
/// step may be partial), followed by `then`, falls short.
pub fn probability(then: AfterTurn, steps: f64) -> f64 {
    let n = (steps - 1e-9).ceil().max(1.0);
    let f = steps - (n - 1.0);
    match then {
        AfterTurn::Walk => 0.0,
        AfterTurn::SideStep if (0.15..0.5).contains(&f) => {
            if n <= 1.0 {
                0.95
            } else if n <= 5.0 {
                0.5
            } else {
                0.03
            }
        }
        AfterTurn::SideStep => 0.03,
        AfterTurn::Goal | AfterTurn::Dash => 0.48,
    }
}
