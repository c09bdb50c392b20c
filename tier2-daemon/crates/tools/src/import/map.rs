//! The map of `tier2 import`: which file of a recording is which body segment, and what is
//! known of how its sensor sits on it (docs/body.md, "The map").
//!
//! ```toml
//! [[sensor]]
//! file = "imu_pelvis.csv"   # in the recording's folder; `.gz` beside it is found too
//! segment = "pelvis"
//! along = "+x"              # optional: sensor axis along the segment, pointing proximally
//! front = "-z"              # optional: sensor axis pointing anterior (out of the body's front)
//! ```
//!
//! Files of the folder the map does not name are not read.

use std::path::Path;

use anyhow::{bail, Context, Result};
use nalgebra::Vector3;
use serde::Deserialize;

/// The segments `tier2 import` knows: the garment's nine (`fusion::body::Segment` names) and the
/// pelvis, which the thesis garment does not have (hip angles are thigh relative to pelvis
/// in biomechanics, Wu et al. 2002).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BodyPart {
    /// The pelvis (sacrum).
    Pelvis,
    /// One of the garment's nine.
    Garment(fusion::body::Segment),
}

impl BodyPart {
    /// Its name in a map.
    pub fn name(self) -> &'static str {
        match self {
            BodyPart::Pelvis => "pelvis",
            BodyPart::Garment(s) => s.name(),
        }
    }

    fn from_name(name: &str) -> Option<BodyPart> {
        if name == "pelvis" {
            return Some(BodyPart::Pelvis);
        }
        fusion::body::Segment::from_name(name).map(BodyPart::Garment)
    }
}

/// One sensor of the map.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorEntry {
    /// File name in the recording's folder, as the map gives it.
    pub file: String,
    /// The segment it is on.
    pub part: BodyPart,
    /// Unit sensor axis along the segment, pointing proximally, if known.
    pub along: Option<Vector3<f64>>,
    /// Unit sensor axis pointing anterior, if known.
    pub front: Option<Vector3<f64>>,
}

/// A parsed, checked map.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorMap {
    /// The sensors, in the map's order.
    pub sensors: Vec<SensorEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMap {
    sensor: Vec<RawSensor>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    file: String,
    segment: String,
    along: Option<String>,
    front: Option<String>,
}

/// `"+x"`, `"-z"` … as a unit vector of the sensor frame.
fn axis(text: &str) -> Option<Vector3<f64>> {
    let t = text.trim();
    let (sign, name) = match t.as_bytes().first() {
        Some(b'+') => (1.0, &t[1..]),
        Some(b'-') => (-1.0, &t[1..]),
        _ => (1.0, t),
    };
    let v = match name {
        "x" => Vector3::x(),
        "y" => Vector3::y(),
        "z" => Vector3::z(),
        _ => return None,
    };
    Some(v * sign)
}

impl SensorMap {
    /// Parse map text; `origin` names it in errors (a path).
    pub fn parse(text: &str, origin: &str) -> Result<SensorMap> {
        // toml's message says the line and column.
        let raw: RawMap = toml::from_str(text).with_context(|| format!("in the map {origin}"))?;
        let mut sensors = Vec::with_capacity(raw.sensor.len());
        for (i, s) in raw.sensor.iter().enumerate() {
            let at = format!("map {origin}, [[sensor]] #{} (file `{}`)", i + 1, s.file);
            let Some(part) = BodyPart::from_name(s.segment.trim()) else {
                bail!(
                    "{at}: unknown segment `{}`; known: pelvis, {}",
                    s.segment,
                    fusion::body::Segment::ALL.map(|s| s.name()).join(", ")
                );
            };
            let hint = |name: &str, v: &Option<String>| -> Result<Option<Vector3<f64>>> {
                match v {
                    None => Ok(None),
                    Some(t) => match axis(t) {
                        Some(a) => Ok(Some(a)),
                        None => bail!("{at}: `{name} = \"{t}\"` is not a sensor axis (+x, -x, +y, -y, +z or -z)"),
                    },
                }
            };
            let along = hint("along", &s.along)?;
            let front = hint("front", &s.front)?;
            if let (Some(a), Some(f)) = (along, front) {
                if a.dot(&f).abs() > 0.5 {
                    bail!(
                        "{at}: `along` and `front` are the same axis; they must be perpendicular"
                    );
                }
            }
            if s.file.trim().is_empty() || s.file.contains('/') || s.file.contains('\\') {
                bail!(
                    "{at}: `file` must name a file in the recording's folder, without a directory"
                );
            }
            if let Some(prev) = sensors.iter().find(|e: &&SensorEntry| e.part == part) {
                bail!(
                    "{at}: segment `{}` is already given to `{}`; one sensor per segment",
                    part.name(),
                    prev.file
                );
            }
            if sensors.iter().any(|e: &SensorEntry| e.file == s.file) {
                bail!("{at}: the file is mapped twice");
            }
            sensors.push(SensorEntry {
                file: s.file.clone(),
                part,
                along,
                front,
            });
        }
        if sensors.is_empty() {
            bail!("map {origin}: no [[sensor]] entries");
        }
        Ok(SensorMap { sensors })
    }

    /// Read and parse a map file.
    pub fn load(path: &Path) -> Result<SensorMap> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read the map {}", path.display()))?;
        SensorMap::parse(&text, &path.display().to_string())
    }

    /// The entry of a segment.
    pub fn get(&self, part: BodyPart) -> Option<&SensorEntry> {
        self.sensors.iter().find(|e| e.part == part)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fusion::body::Segment;

    #[test]
    fn parses_hints_and_refuses_bad_entries() {
        let m = SensorMap::parse(
            "[[sensor]]\nfile = \"a.csv\"\nsegment = \"pelvis\"\nalong = \"+x\"\nfront = \"-z\"\n\
             [[sensor]]\nfile = \"b.csv\"\nsegment = \"left_thigh\"\n",
            "m.toml",
        )
        .unwrap();
        assert_eq!(m.sensors.len(), 2);
        assert_eq!(m.sensors[0].front, Some(-Vector3::z()));
        assert_eq!(
            m.get(BodyPart::Garment(Segment::LeftThigh)).unwrap().along,
            None
        );
        let err = |t: &str| format!("{:#}", SensorMap::parse(t, "m.toml").unwrap_err());
        let e = err("[[sensor]]\nfile = \"a.csv\"\nsegment = \"tail\"\n");
        assert!(
            e.contains("m.toml") && e.contains("unknown segment `tail`"),
            "{e}"
        );
        let e = err("[[sensor]]\nfile = \"a.csv\"\nsegment = \"pelvis\"\nalong = \"up\"\n");
        assert!(e.contains("`along = \"up\"`"), "{e}");
        let e = err(
            "[[sensor]]\nfile = \"a.csv\"\nsegment = \"pelvis\"\nalong = \"x\"\nfront = \"-x\"\n",
        );
        assert!(e.contains("perpendicular"), "{e}");
        let e = err("[[sensor]]\nfile = \"a.csv\"\nsegment = \"pelvis\"\n[[sensor]]\nfile = \"b.csv\"\nsegment = \"pelvis\"\n");
        assert!(e.contains("already given to `a.csv`"), "{e}");
        // A TOML syntax error names the line.
        let e = err("[[sensor]]\nfile = \"a.csv\"\nsegment = pelvis\n");
        assert!(e.contains("m.toml") && e.contains("line 3"), "{e}");
        let e = err("[[sensor]]\nfile = \"a.csv\"\nsegment = \"pelvis\"\nwhere = 1\n");
        assert!(e.contains("where"), "{e}");
    }
}
