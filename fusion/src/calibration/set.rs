//! A garment's calibration, one entry per sensor id, serialisable with serde (TOML, JSON, …).
//!
//! ```
//! use fusion::calibration::{CalibrationSet, SensorCalibration};
//! use protocol::SensorId;
//!
//! let mut set = CalibrationSet::default();
//! set.insert(SensorCalibration::datasheet(SensorId::new(3).unwrap()));
//! let text = toml::to_string(&set).unwrap();
//! let back: CalibrationSet = toml::from_str(&text).unwrap();
//! assert_eq!(back, set);
//! assert!(back.validate().is_ok());
//! // An id beyond the header's four bits is caught after loading.
//! let bad: CalibrationSet = toml::from_str("[[sensor]]\nid = 16\n").unwrap();
//! assert!(bad.validate().is_err());
//! ```

use protocol::SensorId;
use serde::{Deserialize, Serialize};
use std::vec::Vec;

use super::{InvalidCalibration, SensorCalibration};

/// Calibrations of a garment's boards. Serialises as an array of tables (`[[sensor]]` in TOML),
/// kept sorted by id.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CalibrationSet {
    /// One entry per board.
    #[serde(default)]
    pub sensor: Vec<SensorCalibration>,
    /// Each board's rotation to the segment it is worn on, from a calibration on the wearer
    /// (`tier2 calibrate body`; `[[segment]]` tables), one entry per board.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segment: Vec<SegmentAlignment>,
}

/// One board's rotation to its segment as found on the wearer ([`crate::body::alignment`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentAlignment {
    /// The board.
    pub id: SensorId,
    /// The segment it was worn on when calibrated (snake case, as in the suit configuration).
    pub name: String,
    /// Which stages found it (e.g. `N-pose + T-pose + functional`).
    pub stage: String,
    /// `board_to_segment` (board axes → segment axes) as a unit quaternion `[w, x, y, z]`.
    pub board_to_segment: [f32; 4],
}

impl SegmentAlignment {
    /// The rotation, if `board_to_segment` is a finite quaternion of length 1 (± 10⁻³).
    pub fn rotation(&self) -> Option<nalgebra::UnitQuaternion<f32>> {
        let [w, x, y, z] = self.board_to_segment;
        let q = nalgebra::Quaternion::new(w, x, y, z);
        let n = q.norm();
        (n.is_finite() && (n - 1.0).abs() <= 1e-3)
            .then(|| nalgebra::UnitQuaternion::from_quaternion(q))
    }
}

impl CalibrationSet {
    /// Board `id`'s calibration, if present.
    pub fn get(&self, id: SensorId) -> Option<&SensorCalibration> {
        self.sensor.iter().find(|s| s.id == id)
    }

    /// Board `id`'s calibration, or datasheet values.
    pub fn get_or_datasheet(&self, id: SensorId) -> SensorCalibration {
        self.get(id)
            .copied()
            .unwrap_or_else(|| SensorCalibration::datasheet(id))
    }

    /// Check every entry and that no id appears twice; the first problem found (index into
    /// `sensor`, then into `segment` for [`InvalidCalibration::Alignment`]).
    pub fn validate(&self) -> Result<(), (usize, InvalidCalibration)> {
        for (i, s) in self.sensor.iter().enumerate() {
            s.validate().map_err(|e| (i, e))?;
            if self.sensor[..i].iter().any(|o| o.id == s.id) {
                return Err((i, InvalidCalibration::SensorId(s.id.get())));
            }
        }
        self.validate_segments()
    }

    /// Check the `segment` entries: ids within 0..=15, unit quaternions, no id twice.
    pub fn validate_segments(&self) -> Result<(), (usize, InvalidCalibration)> {
        for (i, a) in self.segment.iter().enumerate() {
            let id = a.id.get();
            if SensorId::new(id).is_none() || self.segment[..i].iter().any(|o| o.id == a.id) {
                return Err((i, InvalidCalibration::SensorId(id)));
            }
            if a.rotation().is_none() {
                return Err((i, InvalidCalibration::Alignment(id)));
            }
        }
        Ok(())
    }

    /// Board `id`'s alignment to its segment, if calibrated.
    pub fn alignment(&self, id: SensorId) -> Option<&SegmentAlignment> {
        self.segment.iter().find(|s| s.id == id)
    }

    /// Add or replace a board's alignment.
    pub fn insert_alignment(&mut self, a: SegmentAlignment) {
        match self.segment.iter_mut().find(|s| s.id == a.id) {
            Some(s) => *s = a,
            None => {
                self.segment.push(a);
                self.segment.sort_by_key(|s| s.id);
            }
        }
    }

    /// Add or replace an entry.
    pub fn insert(&mut self, cal: SensorCalibration) {
        match self.sensor.iter_mut().find(|s| s.id == cal.id) {
            Some(s) => *s = cal,
            None => {
                self.sensor.push(cal);
                self.sensor.sort_by_key(|s| s.id);
            }
        }
    }
}
