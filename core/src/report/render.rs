//! The report as Markdown, CSV and JSON: the tables a reader sees, the
//! marks against the yardstick, and the rows that test nothing for a
//! controller that finishes before the switch.

use std::fmt::Write as _;

use super::*;

/// The rule behind the marks, in words (for the report's header).
pub fn rule_text(yardstick: Option<&str>) -> String {
    match yardstick {
        Some(y) => format!(
            "**▼** marks a cell where the controller is worse than the yardstick `{y}` (an IK that is told which joint failed): \
             paired by episode (same start pose, same fault draws), exact one-sided McNemar test on the discordant episodes, \
             p < {WORSE_ALPHA} (b = episodes only the yardstick opened, c = only the controller; p = P(X ≥ b), X ~ Bin(b + c, ½)). \
             A lower rate that chance explains is not marked."
        ),
        None => "No oracle yardstick among the controllers: no cell is marked.".into(),
    }
}

/// The strict success % with its interval, then the paper's success %.
fn pct_ci(r: &ScenarioResult) -> String {
    let s = &r.strict;
    format!(
        "{:.0} [{:.0}, {:.0}] (paper {:.0})",
        100.0 * s.success_strict_rate,
        100.0 * s.success_strict_ci95_low,
        100.0 * s.success_strict_ci95_high,
        100.0 * r.summary.success_rate
    )
}

fn mark(c: &Option<Comparison>) -> &'static str {
    match c {
        Some(c) if c.worse => " **▼**",
        _ => "",
    }
}

impl Report {
    /// Writes the header row of a table with the columns `leading` and then
    /// one per controller (`` `name` ``), and the separator row under it.
    pub(super) fn controller_table_header(&self, s: &mut String, leading: &[&str]) {
        s.push('|');
        for l in leading {
            write!(s, " {l} |").ok();
        }
        for r in &self.runs {
            write!(s, " `{}` |", r.controller).ok();
        }
        s.push_str("\n|");
        s.push_str(&"---|".repeat(leading.len() + self.runs.len()));
        s.push('\n');
    }

    /// One line per controller naming the cells of `cells` (labelled by
    /// `label`) in which some of its episodes succeeded before the fault's
    /// last switch, with the share of episodes; `none` where there is none.
    fn finished_before_lines(
        &self,
        s: &mut String,
        cells: &[usize],
        label: impl Fn(usize) -> String,
    ) {
        for r in &self.runs {
            let list: Vec<String> = cells
                .iter()
                .filter(|&&k| r.results[k].finished_before_fault > 0)
                .map(|&k| {
                    format!(
                        "{} {} %",
                        label(k),
                        r.results[k].finished_before_fault_percent()
                    )
                })
                .collect();
            let list = if list.is_empty() {
                "none".to_owned()
            } else {
                list.join(", ")
            };
            writeln!(s, "- `{}`: {list}", r.controller).ok();
        }
    }

