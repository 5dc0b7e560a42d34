//! §7 of REPRODUCTION.md: the corrections to the paper and our own deviations.

use crate::cases::{EXTRA_SMC_SLOW_INNER, SCENARIOS};
use crate::format::status;
use crate::run::{extra, Outcome};
use msgs::config::Config;
use std::fmt::Write as _;

/// §7, first part: the paper's printing errors and how they are corrected.
pub(super) fn corrections(w: &mut String) {
    let _ = writeln!(w, "## 7. Corrections to the paper and our own deviations\n");
    let _ = writeln!(
        w,
        "Printing errors of the paper, corrected (SPEC §7):\n\n\
         1. m11 is printed with `a r²/(4b²)`; it must be `a² r²/(4b²)` (units, and symmetry with \
         m12).\n\
         2. (26) is printed as `v2 = −h⁻¹C2 e_p + h⁻¹ d̂_p`, which substituted into (25) gives \
         `ė_p = −C2 e_p + d̂_p + d_p` and does not cancel d_p; the proof of Theorem 2 needs \
         `v2 = −h⁻¹(C2 e_p + d̂_p)`, which we use.\n\
         3. (28) leaves v1 = −h⁻¹T ẋ_D singular on track (det h = −r² e_p1/(2b)) and its second \
         branch maps position errors straight onto wheel speeds (not dimensionally \
         consistent); replaced by the `lookahead` mode (the paper's cases: regulate P = M + l·u_θ towards \
         D' = D + l·ẋ_D/max(|ẋ_D|, v0)) and the `switch` mode (|e_p1| < γ replaced by \
         sign(e_p1)·γ inside h).\n\
         4. (35) prints the last term of y_D as `cos(πt/20)`; the heart curve needs \
         `cos(4πt/20)`.\n\
         5. The paper gives continuous-time laws only. Both observers are discretised with the \
         discrete gain `K = (1 − e^{{−LΔt}})/Δt` in place of L wherever L multiplies e (SPEC §3, \
         `msgs/src/observer.rs`), so that the estimation-error pole is `e^{{−LΔt}}` ∈ (0, 1) at \
         every step length; integrating `ż = −L z + u` exactly is not enough, because the L·e \
         feed-through of a sampled e leaves the pole at `1 − LΔt` (forward Euler: −0.2 for L2 \
         = 300 at 250 Hz, unstable beyond 6.7 ms). Every law steps with the interval actually \
         elapsed between the samples it uses (SPEC §4 \"Time\"). The loop rates are parameters \
         whose effect is measured (§5.6).\n\
         6. The SMC baseline's equations are not given (the paper cites its reference [18]); \
         ours is below.\n\n\
         Our own choices, each a deviation from or an addition to the paper:\n"
    );
}

