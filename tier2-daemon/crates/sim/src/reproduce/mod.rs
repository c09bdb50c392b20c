//! `tier2 reproduce`: the thesis' ch. 5 results — Table 5.1 (one sensor on the bike wheel),
//! Table 5.2 (hinged joint), sec. 5.3 (Kalman filter on and off on the yardstick tests),
//! Table 5.4 (accelerometer calibration methods A–D) and the over-the-top swing — measured on
//! the simulated rigs with the real firmware, the wire format and the daemon's pipeline running
//! the thesis filter, against sim-bus' exact truth. Deterministic: the same build prints the
//! same tables (each rig has its own seed).
//!
//! - [`rig`]: a rig's run through firmware, bridge and pipeline;
//! - [`poses`]: the still poses of Table 5.4;
//! - [`tables`]: the five measurements as values.

pub mod poses;
pub mod rig;
pub mod tables;

use std::fmt::Write as _;

use anyhow::Result;

pub use tables::{AccelMethods, BikeWheel, ErrorStats, HingedJoint, KalmanEffect, OverTheTopRun};

/// Every reproduction.
#[derive(Debug, Clone, PartialEq)]
pub struct Reproduction {
    /// Table 5.1.
    pub bike_wheel: BikeWheel,
    /// Table 5.2.
    pub hinged_joint: HingedJoint,
    /// Sec. 5.3.
    pub kalman: Vec<KalmanEffect>,
    /// Table 5.4.
    pub accel_methods: AccelMethods,
    /// The over-the-top swing.
    pub over_the_top: OverTheTopRun,
}

/// Run them all.
pub fn reproduce() -> Result<Reproduction> {
    Ok(Reproduction {
        bike_wheel: tables::table_5_1()?,
        hinged_joint: tables::table_5_2()?,
        kalman: tables::sec_5_3()?,
        accel_methods: tables::table_5_4()?,
        over_the_top: tables::over_the_top()?,
    })
}

fn v3(v: [f32; 3]) -> String {
    format!("{:.3} {:.3} {:.3}", v[0], v[1], v[2])
}

impl Reproduction {
    /// The tables as Markdown, with the thesis' own figures beside ours.
    pub fn render(&self) -> String {
        let mut t = String::new();
        let w = &mut t;
        let b = &self.bike_wheel;
        let _ = writeln!(w, "### Table 5.1: one sensor on the bike wheel\n");
        let _ = writeln!(
            w,
            "| Δpitch | measured h / p / r (°) | limb vector (E N U) | expected (thesis) | error vs expected (°) | error vs truth (°) |"
        );
        let _ = writeln!(w, "|---|---|---|---|---|---|");
        for (dp, h) in &b.rows {
            let [hh, pp, rr] = h.measured_hpr_deg;
            let _ = writeln!(
                w,
                "| {dp:+.0}° | {hh:.2} / {pp:.2} / {rr:.2} | {} | {} | {:.2} | {:.2} |",
                v3(h.limb),
                v3(h.expected),
                h.err_thesis_deg,
                h.err_truth_deg
            );
        }
        let _ = writeln!(
            w,
            "\nWorst: {:.2}° against the thesis' expectation, {:.2}° against truth (thesis: under 10°).\n",
            b.worst_thesis_deg, b.worst_truth_deg
        );

        let j = &self.hinged_joint;
        let _ = writeln!(w, "### Table 5.2: hinged joint\n");
        let _ = writeln!(
            w,
            "| Δh | Δp | upper h / p / r (°) | upper error vs expected / truth (°) | lower h / p / r (°) | lower error vs expected / truth (°) |"
        );
        let _ = writeln!(w, "|---|---|---|---|---|---|");
        for (dh, dp, [u, l]) in &j.rows {
            let cell = |h: &tables::HoldError| {
                let [hh, pp, rr] = h.measured_hpr_deg;
                format!(
                    "{hh:.2} / {pp:.2} / {rr:.2} | {:.2} / {:.2}",
                    h.err_thesis_deg, h.err_truth_deg
                )
            };
            let _ = writeln!(w, "| {dh:.0} | {dp:.0} | {} | {} |", cell(u), cell(l));
        }
        let _ = writeln!(
            w,
            "\nWorst: upper {:.2}° / {:.2}°, lower {:.2}° / {:.2}° (expected / truth; thesis: upper under 3°, lower worst 11.4°).\n",
            j.worst[0][0], j.worst[0][1], j.worst[1][0], j.worst[1][1]
        );

        let _ = writeln!(
            w,
            "### Sec. 5.3: the Kalman filter on the yardstick tests\n"
        );
        let _ = writeln!(
            w,
            "| test | Kalman | limb RMS (°) | mean (°) | max (°) | total orientation RMS (°) | change of limb RMS |"
        );
        let _ = writeln!(w, "|---|---|---|---|---|---|---|");
        for k in &self.kalman {
            for (name, s, change) in [
                ("on", &k.with_kalman, format!("{:+.1} %", k.change_pct())),
                ("off", &k.without_kalman, String::new()),
            ] {
                let _ = writeln!(
                    w,
                    "| {} | {name} | {:.2} | {:.2} | {:.2} | {:.2} | {change} |",
                    k.test, s.rms_deg, s.mean_deg, s.max_deg, s.total_rms_deg
                );
            }
        }

        let a = &self.accel_methods;
        let _ = writeln!(
            w,
            "\n### Table 5.4: accelerometer calibration methods ({} still test samples)\n",
            a.test_samples
        );
        let _ = writeln!(
            w,
            "| method | sensitivity x y z (mg/LSB) | offset x y z (mg) | max \\|a\\| (g) | min \\|a\\| (g) | mean \\|a\\| (g) |"
        );
        let _ = writeln!(w, "|---|---|---|---|---|---|");
        for m in &a.methods {
            let c = &m.calibration;
            let _ = writeln!(
                w,
                "| {} | {:.3} {:.3} {:.3} | {:.2} {:.2} {:.2} | {:.4} | {:.4} | {:.4} |",
                m.name,
                c.sensitivity_mg[0],
                c.sensitivity_mg[1],
                c.sensitivity_mg[2],
                c.offset_mg[0],
                c.offset_mg[1],
                c.offset_mg[2],
                m.magnitude.max,
                m.magnitude.min,
                m.magnitude.mean
            );
        }
        let _ = writeln!(
            w,
            "\nThesis (max / min / mean): A 1.079 / 0.9153 / 1.002, B 1.024 / 0.9722 / 1.001, C 1.071 / 0.9342 / 1.004, D 1.027 / 0.9748 / 0.9996.\n"
        );

        let o = &self.over_the_top;
        let _ = writeln!(
            w,
            "### Over the top: pitch through ±90° with compass-frame switching\n"
        );
        let _ = writeln!(
            w,
            "Limb error RMS {:.2}°, mean {:.2}°, max {:.2}°; total orientation RMS {:.2}°; {} of {} compass readings in the upright-front frame.",
            o.errors.rms_deg,
            o.errors.mean_deg,
            o.errors.max_deg,
            o.errors.total_rms_deg,
            o.upright_readings,
            o.compass_readings
        );
        t
    }
}