    /// The report as Markdown; `preamble` (the command, the machine) goes
    /// under the title.
    pub fn to_markdown(&self, preamble: &str) -> String {
        let mut s = String::from("# ftc evaluation report\n\n");
        s += preamble;
        if !preamble.ends_with('\n') {
            s.push('\n');
        }
        writeln!(
            s,
            "\nSeed {}; {} episodes per cell in the paper's five scenarios and fault_mid_motion with the paper's fault, {} in every other cell. \
             Success (strict) = drawer open > 0.37 m within 8.33 s, opened with both finger pads on the bar for ≥ 90 % of its travel, and no reflex; \
             (paper N) = the paper's success, the drawer past 0.37 m alone. [ , ] = 95 % Wilson interval of the strict rate; ▼ marks compare strict successes; \
             times are of the paper's successes (mean ± sd).\n",
            self.seed, self.paper_episodes, self.episodes
        )
        .ok();
        let yname = self.yardstick.map(|y| self.runs[y].controller.as_str());
        writeln!(s, "{}\n", rule_text(yname)).ok();
        writeln!(
            s,
            "| controller | episodes | wall s | episodes/s ({}) |\n|---|---|---|---|",
            self.ran.as_deref().unwrap_or("in-process")
        )
        .ok();
        for r in &self.runs {
            writeln!(
                s,
                "| `{}` | {} | {:.1} | {:.1} |",
                r.controller, r.episodes_run, r.wall_s, r.episodes_per_s
            )
            .ok();
        }

        // The paper's table, side by side, and fault_mid_motion under it.
        let paper = self.headline_cells();
        if !paper.is_empty() {
            s += "\n## The paper's scenarios (panda_joint3 stuck at 0 rad), success % and completion s\n\n";
            s += "`fault_mid_motion` is not the paper's: the same fault from a step drawn in 10-150 on.\n\n";
            self.controller_table_header(&mut s, &["scenario", "paper"]);
            for &k in &paper {
                let c = &self.cells[k];
                let p = PAPER_TABLE.iter().find(|p| p.0 == c.scenario);
                write!(
                    s,
                    "| {} | {} |",
                    c.scenario,
                    p.map_or("–".into(), |p| format!("{:.0} %, {:.2} s", p.1, p.2))
                )
                .ok();
                for r in &self.runs {
                    let res = &r.results[k];
                    write!(
                        s,
                        " {}{}, {} |",
                        pct_ci(res),
                        mark(&r.comparisons[k]),
                        res.completion_text(" s")
                    )
                    .ok();
                }
                s.push('\n');
            }
            if let Some(f) = &self.headline_feasibility {
                writeln!(
                    s,
                    "\nFeasibility ceiling for the paper's fault (`ftc feasibility`: with panda_joint3 held at 0 rad from the start, a grasp within the grasp set and the whole pull exist for the other joints, within their limits): \
                     {} of {} start poses, {:.0} % [{:.0}, {:.0}] (a grasp alone: {}).",
                    f.feasible,
                    f.starts,
                    100.0 * f.feasible_rate,
                    100.0 * f.feasible_interval.0,
                    100.0 * f.feasible_interval.1,
                    f.grasp_feasible
                )
                .ok();
            }
            s += "\nSuccessful episodes that finished before the fault schedule last changes state (the onset; for works_second_half the recovery at step 255; e.g. done before step 255 in works_first_half), \
                  where the row only repeats the `no_fault` or `permanent` episode of the same seed:\n\n";
            self.finished_before_lines(&mut s, &paper, |k| self.cells[k].scenario.clone());
            s += "\n### Detail: how the drawer was opened (paper's scenarios)\n\n";
            s += "Grasped = share of the successes opened with both fingers around the handle for ≥ 90 % of the drawer's travel; peak TCP = highest hand (TCP) speed measured at the physics rate, m/s (the Panda's limit: 1.7); peak joint = highest measured joint speed / its limit.\n\n";
            s += "| scenario | controller | success % [95 % CI] | completion | grasped % | peak TCP m/s | peak joint / limit |\n|---|---|---|---|---|---|---|\n";
            for &k in &paper {
                for r in &self.runs {
                    let res = &r.results[k];
                    writeln!(
                        s,
                        "| {} | `{}` | {}{} | {} | {} | {:.2} | {:.2} |",
                        self.cells[k].scenario,
                        r.controller,
                        pct_ci(res),
                        mark(&r.comparisons[k]),
                        res.completion_text(" s"),
                        res.grasped_percent(),
                        res.strict.peak_tcp_speed,
                        res.peak_joint_speed_ratio
                    )
                    .ok();
                }
            }
        }

        // Summary per model.
        writeln!(
            s,
            "\n## Summary over the matrix (every arm joint × schedule)\n\nMean success % over the model's cells (the {} fault schedules × the joints), and how many cells are marked ▼.\n",
            EVAL_SCENARIOS.len() - 1
        )
        .ok();
        self.controller_table_header(&mut s, &["fault model"]);
        for m in &self.models {
            let idx: Vec<usize> = (0..self.cells.len())
                .filter(|&k| self.cells[k].model == m.name)
                .collect();
            write!(s, "| {} |", model_title(m)).ok();
            for r in &self.runs {
                let mean = idx
                    .iter()
                    .map(|&k| r.results[k].strict.success_strict_rate)
                    .sum::<f64>()
                    / idx.len().max(1) as f64;
                let marked = idx
                    .iter()
                    .filter(|&&k| r.comparisons[k].is_some_and(|c| c.worse))
                    .count();
                if r.comparisons.iter().all(Option::is_none) {
                    write!(s, " {:.1} |", 100.0 * mean).ok();
                } else {
                    write!(s, " {:.1} ({marked} of {} ▼) |", 100.0 * mean, idx.len()).ok();
                }
            }
            s.push('\n');
        }

        // The matrix, one table per model.
        let joints: Vec<&str> = {
            let mut j: Vec<&str> = Vec::new();
            for c in &self.cells {
                if !c.joint.is_empty() && !j.contains(&c.joint.as_str()) {
                    j.push(&c.joint);
                }
            }
            j
        };
        if let Some(k) = self.cell_index("no_fault", "", "") {
            s += "\n## No fault\n\n";
            self.controller_table_header(&mut s, &[]);
            s.push('|');
            for r in &self.runs {
                write!(s, " {}{} |", pct_ci(&r.results[k]), mark(&r.comparisons[k])).ok();
            }
            s.push('\n');
        }
        for m in &self.models {
            writeln!(s, "\n## Fault model: {}\n", model_title(m)).ok();
            s += "Success % [95 % CI] per schedule and faulted joint. Ceiling = the feasibility bound (`ftc feasibility`): the share of the cell's start poses from which, with the fault present from the start, the other joints can grasp the bar and pull it out within their limits: the joint held where the fault holds it, or, limp, at rest under gravity at the grasp and held by the bar's reaction within the grip during the pull (\"–\": weak, not checked).\n\n";
            self.controller_table_header(&mut s, &["schedule", "joint", "ceiling"]);
            let mut model_cells = Vec::new();
            for sc in EVAL_SCENARIOS.iter().skip(1) {
                for j in &joints {
                    let Some(k) = self.cell_index(sc, j, &m.name) else {
                        continue;
                    };
                    model_cells.push(k);
                    let ceiling = self
                        .feasibility
                        .iter()
                        .find(|f| f.joint == *j && f.model == m.name && f.checked)
                        .map_or("–".to_string(), |f| {
                            format!("{:.0}", 100.0 * f.feasible_rate)
                        });
                    write!(s, "| {sc} | {j} | {ceiling} |").ok();
                    for r in &self.runs {
                        write!(s, " {}{} |", pct_ci(&r.results[k]), mark(&r.comparisons[k])).ok();
                    }
                    s.push('\n');
                }
            }
            s += "\nFinished before the fault's last switch (share of episodes; those rows repeat the no-fault or permanent episode):\n\n";
            self.finished_before_lines(&mut s, &model_cells, |k| {
                format!("{} {}", self.cells[k].scenario, self.cells[k].joint)
            });
        }
        s
    }

