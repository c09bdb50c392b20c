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
//! ```

use protocol::SensorId;
use serde::{Deserialize, Serialize};
use std::vec::Vec;

use super::SensorCalibration;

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
