//! REPRODUCTION.md and its figures: [`write_report`], one function per section.
//!
//! Theory of operation. Every section reads the outcomes (looked up by the ids of
//! [`super::cases`]) and writes its markdown into one string; the figures are drawn as the
//! sections that show them are written, so a figure exists exactly when the markdown links it.
//! Writing into a `String` cannot fail (`fmt::Write` for `String` is infallible), so the
//! `writeln!` results are discarded; only drawing and the final file write can fail.

use super::cases::{
    value_text, Group, Measure, Sweep, Variant, EXTRA_SMC_SLOW_INNER, PAPER, SCENARIOS, SWEEPS,
    V_CRAB, V_DOB, V_SMC,
};
use super::findings::{findings, sweep_findings};
use super::run::{extra, paper, sweep_points, Curve, Outcome};
use super::ReportError;
use crate::metrics::CUSP_MARGIN_S;
use crate::plots::{self, Figure, Run, SweepCurve};
use msgs::config::{Config, ControllerKind, OuterMode, ScenarioKind, Switching};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What the report produced.
#[derive(Debug, Clone)]
pub struct ReportFiles {
    /// DIR/REPRODUCTION.md.
    pub markdown: PathBuf,
    /// DIR/figures/*.png.
    pub figures: Vec<PathBuf>,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The figures directory and the figures drawn into it so far.
pub(super) struct Figures {
    dir: PathBuf,
    drawn: Vec<PathBuf>,
}

impl Figures {
    /// Creates `dir`.
    fn new(dir: PathBuf) -> Result<Self, ReportError> {
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        Ok(Figures {
            dir,
            drawn: Vec::new(),
        })
    }

