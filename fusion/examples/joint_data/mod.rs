//! The real two-IMU trials of `../shared/data/joints` (or `$JOINT_DATA`), for the joint
//! estimator's bench (`benches/joint.rs`) and its parameter grid (`examples/joint_grid.rs`):
//! each trial's samples, joint type, lever arms, rate and optical reference.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

use fusion::joint::{JointDof, LeverArms, SensorSample};

/// One trial.
pub struct Trial {
    pub name: String,
    pub dof: JointDof,
    pub levers: LeverArms,
    pub dt: f32,
    pub pairs: Vec<(SensorSample, SensorSample)>,
    /// b's frame in a's, `w, x, y, z`, one per pair.
    pub truth: Vec<[f64; 4]>,
}

/// `$JOINT_DATA`, else `../shared/data/joints` beside the repository.
pub fn data_dir() -> PathBuf {
    std::env::var_os("JOINT_DATA").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/joints"),
        PathBuf::from,
    )
}

/// The rows of a gzipped CSV with a header and `columns` numbers per row.
fn read_rows<T: std::str::FromStr>(path: &Path, columns: usize) -> Result<Vec<Vec<T>>, String>
where
    T::Err: std::fmt::Display,
{
    let at = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let file = std::fs::File::open(path).map_err(|e| at(&e))?;
    let mut out = Vec::new();
    for (i, line) in BufReader::new(flate2::read::GzDecoder::new(file))
        .lines()
        .enumerate()
        .skip(1)
    {
        let line = line.map_err(|e| at(&e))?;
        let v: Vec<T> = line
            .split(',')
            .map(|x| x.trim().parse())
            .collect::<Result<_, _>>()
            .map_err(|e| at(&format!("line {}: {e}", i + 1)))?;
        if v.len() != columns {
            let n = v.len();
            return Err(at(&format!("line {}: {n} fields, not {columns}", i + 1)));
        }
        out.push(v);
    }
    Ok(out)
}

/// A number as `joint_eval.py` hands it to the command it scores: written with six decimals
/// (`%.6f`), read back as f32, so that figures from these trials match the scorer's.
fn as_scored(v: f64) -> f32 {
    format!("{v:.6}").parse().unwrap_or(v as f32)
}

/// `t,gx,gy,gz,ax,ay,az` rows.
fn read_sensor(path: &Path) -> Result<Vec<SensorSample>, String> {
    let f = |v: &[f64]| [as_scored(v[0]), as_scored(v[1]), as_scored(v[2])];
    Ok(read_rows::<f64>(path, 7)?
        .iter()
        .map(|v| SensorSample {
            gyro: f(&v[1..4]),
            accel: f(&v[4..7]),
        })
        .collect())
}

/// The trials of `trials.json`, by name; `Ok(None)` where the data is not on the machine.
pub fn trials() -> Result<Option<Vec<Trial>>, String> {
    let dir = data_dir();
    let Ok(index) = std::fs::read_to_string(dir.join("trials.json")) else {
        return Ok(None);
    };
    let index: serde_json::Value =
        serde_json::from_str(&index).map_err(|e| format!("trials.json: {e}"))?;
    let Some(index) = index.as_object() else {
        return Err("trials.json: not an object".into());
    };
    let lever = |name: &str, v: &serde_json::Value| -> Result<[f32; 3], String> {
        let bad = || format!("trials.json: {name}: a lever arm is not three numbers");
        let a = v.as_array().filter(|a| a.len() == 3).ok_or_else(bad)?;
        let c = |i: usize| a[i].as_f64().map(as_scored).ok_or_else(bad);
        Ok([c(0)?, c(1)?, c(2)?])
    };
    let mut out = Vec::new();
    for (name, m) in index {
        let dof = m["dof"]
            .as_u64()
            .and_then(|d| JointDof::from_count(u8::try_from(d).ok()?))
            .ok_or_else(|| format!("trials.json: {name}: dof is not 1, 2 or 3"))?;
        let rate = m["rate_hz"]
            .as_f64()
            .filter(|r| *r > 0.0)
            .ok_or_else(|| format!("trials.json: {name}: no positive rate_hz"))?;
        let a = read_sensor(&dir.join(format!("{name}.a.csv.gz")))?;
        let b = read_sensor(&dir.join(format!("{name}.b.csv.gz")))?;
        let truth: Vec<[f64; 4]> = read_rows::<f64>(&dir.join(format!("{name}.truth.csv.gz")), 5)?
            .iter()
            .map(|v| [v[1], v[2], v[3], v[4]])
            .collect();
        if a.len() != b.len() || a.len() != truth.len() {
            let (na, nb, nt) = (a.len(), b.len(), truth.len());
            return Err(format!("{name}: {na} rows of a, {nb} of b, {nt} of truth"));
        }
        out.push(Trial {
            name: name.clone(),
            dof,
            levers: LeverArms {
                a: lever(name, &m["r_a_m"])?,
                b: lever(name, &m["r_b_m"])?,
            },
            dt: (1.0 / rate) as f32,
            pairs: a.into_iter().zip(b).collect(),
            truth,
        });
    }
    out.sort_by(|x, y| x.name.cmp(&y.name));
    Ok(Some(out))
}
