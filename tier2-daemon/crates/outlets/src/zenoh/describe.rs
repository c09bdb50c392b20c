//! What a suit answers on `etextile/<suit>/config`: enough for a late joiner to know what it is
//! looking at — which sensor sits on which segment and how, the body's dimensions, the filter
//! and every board's calibration.

use fusion::body::BodyDimensions;
use fusion::calibration::CalibrationSet;
use serde::Serialize;

use tier2_pipeline::config::SuitConfig;
use tier2_recording::messages::Quat;

/// One sensor's placement.
#[derive(Debug, Clone, Serialize)]
pub struct PlacementDescription {
    /// Sensor id (0..=15).
    pub id: u8,
    /// Segment it is worn on.
    pub segment: &'static str,
    /// Board frame → segment frame.
    pub board_to_segment: Quat,
}

/// The suit's configuration and calibration, as JSON.
#[derive(Debug, Clone, Serialize)]
pub struct SuitDescription {
    /// The suit's name (its key prefix is `etextile/<suit>`).
    pub suit: String,
    /// The daemon's version.
    pub tier2_version: &'static str,
    /// Packet rate, Hz.
    pub sample_rate_hz: f64,
    /// Orientation filter.
    pub filter: &'static str,
    /// Sensor placements.
    pub sensors: Vec<PlacementDescription>,
    /// Body dimensions, m.
    pub body: BodyDimensions,
    /// Per-board calibration (boards without one run on datasheet values).
    pub calibration: CalibrationSet,
}

impl SuitDescription {
    /// The description of `config` published as `suit`.
    pub fn of(suit: &str, config: &SuitConfig) -> SuitDescription {
        SuitDescription {
            suit: suit.to_string(),
            tier2_version: env!("CARGO_PKG_VERSION"),
            sample_rate_hz: config.sample_rate_hz,
            filter: config.filter.name(),
            sensors: config
                .sensors
                .iter()
                .map(|p| PlacementDescription {
                    id: p.id.get(),
                    segment: p.segment.name(),
                    board_to_segment: Quat::from(p.board_to_segment),
                })
                .collect(),
            body: config.body,
            calibration: config.calibration.clone(),
        }
    }

    /// As the queryable sends it.
    pub fn to_json(&self) -> Vec<u8> {
        // Every field is plain data: serialising cannot fail.
        serde_json::to_vec(self).unwrap_or_default()
    }
}