    /// Draws `fig` as `name` and returns its path relative to the report (`figures/<name>`).
    pub(super) fn draw(&mut self, name: &str, fig: &Figure) -> Result<String, ReportError> {
        let p = self.dir.join(name);
        plots::draw(&p, fig)?;
        self.drawn.push(p);
        Ok(format!("figures/{name}"))
    }
}

/// A length in m: 4 decimals, scientific below 1 mm, "n/a" when not finite.
pub(super) fn m4(v: f64) -> String {
    if !v.is_finite() {
        "n/a".into()
    } else if v != 0.0 && v.abs() < 1e-3 {
        format!("{v:.2e}")
    } else {
        format!("{v:.4}")
    }
}

/// A torque in N·m: one decimal below 1000.
pub(super) fn nm(v: f64) -> String {
    if v >= 1000.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

/// "finished" or the time of divergence, in bold.
pub(super) fn status(o: &Outcome) -> String {
    match o.diverged_t {
        Some(t) => format!("**diverged at t = {t:.2} s**"),
        None => "finished".into(),
    }
}

/// Draws every figure into `dir/figures` and writes `dir/REPRODUCTION.md`.
pub fn write_report(
    dir: &Path,
    outcomes: &[Outcome],
    command: &str,
    wall_s: f64,
    quick: bool,
) -> Result<ReportFiles, ReportError> {
    let mut figs = Figures::new(dir.join("figures"))?;
    let Some(base) = paper(outcomes, ScenarioKind::Oval, &V_DOB).map(|o| &o.job.cfg) else {
        return Err(ReportError::Missing("paper/oval/dob".into()));
    };
    let mut md = String::new();
    let w = &mut md;
    header(w, outcomes.len(), command, wall_s, quick);
    table_1(w, outcomes, base);
    paper_text_numbers(w, outcomes);
    case_figures(w, outcomes, &mut figs)?;
    torque_peaks(w, outcomes, base);
    extras(w, outcomes);
    sweeps(w, outcomes, &mut figs)?;
    findings(w, outcomes, &mut figs, quick)?;
    metric_definitions(w, outcomes);
    corrections(w);
    own_choices(w, outcomes, base);
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let markdown = dir.join("REPRODUCTION.md");
    std::fs::write(&markdown, md).map_err(io_err(&markdown))?;
    Ok(ReportFiles {
        markdown,
        figures: figs.drawn,
    })
}

/// The last section: the path suite of `supervisor suite` (`summary`), its table at every
/// limit, as Markdown to append to REPRODUCTION.md.
pub fn suite_section(summary: &crate::suite::Summary) -> String {
    let body = summary.markdown();
    let body = body
        .strip_prefix("# Path suite\n")
        .unwrap_or(&body)
        .trim_start();
    format!(
        "\n## 8. Beyond the paper: the path suite\n\nThe default law `slip` beside the paper family's \
         `crab` and `lookahead` on {} paths (SPEC §8 decides which count at each limit), run by \
         `supervisor report` exactly as `supervisor suite --controller {}` runs them (the p99 \
         compute column is measured, so it varies from run to run; everything else is \
         deterministic).\n\n{body}",
        crate::suite::PATHS.len(),
        summary.plan.controllers.join(",")
    )
}

/// Title, how the file was made, the source.
fn header(w: &mut String, runs: usize, command: &str, wall_s: f64, quick: bool) {
    let _ = writeln!(w, "# Reproduction report\n");
    let _ = writeln!(
        w,
        "Generated by `{command}` ({} simulations, {:.1} s wall clock on this machine{}). \
         Do not edit by hand: every number, table and figure below comes from the runs that \
         command performs (the module `supervisor/src/report/`); run it at the repository \
         root to regenerate this file and `figures/`.\n",
        runs,
        wall_s,
        if quick {
            "; `--quick` mode: sweeps thinned"
        } else {
            ""
        }
    );
    let _ = writeln!(
        w,
        "Source: Vu, Ong, Trinh, Pham, *Robust adaptive controller for wheel mobile robot with \
         disturbances and wheel slips*. The model, laws and scenarios are those of SPEC.md \
         (§1–§6), the paper with its printing errors corrected (listed below). All runs use the \
         configuration given to the command (default: the embedded `config/oval.toml`), with \
         only the keys named in each table changed; every case starts from the paper's outer \
         mode, `controller.outer_mode = lookahead`, without the cusp planner (`PAPER_BASE` in \
         `report/cases.rs`). Beside the paper's two controllers the report runs a third, not in \
         the paper: the DOB with `controller.outer_mode = crab` (SPEC §4, \"beyond the \
         paper\"; §5.7 measures it against its targets), under a torque limit also with the \
         cusp planner (`controller.cusp.enabled = true`, §5.7). The stack's default law is \
         now `slip` (docs/CONTROLLERS.md); the last section puts it beside `crab` and \
         `lookahead` on the path suite, on paths beyond the paper's two.\n"
    );
}

/// §1: the conditions, then Table 1 of the paper beside our measurements.
fn table_1(w: &mut String, outcomes: &[Outcome], base: &Config) {
    let _ = writeln!(w, "## 1. The paper's Table 1 beside our measurements\n");
    conditions(w, base);
    let _ = writeln!(
        w,
        "The proposed controller is the paper's as corrected (SPEC §4 `lookahead`); the third \
         row of each scenario is the new controller (SPEC §4 `crab`, beyond the paper: the \
         paper has no entry for it). *Tracking* is the steady window without ±{CUSP_MARGIN_S} s \
         around every cusp of the reference (the heart's t = 0, 20, 40, 60, 80 s; the oval has \
         none, so there it equals the steady figures); definitions in §6.\n"
    );
    let _ = writeln!(
        w,
        "| scenario | controller | paper: steady-state error (m) | ours: steady mean / max (m) | \
         ours: tracking mean / max (m) | paper: overshoot (%) | ours: overshoot x / y (%) | \
         paper: oscillation | ours: zero crossings / torque TV (N·m) | ours: max / RMS error \
         (m) | ours: settling (s) | ours: peak torque (N·m) | status |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for p in PAPER {
        let Some(o) = paper(outcomes, p.scenario, &p.variant) else {
            continue;
        };
        let m = &o.metrics;
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} / {} | {} / {} | {} | {:.1} / {:.1} | {} | {} / {:.0} | {} / {} | {} | {} | {} |",
            p.scenario.name(),
            p.label,
            p.steady_error,
            m4(m.error.steady_mean_m),
            m4(m.error.steady_max_m),
            m4(m.error.tracking_mean_m),
            m4(m.error.tracking_max_m),
            p.overshoot,
            m.overshoot_pct.x,
            m.overshoot_pct.y,
            p.oscillation,
            m.oscillation.zero_crossings,
            m.oscillation.torque_total_variation,
            m4(m.error.max_m),
            m4(m.error.rms_m),
            m.settling_s.map(|t| format!("{t:.2}")).unwrap_or_else(|| "never".into()),
            nm(m.torque_peak_nm),
            status(o),
        );
    }
    let _ = writeln!(w);
}

