//! The suite's figures: one PNG per (limit, path).

use super::{limit_name, CaseRun};
use crate::plots;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// The figures: one PNG per (limit, path), `dir/<limit>/<path>.png`, the reference and each
/// controller's clean track. Drawn on the current rayon pool; returns the files written.
pub fn draw_figures(dir: &Path, runs: &[CaseRun]) -> Result<Vec<PathBuf>, plots::PlotError> {
    // (limit, path) and the runs of every controller there.
    type Group<'a> = ((Option<f64>, &'a str), Vec<&'a CaseRun>);
    let mut groups: Vec<Group<'_>> = Vec::new();
    for r in runs {
        let key = (r.result.limit_nm, r.result.path.as_str());
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(r),
            None => groups.push((key, vec![r])),
        }
    }
    groups
        .par_iter()
        .map(|((limit, path), group)| {
            let folder = dir.join(limit_name(*limit));
            std::fs::create_dir_all(&folder).map_err(|e| plots::PlotError::Draw {
                path: folder.display().to_string(),
                message: e.to_string(),
            })?;
            let file = folder.join(format!("{path}.png"));
            let labels: Vec<String> = group
                .iter()
                .map(|r| match &r.result.clean_error {
                    None => r.result.controller.clone(),
                    Some(_) => format!("{} (diverged)", r.result.controller),
                })
                .collect();
            let plotted: Vec<plots::Run<'_>> = group
                .iter()
                .zip(&labels)
                .filter(|(r, _)| !r.track.is_empty())
                .map(|(r, label)| plots::Run {
                    label,
                    rows: &r.track,
                })
                .collect();
            let limit_text = match limit {
                None => "no torque limit".to_string(),
                Some(l) => format!("torque limit {l} N·m"),
            };
            let fig = plots::trajectory_figure(
                &format!("{path}, {limit_text}: reference D and M's track"),
                &plotted,
            );
            plots::draw(&file, &fig)?;
            Ok(file)
        })
        .collect()
}