    /// The report as CSV, one line per (controller, cell).
    pub fn to_csv(&self) -> String {
        let mut s = format!(
            "controller,scenario,faulted_joint,model,fault_model,paper_cell,{},yardstick_rate,yardstick_only,controller_only,p_value,worse_than_yardstick\n",
            ScenarioResult::CSV_COLUMNS
        );
        for run in &self.runs {
            for (k, cell) in self.cells.iter().enumerate() {
                let r = &run.results[k];
                let cmp = run.comparisons[k];
                writeln!(
                    s,
                    "{},{},{},{},{},{},{},{},{},{},{},{}",
                    run.controller,
                    cell.scenario,
                    cell.joint,
                    cell.model.replace(',', ";"),
                    r.fault_model,
                    u8::from(cell.paper),
                    r.csv_values(),
                    cmp.map_or(String::new(), |c| c.yardstick_rate.to_string()),
                    cmp.map_or(String::new(), |c| c.yardstick_only.to_string()),
                    cmp.map_or(String::new(), |c| c.controller_only.to_string()),
                    cmp.map_or(String::new(), |c| c.p_value.to_string()),
                    cmp.map_or(String::new(), |c| u8::from(c.worse).to_string()),
                )
                .ok();
            }
        }
        s
    }

    /// The report as JSON: the settings, each controller's run, and per
    /// cell and controller the result (without the per-episode list; instead
    /// `success_pattern`, one `1`/`0` per episode in seed order, and the
    /// reset seeds of the first success and failure, for `ftc episode`), and
    /// the comparison with the yardstick.
    pub fn to_json(&self) -> serde_json::Value {
        let cells: Vec<serde_json::Value> = self
            .cells
            .iter()
            .enumerate()
            .map(|(k, cell)| {
                let per: serde_json::Map<String, serde_json::Value> = self
                    .runs
                    .iter()
                    .map(|run| {
                        let r = &run.results[k];
                        let mut v = serde_json::to_value(r).unwrap_or_default();
                        if let Some(o) = v.as_object_mut() {
                            o.remove("outcomes");
                            o.insert(
                                "success_pattern".into(),
                                r.outcomes
                                    .iter()
                                    .map(|e| if e.success { '1' } else { '0' })
                                    .collect::<String>()
                                    .into(),
                            );
                            o.insert(
                                "first_success_seed".into(),
                                r.outcomes.iter().find(|e| e.success).map(|e| e.seed).into(),
                            );
                            o.insert(
                                "first_failure_seed".into(),
                                r.outcomes
                                    .iter()
                                    .find(|e| !e.success)
                                    .map(|e| e.seed)
                                    .into(),
                            );
                            o.insert(
                                "vs_yardstick".into(),
                                serde_json::to_value(run.comparisons[k]).unwrap_or_default(),
                            );
                        }
                        (run.controller.clone(), v)
                    })
                    .collect();
                serde_json::json!({
                    "scenario": cell.scenario,
                    "joint": cell.joint,
                    "model": cell.model,
                    "paper_cell": cell.paper,
                    "headline_cell": cell.headline(),
                    "results": per,
                })
            })
            .collect();
        serde_json::json!({
            "seed": self.seed,
            "episodes": self.episodes,
            "paper_episodes": self.paper_episodes,
            "models": self.models.iter().map(|m| serde_json::json!({"name": m.name, "model": crate::eval::model_label(&m.model)})).collect::<Vec<_>>(),
            "rule": rule_text(self.yardstick.map(|y| self.runs[y].controller.as_str())),
            "yardstick": self.yardstick.map(|y| self.runs[y].controller.clone()),
            "controllers": self.runs,
            "feasibility": self.feasibility,
            "headline_feasibility": self.headline_feasibility,
            "cells": cells,
        })
    }
}

fn model_title(m: &ModelChoice) -> String {
    let label = crate::eval::model_label(&m.model);
    match m.name.as_str() {
        "paper" => format!("paper ({label} rad, the authors' fault)"),
        "locked" => "locked (brake at the angle where it failed)".into(),
        "limp" => "limp (no torque)".into(),
        n if n.starts_with("weak") => {
            format!("{n} (effort limit × {})", label.trim_start_matches("weak "))
        }
        n => format!("{n} ({label})"),
    }
}