/// §1, the conditions of every run: the base configuration's scales, gains, mode and rates.
fn conditions(w: &mut String, base: &Config) {
    let (d, s) = (&base.controller.dob, &base.controller.smc);
    let _ = writeln!(
        w,
        "Both scenarios with slip × {}, input disturbance × {}, plant masses and inertias × \
         (1 + {}) (SPEC §2 is 1, 1, 0.2), gains C1 = {}, L1 = {}, C2 = {}, L2 = {}; SMC \
         c_p = {}, c_v = {}, k_p = {}, k_v = {}, {} switching; outer mode {}, look-ahead l = {} m, \
         rates plant/inner/outer = {}/{}/{} Hz.\n",
        base.plant.slip_scale,
        base.plant.disturbance_scale,
        base.plant.uncertainty,
        d.c1,
        d.l1,
        d.c2,
        d.l2,
        s.c_p,
        s.c_v,
        s.k_p,
        s.k_v,
        match s.switching {
            Switching::Sign => "sign",
            Switching::Saturation => "saturation",
        },
        base.controller.outer_mode.name(),
        base.controller.lookahead_m,
        base.rates.plant_hz,
        base.rates.inner_hz,
        base.rates.outer_hz,
    );
}

/// §1, second table: the numbers of the paper's text.
fn paper_text_numbers(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(
        w,
        "The paper's text adds numbers that its table does not have; here they are beside ours \
         (definitions in §6):\n"
    );
    let _ = writeln!(w, "| quantity | paper | ours |");
    let _ = writeln!(w, "|---|---|---|");
    let g = |sc, v| paper(outcomes, sc, v);
    if let (Some(so), Some(sh), Some(dh)) = (
        g(ScenarioKind::Oval, &V_SMC),
        g(ScenarioKind::Heart, &V_SMC),
        g(ScenarioKind::Heart, &V_DOB),
    ) {
        for (name, paper_m, o) in [("oval", "0.11", so), ("heart", "0.1", sh)] {
            let e = &o.metrics.error;
            let _ = writeln!(
                w,
                "| SMC position error, {name} | ≈ {paper_m} m | steady mean {} m, steady max {} m, RMS {} m |",
                m4(e.steady_mean_m),
                m4(e.steady_max_m),
                m4(e.rms_m)
            );
        }
        let _ = writeln!(
            w,
            "| peak initial oscillation, heart, SMC | 0.4 m | {} m |",
            m4(sh.initial_peak_m)
        );
        let _ = writeln!(
            w,
            "| peak initial oscillation, heart, proposed | 0.2 m | {} m |",
            m4(dh.initial_peak_m)
        );
    }
    let _ = writeln!(w);
}

/// §2: trajectory, error, torque and observer figures of each scenario.
fn case_figures(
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

/// The colour of a variant in every figure: the order of the case figures (DOB, SMC, crab).
fn variant_color(v: &Variant) -> plots::Rgb {
    [V_DOB, V_SMC, V_CRAB]
        .iter()
        .position(|k| k.name == v.name)
        .map(plots::color)
        .unwrap_or(plots::color(4))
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
fn torque_peaks(w: &mut String, outcomes: &[Outcome], base: &Config) {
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

/// §3: one row per extra job, in plan order.
fn extras(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "## 3. Extra cases\n");
    let _ = writeln!(
        w,
        "| scenario | case | status | steady mean (m) | steady max (m) | max (m) | peak τ (N·m) | torque TV (N·m) |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|");
    for o in outcomes.iter().filter(|o| o.job.group == Group::Extra) {
        let m = &o.metrics;
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {:.0} |",
            o.job.cfg.scenario.path.as_str(),
            o.job.label,
            status(o),
            m4(m.error.steady_mean_m),
            m4(m.error.steady_max_m),
            m4(m.error.max_m),
            nm(m.torque_peak_nm),
            m.oscillation.torque_total_variation
        );
    }
    let _ = writeln!(
        w,
        "\nFor a diverged run the metrics are those of the samples before the divergence, \
         shown for information only.\n"
    );
}

/// §4: every sweep that has points.
fn sweeps(w: &mut String, outcomes: &[Outcome], figs: &mut Figures) -> Result<(), ReportError> {
    let _ = writeln!(w, "## 4. Sweeps (SPEC §6)\n");
    let _ = writeln!(
        w,
        "Each point is a full-length run (oval 20 s, heart 80 s) under all of SPEC §2 except \
         the swept key (and the keys fixed for that sweep). A run that leaves \
         `metrics.divergence_bound_m` or whose state is not finite is marked diverged, with \
         the time, and drawn as a cross on the top edge of the figure. Each table names its \
         rows and each figure its panels (by default the steady mean error and the peak \
         torque); a curve is one scenario and one controller, `DOB crab` the new controller \
         (`controller.outer_mode = crab`).\n"
    );
    for sw in SWEEPS {
        let curves = sweep_curves(outcomes, sw);
        if curves.is_empty() {
            continue;
        }
        let _ = writeln!(w, "### {} (`{}`)\n", sw.title, sw.key);
        if !sw.fixed.is_empty() {
            let f: Vec<String> = sw
                .fixed
                .iter()
                .map(|(k, v)| format!("`{k} = {v}`"))
                .collect();
            let _ = writeln!(w, "Fixed for this sweep: {}.\n", f.join(", "));
        }
        sweep_table(w, sw, &curves);
        let f = figs.draw(&format!("sweep_{}.png", sw.id), &sweep_figure(sw, &curves))?;
        let _ = writeln!(w, "![{}]({f})\n", sw.title);
        sweep_findings(w, sw, &curves);
    }
    Ok(())
}

/// The sweep's curves, one per scenario and variant that has points.
fn sweep_curves<'a>(outcomes: &'a [Outcome], sw: &Sweep) -> Vec<Curve<'a>> {
    SCENARIOS
        .iter()
        .flat_map(|sc| sw.variants.iter().map(move |v| (*sc, *v)))
        .map(|(sc, v)| (sc, v, sweep_points(outcomes, sw.id, sc, &v)))
        .filter(|(_, _, p)| !p.is_empty())
        .collect()
}