/// §7, second part: our own choices, with the parameters of the base configuration.
pub(super) fn own_choices(w: &mut String, outcomes: &[Outcome], base: &Config) {
    let slow: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| extra(outcomes, *sc, EXTRA_SMC_SLOW_INNER))
        .map(|o| format!("{}: {}", o.job.cfg.scenario.path.as_str(), status(o)))
        .collect();
    let c = &base.controller;
    let _ = writeln!(
        w,
        "- **SMC law** (`inner_loop/src/velocity.rs`, `outer_loop/src/lib.rs`): the conventional \
         two-loop law with Gao & Hung's exponential reaching term, \
         `v = −h⁻¹(T ẋ_D' + c_p e_P + k_p sw(e_P))` and `τ = B e_v − M(c_v e_v + k_v sw(e_v))`, \
         with the same look-ahead geometry as the DOB law, sw = sign (default, chattering like \
         the paper's baseline) or a boundary-layer saturation. Gains c_p = {} 1/s (as C2), \
         k_p = {} m/s, k_v = {} rad/s², and **c_v = {} 1/s, a fast inner loop**. With c_v = 2 \
         (= C1, the DOB's linear rate) the extra case of §3 gives: {}. The DOB cancels d_v \
         with its estimate; the SMC's switching term only bounds it, and with a slow linear \
         part the inner velocity error it leaves is too large for the outer loop.\n\
         - **Look-ahead h floor** (`controller.h_floor_m` = {} m): in lookahead mode |e_p1| \
         inside h is kept ≥ h_floor (sign kept), a guard for transients where P runs more than \
         l − h_floor ahead of D'; inactive near convergence where e_p1 → l.\n\
         - **Reference advance fade** `max(|ẋ_D|, v0)` with v0 = {} m/s \
         (`controller.advance_min_speed_mps`), so the advance fades out at the heart's cusp \
         instead of flipping.\n\
         - **Observer discretisation with the gain K** (item 5), the observer initialised so \
         that d̂ starts at 0, fed the applied (saturated) torque when a torque limit is set, and \
         warm-restarted after a realtime gap (it keeps d̂ and starts its differences again).\n\
         - **Position observer fed the achieved wheel speeds** (SPEC §4): the drift of (27) over \
         a step is T ẋ_D' + h·v with v the wheel speeds measured at its end, not the command \
         v1 + v2, so the observer does not read the velocity loop's lag as a disturbance and \
         wind up (a 250 ms stall of the position loop diverged with the command-fed form).\n\
         - **Outer mode `crab`** (beyond the paper, SPEC §4; `outer_loop/src/crab.rs`): the \
         advance of D' is rotated by a crab angle α̂ estimated from successive measured poses \
         (M's body-frame velocity low-passed with τ = {} s, clipped to ±{} rad, held below \
         {} m/s, the rotation faded in up to {} m/s), never from the observer's d̂_p2; the robot \
         reverses through the heart's cusps instead of turning round on the spot, and, with the \
         reference at full speed, where α̂ passes ±{} rad (the oval's ±90° points, where the \
         lateral slip is as fast as the path) it reverses its drive direction too, following the \
         smooth branch of the crab angle instead of the kink that turning back in forward drive \
         takes; d̂_p2 is shifted by the −ω_s·e_p1 change that the reversal itself makes (ω_s \
         the slip's yaw rate, poses minus wheels). The rotation uses α̂ + τ·ᾱ̇, ᾱ̇ α̂'s rate \
         low-passed over {} s, which cancels the filter's lag τ·α̇ where α turns steadily (the \
         oval: α̇ = 1 rad/s, a lag of τ·α̇·l ≈ 6 mm without it). Where the drive direction changes \
         at a stop of the reference, D' starts where P now is and eases back with the time \
         constant {} s (bumpless, instead of a 2l jump of e_P through the singularity of h). \
         The rotation is applied on track only: it fades in smoothly over {} s once the \
         law's error |e_P| is below l and |α̂| below {} rad, and out while |e_P| is above 2l, \
         where the law is `lookahead`'s. \
         The drive direction chosen when the reference starts from a stop reverses only for \
         a reference more than {:.0}° from the direction in force \
         (`controller.crab.reverse_angle_rad`; the heart's start leaves at 90° to the heading).\n\
         - **Torque limit** (beyond the paper; every mode, `robot.torque_limit_nm`): the \
         velocity loop limits the yaw torque (τR − τL)/2 first and the common torque within \
         what is left, so a saturated wheel does not cost the yaw control; the position loop \
         (i) scales v_d down, both wheels alike, where the torque B v + C η̇ of (2) needed just \
         to hold it, at most |ω|·(K_B max|v_d| + K_C|η̂|) with ω the yaw rate v_d gives plus \
         the slip's, measured from the poses, would exceed the share {} of the limit \
         (`controller.hold_share`, `outer_loop/src/governor.rs`); (ii) rate-limits v_d to the \
         share {} of the wheel acceleration the limit can give (`controller.accel_share`), \
         scaling the change as a whole so that it keeps its direction; (iii) in the DOB law, \
         takes (26)'s C2·e_P on e_P clipped to {} m (`controller.approach_error_m`), so that \
         far off track it asks for an approach, not a yaw rate of C2·|e_P|/l.\n\
         - **Lockstep schedule**: plant tick {} ms with RK4 ({} substep(s)), inner loop every \
         {} tick(s), outer loop every {} ticks ({} Hz); the slip and disturbance are evaluated \
         at the RK4 stage times.\n",
        c.smc.c_p,
        c.smc.k_p,
        c.smc.k_v,
        c.smc.c_v,
        if slow.is_empty() {
            "not run".to_string()
        } else {
            slow.join("; ")
        },
        c.h_floor_m,
        c.advance_min_speed_mps,
        c.crab.tau_s,
        c.crab.max_angle_rad,
        c.crab.min_speed_mps,
        c.crab.full_speed_mps,
        c.crab.flip_angle_rad,
        c.crab.lead_filter_s,
        c.crab.flip_blend_s,
        c.crab.fade_s,
        c.crab.fade_in_angle_rad,
        c.crab.reverse_angle_rad.to_degrees(),
        c.hold_share,
        c.accel_share,
        c.approach_error_m,
        1000.0 * base.rates.plant_dt(),
        base.plant.substeps,
        base.rates.inner_every(),
        base.rates.outer_every(),
        base.rates.outer_hz,
    );
}
