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

    /// Check every entry and that no id appears twice; the first problem found.
    pub fn validate(&self) -> Result<(), (usize, InvalidCalibration)> {
        for (i, s) in self.sensor.iter().enumerate() {
            s.validate().map_err(|e| (i, e))?;
            if self.sensor[..i].iter().any(|o| o.id == s.id) {
                return Err((i, InvalidCalibration::SensorId(s.id.get())));
            }
        }
        Ok(())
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