impl Measure {
    /// Row label (with unit).
    fn row_label(self) -> &'static str {
        match self {
            Measure::SteadyMean => "steady mean (m)",
            Measure::SteadyMax => "steady max (m)",
            Measure::TrackingMean => "tracking mean (m)",
            Measure::TrackingMax => "tracking max (m)",
            Measure::CuspMax => "max near cusps (m)",
            Measure::PeakTorque => "peak τ (N·m)",
            Measure::Saturated => "saturated fraction",
        }
    }

    /// Panel title and y-axis label.
    fn panel(self) -> (&'static str, &'static str) {
        match self {
            Measure::SteadyMean => ("steady-state error", "steady mean |D − M| (m)"),
            Measure::SteadyMax => ("steady-state max error", "steady max |D − M| (m)"),
            Measure::TrackingMean => ("tracking error (cusps' ±2 s out)", "tracking mean (m)"),
            Measure::TrackingMax => ("tracking max error (cusps' ±2 s out)", "tracking max (m)"),
            Measure::CuspMax => ("max error within ±2 s of the cusps", "max near cusps (m)"),
            Measure::PeakTorque => ("peak torque", "peak |τ| (N·m)"),
            Measure::Saturated => (
                "fraction of ticks with a wheel at the torque limit",
                "saturated fraction",
            ),
        }
    }

    /// Log y axis in the figure.
    fn log_y(self) -> bool {
        self != Measure::Saturated
    }

    /// The value of an outcome (`None`: not defined for this run, e.g. no cusp).
    pub(super) fn of(self, o: &Outcome) -> Option<f64> {
        let (m, e) = (&o.metrics, &o.metrics.error);
        match self {
            Measure::SteadyMean => Some(e.steady_mean_m),
            Measure::SteadyMax => Some(e.steady_max_m),
            Measure::TrackingMean => Some(e.tracking_mean_m),
            Measure::TrackingMax => Some(e.tracking_max_m),
            Measure::CuspMax => o.metrics.error.cusp_max_m,
            Measure::PeakTorque => Some(m.torque_peak_nm),
            Measure::Saturated => Some(m.torque_saturated_fraction),
        }
    }

    /// The value as table text.
    fn text(self, v: f64) -> String {
        match self {
            Measure::PeakTorque => nm(v),
            Measure::Saturated => format!("{v:.3}"),
            _ => m4(v),
        }
    }
}

