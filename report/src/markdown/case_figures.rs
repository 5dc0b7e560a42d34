//! §2 of REPRODUCTION.md: the figures of the four cases (the paper's Figs. 3–6) with the new
//! controller, and the torque peaks.

use crate::cases::{Variant, PAPER, SCENARIOS, V_CRAB, V_DOB};
use crate::format::{nm, Figures};
use crate::run::{paper, Outcome};
use crate::ReportError;
use msgs::config::{Config, ControllerKind, OuterMode, ScenarioKind};
use sim::plots::{self, Run};
use std::fmt::Write as _;

/// §2: trajectory, error, torque and observer figures of each scenario.
pub(super) fn case_figures(
    w: &mut String,
    outcomes: &[Outcome],
    figs: &mut Figures,
) -> Result<(), ReportError> {
    let _ = writeln!(
        w,
        "## 2. Figures of the four cases (the paper's Figs. 3–6), with the new controller\n"
    );
    let _ = writeln!(
        w,
        "Each figure shows the paper's two controllers and the new one (`crab`) on the same \
         axes; the error figure adds |e| on a log scale, where the millimetres of the new \
         controller can be read beside the centimetres of the others. The observer figures are \
         one per DOB run.\n"
    );
    for sc in SCENARIOS {
        let cases: Vec<(&str, &Outcome)> = PAPER
            .iter()
            .filter(|p| p.scenario == sc)
            .filter_map(|p| paper(outcomes, sc, &p.variant).map(|o| (figure_label(p.variant), o)))
            .collect();
        if cases.is_empty() {
            continue;
        }
        scenario_figures(w, sc, &cases, figs)?;
    }
    let _ = writeln!(
        w,
        "The outer observer's d̂_p estimates the whole unknown part of (22) as seen by the \
         look-ahead law, which includes the inner loop's velocity tracking error h·(v − v_d) \
         besides the slip term d_p drawn dashed; the two agree once the inner loop has \
         converged. In mode `crab` the law regulates P towards the rotated D', so its d̂_p also \
         holds the motion of D' that the rotation causes; the dashed d_p is (22) with M's own \
         error.\n"
    );
    Ok(())
}

/// The legend of a paper case's variant.
fn figure_label(v: Variant) -> &'static str {
    if v == V_DOB {
        "DOB (proposed)"
    } else if v == V_CRAB {
        "DOB crab (new)"
    } else {
        v.label
    }
}

/// §2, one scenario: its cases (legend, run) side by side; one observer figure per DOB run.
fn scenario_figures(
    w: &mut String,
    sc: ScenarioKind,
    cases: &[(&str, &Outcome)],
    figs: &mut Figures,
) -> Result<(), ReportError> {
    let runs: Vec<Run> = cases
        .iter()
        .map(|(label, o)| Run {
            label,
            rows: &o.rows,
        })
        .collect();
    let n = sc.name();
    let f1 = figs.draw(
        &format!("{n}_trajectory.png"),
        &plots::trajectory_figure(
            &format!("{n}: trajectory of M vs the reference D (full SPEC §2 conditions)"),
            &runs,
        ),
    )?;
    let mut err = plots::error_figure(&format!("{n}: tracking error vs time"), &runs);
    if let Some(last) = err.panels.last() {
        let mut log = last.clone();
        log.title = "|e| = |D − M|, log scale".into();
        log.log_y = true;
        err.panels.push(log);
    }
    let f2 = figs.draw(&format!("{n}_error.png"), &err)?;
    let f3 = figs.draw(
        &format!("{n}_torque.png"),
        &plots::torque_figure(&format!("{n}: wheel torques vs time"), &runs),
    )?;
    let _ = writeln!(w, "### {n}\n");
    let _ = writeln!(w, "![{n} trajectory]({f1})\n");
    let _ = writeln!(w, "![{n} error]({f2})\n");
    let _ = writeln!(w, "![{n} torques]({f3})\n");
    for (label, o) in cases {
        if o.job.cfg.controller.kind != ControllerKind::Dob {
            continue;
        }
        let crab = o.job.cfg.controller.outer_mode == OuterMode::Crab;
        let name = if crab {
            format!("{n}_observers_crab.png")
        } else {
            format!("{n}_observers.png")
        };
        let f = figs.draw(
            &name,
            &plots::observer_figure(
                &format!(
                    "{n}, {label}: disturbance estimates vs time (dashed: the true d_p of (22))"
                ),
                &o.d_v,
                &o.d_p,
                Some(&o.d_p_true),
            ),
        )?;
        let _ = writeln!(w, "![{n} observer estimates, {label}]({f})\n");
    }
    Ok(())
}

/// §2, "Torque peaks": measured peaks beside the (19) prediction.
pub(super) fn torque_peaks(w: &mut String, outcomes: &[Outcome], base: &Config) {
    let _ = writeln!(w, "### Torque peaks\n");
    let _ = writeln!(
        w,
        "(19) with L1 = 200 makes the inner loop's torque jump by about M·(L1 + C1)·Δv_d each \
         time the outer loop steps v_d (every {} plant ticks): z_v is held and e_v jumps by \
         −Δv_d. During the initial transient Δv_d is large, so the first 0.1 s carry the largest \
         impulses. Measured peak |τ| in the first 0.1 s beside the prediction computed \
         from the recorded v_d steps, and the peak after the first second:\n",
        base.rates.outer_every()
    );
    let _ = writeln!(
        w,
        "| case | peak τ, t < 0.1 s (N·m) | predicted M(L1+C1)Δv_d, t < 0.1 s (N·m) | peak τ, t ≥ 1 s (N·m) | effort ∫|τ|² dt |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|");
    for p in PAPER {
        let Some(o) = paper(outcomes, p.scenario, &p.variant) else {
            continue;
        };
        let _ = writeln!(
            w,
            "| {} {} | {} | {} | {} | {:.0} |",
            p.scenario.name(),
            p.variant.label,
            nm(o.tau_peak_early_nm),
            if p.variant.controller == ControllerKind::Dob {
                nm(o.impulse_pred_nm)
            } else {
                "—".into()
            },
            nm(o.tau_peak_late_nm),
            o.metrics.effort
        );
    }
    let _ = writeln!(
        w,
        "\nThe SMC's sign switching (k_v = {} rad/s², through M) flips its torque by 2·M·k_v \
         whenever a component of e_v changes sign, and its c_v = {} 1/s linear term amplifies \
         every v_d step; its torque is a chattering band (total variation in Table 1). A \
         torque limit is an honest way to run either law on real motors; its effect is the \
         `torque_limit` sweep in §4.\n",
        base.controller.smc.k_v, base.controller.smc.c_v
    );
}
