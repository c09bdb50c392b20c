//! The suit configuration (`suit.toml`): which sensor is on which segment and how it is
//! mounted, segment lengths, calibration per sensor, the filter and its parameters, recording
//! options. Unknown keys and bad values are refused with the file, the key and the reason.

//!
//! - [`filter`]: the filters by name and their parameters;
//! - [`parse`]: the file's shape and its validation;
//! - [`network`]: the checks of what `[network]` names.

pub mod filter;
pub mod network;
mod parse;

use std::path::{Path, PathBuf};

use fusion::body::heading::HeadingMode;
use fusion::body::{BodyDimensions, Segment};
use fusion::calibration::CalibrationSet;
use fusion::QuaternionConfig;
use nalgebra::UnitQuaternion;
use protocol::SensorId;

pub use filter::{FilterChoice, FilterKind, DEFAULT_FILTER};

/// Why a configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// TOML syntax or a value of the wrong type (the message names key and line).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// toml's description, with key path and position.
        message: String,
    },
    /// A key this version does not know.
    #[error("{file}: unknown key `{key}`")]
    UnknownKey {
        /// The file.
        file: PathBuf,
        /// Dotted path of the key.
        key: String,
    },
    /// A value of the right type but unusable.
    #[error("{file}: `{key}`: {reason}")]
    BadValue {
        /// The file.
        file: PathBuf,
        /// Dotted path of the key.
        key: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// One sensor's place on the body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorPlacement {
    /// Board id.
    pub id: SensorId,
    /// Segment it is sewn onto.
    pub segment: Segment,
    /// The board's axes expressed in the segment frame (identity: board x along the limb,
    /// board z out of the front of the body): `Rz(yaw)·Ry(pitch)·Rx(roll)` of the
    /// `sensor.mounting` angles, about the segment's own axes. The segment's orientation is
    /// the board's times the inverse of this.
    pub board_to_segment: UnitQuaternion<f32>,
}

#[derive(Debug, Clone, PartialEq)]
/// Recording options.
pub struct RecordingOptions {
    /// Where the recording goes.
    pub out: PathBuf,
    /// Record the raw byte chunks (needed for `tier2 replay`).
    pub raw: bool,
    /// Record every decoded packet.
    pub packets: bool,
    /// Start a new numbered file by size or recorded duration.
    pub rotation: Rotation,
}

/// A validated suit configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct SuitConfig {
    /// Data packets per second assumed until a sensor announces its rate.
    pub sample_rate_hz: f64,
    /// The sensors, in file order.
    pub sensors: Vec<SensorPlacement>,
    /// Segment lengths.
    pub body: BodyDimensions,
    /// Where the figure's headings come from (`[body] heading`).
    pub heading: HeadingMode,
    /// Filter.
    pub filter: FilterChoice,
    /// Calibration per sensor.
    pub calibration: CalibrationSet,
    /// Recording.
    pub recording: RecordingOptions,
    /// What goes out on the network.
    pub network: NetworkOptions,
}

/// `[network]`: what the suit sends to other programs (off unless named).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NetworkOptions {
    /// VMC protocol target, `host:port` (the outlets' VMC sink).
    pub vmc: Option<String>,
    /// Publish through Zenoh under `etextile/<this name>/…` (the outlets' Zenoh publisher).
    pub zenoh: Option<String>,
    /// Zenoh endpoints to connect to (e.g. `tcp/192.168.1.5:7447`); none: multicast scouting.
    pub zenoh_connect: Vec<String>,
    /// Zenoh endpoints to listen on (default: Zenoh's, any interface, a free port).
    pub zenoh_listen: Vec<String>,
}

impl Default for SuitConfig {
    /// The thesis' garment: sensors 0..=8 on the nine segments in [`Segment::ALL`] order,
    /// mounted straight, datasheet calibration.
    fn default() -> Self {
        SuitConfig {
            sample_rate_hz: 60.0,
            sensors: Segment::ALL
                .iter()
                .enumerate()
                .map(|(i, segment)| SensorPlacement {
                    id: SensorId::from_nibble(i as u8),
                    segment: *segment,
                    board_to_segment: UnitQuaternion::identity(),
                })
                .collect(),
            body: BodyDimensions::default(),
            heading: HeadingMode::Compass,
            filter: FilterChoice::Quaternion(QuaternionConfig::default()),
            calibration: CalibrationSet::default(),
            recording: RecordingOptions {
                out: PathBuf::from("suit.mcap"),
                raw: true,
                packets: true,
                rotation: Rotation::default(),
            },
            network: NetworkOptions::default(),
        }
    }
}

/// Parse and validate a calibration file (`[[sensor]]` tables, as `tier2 calibrate` writes):
/// unknown keys (a typo, or a suit configuration given in its place), ids above 15, duplicate
/// ids and non-finite or zero sensitivities are refused, naming the file and the entry.
pub fn parse_calibration(text: &str, file: &Path) -> Result<CalibrationSet, ConfigError> {
    let mut unknown = Vec::new();
    let de = toml::Deserializer::new(text);
    let set: CalibrationSet = serde_ignored::deserialize(de, |path| unknown.push(path.to_string()))
        .map_err(|e| ConfigError::Parse {
            file: file.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
    if let Some(key) = unknown.into_iter().next() {
        return Err(ConfigError::UnknownKey {
            file: file.to_path_buf(),
            key,
        });
    }
    if let Err((i, e)) = set.validate_segments() {
        return Err(ConfigError::BadValue {
            file: file.to_path_buf(),
            key: format!("segment[{i}]"),
            reason: e.to_string(),
        });
    }
    if let Err((i, e)) = set.validate() {
        return Err(ConfigError::BadValue {
            file: file.to_path_buf(),
            key: format!("sensor[{i}]"),
            reason: e.to_string(),
        });
    }
    Ok(set)
}

/// Put the calibration's board-to-segment rotations (`tier2 calibrate body`) into the
/// placements they belong to, replacing the configured mountings. An entry for a board the
/// placements lack, or taken with the board on another segment, is refused: the calibration
/// belongs to another garment or wearing, and must be taken again.
pub fn apply_alignment(
    sensors: &mut [SensorPlacement],
    calibration: &CalibrationSet,
) -> Result<(), String> {
    for a in &calibration.segment {
        let id = a.id.get();
        let Some(p) = sensors.iter_mut().find(|p| p.id == a.id) else {
            return Err(format!(
                "sensor {id} is calibrated on {} but the configuration does not place it",
                a.name
            ));
        };
        if p.segment.name() != a.name {
            return Err(format!(
                "sensor {id} was calibrated on {} but is placed on {}: take the body \
                 calibration again (`tier2 calibrate body`)",
                a.name,
                p.segment.name()
            ));
        }
        p.board_to_segment = a
            .rotation()
            .ok_or_else(|| format!("sensor {id}: board_to_segment is not a unit quaternion"))?;
    }
    Ok(())
}

/// When a recording moves on to a new file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Rotation {
    /// Start a new file once the current one reaches this many bytes.
    pub max_bytes: Option<u64>,
    /// Start a new file once the current one spans this much recorded time, ns.
    pub max_duration_ns: Option<u64>,
}

impl Rotation {
    /// True when neither limit is set.
    pub fn is_off(&self) -> bool {
        self.max_bytes.is_none() && self.max_duration_ns.is_none()
    }
}
