//! The joint estimator on the real trials of `../shared/data/joints` (or `$JOINT_DATA`): the
//! default parameters in sample, and the leave-one-trial-out figures of `docs/joint.md` — the
//! parameters chosen from a grid on four trials (lowest mean RMSE), the fifth scored with them.
//!
//! `cargo run --release -p fusion --example joint_grid`
//!
//! RMSE as `../shared/bench/joint_eval.py` computes it (every sample, the first included; the
//! inputs rounded as it hands them to the command), so the in-sample rows equal its figures
//! for `tier2 joint`.
mod joint_data;

use fusion::joint::{JointConfig, JointDof, JointEstimator};
use joint_data::Trial;

/// The grid: every combination of these (72 sets).
const ACCEL_SIGMA: [f64; 3] = [0.1, 0.2, 0.3];
const ORIENTATION_WALK: [f64; 3] = [0.001, 0.003, 0.01];
const RATE_SIGMA_REL: [f64; 2] = [0.05, 0.2];
const ACCEL_SIGMA_PER_LEVER: [f64; 2] = [0.01, 0.02];
const BIAS_WALK: [f64; 2] = [1e-5, 1e-4];

fn grid() -> Vec<JointConfig> {
    let mut out = Vec::new();
    for accel_sigma in ACCEL_SIGMA {
        for orientation_walk in ORIENTATION_WALK {
            for rate_sigma_rel in RATE_SIGMA_REL {
                for accel_sigma_per_lever in ACCEL_SIGMA_PER_LEVER {
                    for bias_walk in BIAS_WALK {
                        out.push(JointConfig {
                            accel_sigma,
                            orientation_walk,
                            rate_sigma_rel,
                            accel_sigma_per_lever,
                            bias_walk,
                            ..JointConfig::DEFAULT
                        });
                    }
                }
            }
        }
    }
    out
}

/// RMSE of b's frame in a's against the reference, degrees.
fn rmse(trial: &Trial, config: JointConfig, dof: JointDof, given: bool) -> Result<f64, String> {
    let levers = given.then_some(trial.levers);
    let mut est = JointEstimator::new(config, dof, levers).map_err(|e| format!("{e:?}"))?;
    let mut sum = 0.0;
    for (i, ((a, b), t)) in trial.pairs.iter().zip(&trial.truth).enumerate() {
        let q = est
            .update(trial.dt, a, b)
            .map_err(|e| format!("{}: pair {i}: {e:?}", trial.name))?;
        let e = [q.w, q.i, q.j, q.k].map(f64::from);
        let norm = e.iter().map(|v| v * v).sum::<f64>().sqrt();
        let dot = (t[0] * e[0] + t[1] * e[1] + t[2] * e[2] + t[3] * e[3]) / norm;
        let angle = 2.0 * dot.abs().min(1.0).acos().to_degrees();
        sum += angle * angle;
    }
    Ok((sum / trial.pairs.len() as f64).sqrt())
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

fn main() -> Result<(), String> {
    let Some(trials) = joint_data::trials()? else {
        return Err(format!(
            "no {} (set JOINT_DATA)",
            joint_data::data_dir().join("trials.json").display()
        ));
    };
    let grid = grid();
    let default = grid
        .iter()
        .position(|c| *c == JointConfig::DEFAULT)
        .ok_or("JointConfig::DEFAULT is not in the grid")?;
    // scores[mode][set][trial], mode 0: lever arms given, 1: estimated.
    let mut scores = vec![vec![vec![0.0; trials.len()]; grid.len()]; 2];
    for (mode, given) in [true, false].into_iter().enumerate() {
        for (s, config) in grid.iter().enumerate() {
            for (t, trial) in trials.iter().enumerate() {
                scores[mode][s][t] = rmse(trial, *config, trial.dof, given)?;
            }
        }
    }
    let as_ball: Vec<f64> = trials
        .iter()
        .map(|t| rmse(t, JointConfig::DEFAULT, JointDof::Ball, true))
        .collect::<Result<_, _>>()?;

    println!("In sample, JointConfig::DEFAULT (RMSE, degrees):");
    println!("| trial | dof | lever arms given | estimated | as 3-DoF |");
    println!("|---|---|---|---|---|");
    for (t, trial) in trials.iter().enumerate() {
        println!(
            "| {} | {:?} | {:.2} | {:.2} | {:.2} |",
            trial.name, trial.dof, scores[0][default][t], scores[1][default][t], as_ball[t]
        );
    }
    let n = trials.len();
    println!(
        "| **mean** | | **{:.2}** | **{:.2}** | {:.2} |",
        mean(scores[0][default].iter().copied()),
        mean(scores[1][default].iter().copied()),
        mean(as_ball.iter().copied())
    );
    let best_given = (0..grid.len())
        .min_by(|&x, &y| {
            mean(scores[0][x].iter().copied()).total_cmp(&mean(scores[0][y].iter().copied()))
        })
        .unwrap_or(default);
    println!(
        "\nThe default is the grid's in-sample best with the lever arms given: {}",
        if best_given == default { "yes" } else { "no" }
    );

    println!(
        "\nLeave one trial out ({} sets; chosen on the other four):",
        grid.len()
    );
    println!("| held out | lever arms given | estimated |");
    println!("|---|---|---|");
    let mut held = [vec![0.0; n], vec![0.0; n]];
    let mut chose_default = 0;
    for t in 0..n {
        for mode in 0..2 {
            let others = |s: usize| mean((0..n).filter(|&u| u != t).map(|u| scores[mode][s][u]));
            let best = (0..grid.len())
                .min_by(|&x, &y| others(x).total_cmp(&others(y)))
                .unwrap_or(default);
            chose_default += usize::from(best == default);
            held[mode][t] = scores[mode][best][t];
        }
        println!(
            "| {} | {:.2} | {:.2} |",
            trials[t].name, held[0][t], held[1][t]
        );
    }
    println!(
        "| **mean** | **{:.2}** | **{:.2}** |",
        mean(held[0].iter().copied()),
        mean(held[1].iter().copied())
    );
    println!(
        "\nThe four-trial choice is the default in {chose_default} of {} folds.",
        2 * n
    );
    Ok(())
}
