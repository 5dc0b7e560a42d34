//! §6 of REPRODUCTION.md: the metrics' definitions.

use crate::run::Outcome;
use sim::metrics::CUSP_MARGIN_S;
use std::fmt::Write as _;

/// §6: how each measure is computed.
pub(super) fn metric_definitions(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "## 6. Metric definitions\n");
    let mc = outcomes
        .first()
        .map(|o| o.job.cfg.metrics)
        .unwrap_or_default();
    let _ = writeln!(
        w,
        "Computed by `sim/src/metrics.rs` and `report/src/` from the trace \
         (one sample per plant tick), with D the reference point and M the axle midpoint.\n\n\
         - **Error** |D − M| at every tick. *Max* and *RMS* over the whole run; **steady-state \
         error** = *steady mean* (and *steady max*) over the last half of the run (oval \
         10–20 s, heart 40–80 s).\n\
         - **Tracking error** = *tracking mean* (and *tracking max*): the steady window without \
         the samples within ±{cusp} s of a cusp of the reference (|ẋ_D| = 0: the heart's \
         t = 0, 20, 40, 60, 80 s; the oval has none, so there it equals the steady figures). \
         **Max near cusps** (`error.cusp_max_m` of `supervisor sim --json`): max |D − M| within \
         ±{cusp} s of every cusp after the start (the heart's t = 20, 40, 60, 80 s; the start's \
         own cusp holds the initial transient).\n\
         - **Saturated fraction**: with a torque limit, the fraction of ticks at which a wheel's \
         torque is at the limit (0 without one). **Torque near / away from the cusps**: the 99th \
         percentile (nearest rank) and the max of |τ| over both wheels within ±{cusp} s of the \
         cusps after the start, and over t > {cusp} s outside those windows.\n\
         - **Reference slower than the slip**: the fraction of ticks with V = |ẋ_D| < |η̇| (η̇ the \
         lateral slip the plant applied at that tick), and around each cusp the interval over \
         which V < |η̇| holds without a break.\n\
         - **Overshoot** per world axis a ∈ {{x, y}}: with e_a = a_D − a and e_a(0) the initial \
         error, 100 · max(0, max over the first half of −sign(e_a(0))·e_a) / |e_a(0)| — how far \
         the error goes past zero to the other side, relative to where it started.\n\
         - **Settling time**: the first time after which |D − M| stays ≤ {} m \
         (`metrics.settle_band_m`) to the end; \"never\" when the last sample is outside.\n\
         - **Oscillation**: *zero crossings* = sign changes of e_x plus those of e_y, with \
         hysteresis {} m (`metrics.crossing_hysteresis_m`), counted after settling or over the \
         last half when the run never settles; *torque TV* = Σ_k (|Δτ_R| + |Δτ_L|) over the run \
         (chattering).\n\
         - **Peak torque** = max |τ| over both wheels; **effort** = ∫ (τ_R² + τ_L²) dt \
         (N²·m²·s).\n\
         - **Peak initial oscillation**: with t_c the first time |e| ≤ 0.1·|e(0)|, the max of \
         |e| over [t_c, t_c + 20 s].\n\
         - **Predicted 2l·sin(α/2)**: mean over the last half of 2·l·sin(|α|/2), α = θ − ψ_D \
         the angle between the robot's heading and the reference tangent (samples with \
         |ẋ_D| ≥ v0): the error M keeps if P sits exactly on D'.\n\
         - **Diverged**: the state became non-finite or |D − M| exceeded {} m \
         (`metrics.divergence_bound_m`); the run stops there.\n",
        mc.settle_band_m,
        mc.crossing_hysteresis_m,
        mc.divergence_bound_m,
        cusp = CUSP_MARGIN_S,
    );
}