/// The sweep's table: one column per swept value; per curve the sweep's rows (the first also
/// names a divergence and its time, the others are "—" for a diverged run), and for a
/// look-ahead sweep's `lookahead`-mode DOB curve steady mean / l and the prediction.
fn sweep_table(w: &mut String, sw: &Sweep, curves: &[Curve<'_>]) {
    let xs = sweep_columns(w, sw, curves);
    let finished = |f: fn(f64, &Outcome) -> String| {
        move |x: f64, o: &Outcome| if o.ok() { f(x, o) } else { "—".into() }
    };
    for (sc, v, pts) in curves {
        let name = format!("{} {}", sc.name(), v.label);
        let row = |w: &mut String, what: &str, cell: &dyn Fn(f64, &Outcome) -> String| {
            sweep_row(w, &format!("{name} {what}"), &xs, pts, cell)
        };
        for (i, m) in sw.rows.iter().enumerate() {
            if pts.iter().all(|(_, o)| m.of(o).is_none()) {
                continue;
            }
            row(w, m.row_label(), &|_, o| match (o.diverged_t, i) {
                (Some(t), 0) => format!("diverged at t = {t:.2} s"),
                (Some(_), _) => "—".into(),
                (None, _) => m.of(o).map(|x| m.text(x)).unwrap_or_else(|| "—".into()),
            });
        }
        let lookahead_dob = pts.first().is_some_and(|(_, o)| {
            o.job.cfg.controller.kind == ControllerKind::Dob
                && o.job.cfg.controller.outer_mode == OuterMode::Lookahead
        });
        if sw.lookahead_rows && lookahead_dob {
            row(
                w,
                "steady mean / l",
                &finished(|x, o| format!("{:.3}", o.metrics.error.steady_mean_m / x)),
            );
            row(
                w,
                "predicted 2l·sin(α/2) (m)",
                &finished(|_, o| m4(o.misalignment_m)),
            );
        }
    }
    let _ = writeln!(w);
}

/// Writes the head of a sweep table and returns its columns: every swept value that has a
/// point, ascending.
fn sweep_columns(w: &mut String, sw: &Sweep, curves: &[Curve<'_>]) -> Vec<f64> {
    let mut xs: Vec<f64> = curves
        .iter()
        .flat_map(|(_, _, p)| p.iter().map(|(x, _)| *x))
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let _ = write!(w, "| case |");
    for x in &xs {
        let _ = write!(w, " {} |", value_text(sw.key, *x));
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|{}", "---|".repeat(xs.len()));
    xs
}

/// One row of a sweep table: `cell` for each x that has a point, "—" for the others.
fn sweep_row(
    w: &mut String,
    label: &str,
    xs: &[f64],
    pts: &[(f64, &Outcome)],
    cell: &dyn Fn(f64, &Outcome) -> String,
) {
    let _ = write!(w, "| {label} |");
    for x in xs {
        let text = match pts.iter().find(|(px, _)| px == x) {
            Some((_, o)) => cell(*x, o),
            None => "—".into(),
        };
        let _ = write!(w, " {text} |");
    }
    let _ = writeln!(w);
}

/// The sweep's figure: one panel per measure of `sw.panels` against the swept value, one
/// curve per (scenario, variant).
fn sweep_figure(sw: &Sweep, curves: &[Curve<'_>]) -> Figure {
    let panels = sw
        .panels
        .iter()
        .map(|m| {
            let sc: Vec<SweepCurve> = curves
                .iter()
                .filter(|(_, _, pts)| pts.iter().any(|(_, o)| m.of(o).is_some()))
                .map(|(sc, v, pts)| SweepCurve {
                    name: format!("{}, {}", sc.name(), v.label),
                    // A finished run without the measure (no cusp) is left out; a diverged
                    // one is a cross.
                    points: pts
                        .iter()
                        .filter(|(_, o)| !o.ok() || m.of(o).is_some())
                        .map(|(x, o)| (*x, if o.ok() { m.of(o) } else { None }))
                        .collect(),
                    color: Some(variant_color(v)),
                    dashed: *sc == ScenarioKind::Heart,
                })
                .collect();
            let (title, y) = m.panel();
            let mut p = plots::sweep_figure("", sw.param, y, &sc, sw.log_x, m.log_y())
                .panels
                .remove(0);
            p.title = title.into();
            p
        })
        .collect();
    let mut fig = Figure::new(sw.title, panels);
    fig.panel_height = 560;
    fig
}

/// §6: how each measure is computed.
fn metric_definitions(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "## 6. Metric definitions\n");
    let mc = outcomes
        .first()
        .map(|o| o.job.cfg.metrics)
        .unwrap_or_default();
    let _ = writeln!(
        w,
        "Computed by `supervisor/src/metrics.rs` and `supervisor/src/report/` from the trace \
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

/// §7, first part: the paper's printing errors and how they are corrected.
fn corrections(w: &mut String) {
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
fn own_choices(w: &mut String, outcomes: &[Outcome], base: &Config) {
    let slow: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| extra(outcomes, *sc, EXTRA_SMC_SLOW_INNER))
        .map(|o| format!("{}: {}", o.job.cfg.scenario.path.as_str(), status(o)))
        .collect();
    let c = &base.controller;
    let _ = writeln!(
        w,
        "- **SMC law** (`inner_loop/src/lib.rs`, `outer_loop/src/lib.rs`): the conventional \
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
