//! The suit configuration (`suit.toml`): which sensor is on which segment and how it is
//! mounted, segment lengths, calibration per sensor, the filter and its parameters, recording
//! options. Unknown keys and bad values are refused with the file, the key and the reason.

use std::path::{Path, PathBuf};

use fusion::body::heading::HeadingMode;
use fusion::body::{BodyDimensions, Segment};
use fusion::calibration::{AccelCalibration, CalibrationSet, SensorCalibration};
use fusion::{GyroMapping, KalmanConfig, QuaternionConfig, ThesisConfig};
use nalgebra::UnitQuaternion;
use protocol::SensorId;
use serde::{Deserialize, Serialize};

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

/// Snake-case names of the nine segments, as written in `suit.toml`.
pub const SEGMENT_NAMES: [(&str, Segment); 9] = [
    ("torso", Segment::Torso),
    ("left_upper_arm", Segment::LeftUpperArm),
    ("left_forearm", Segment::LeftForearm),
    ("right_upper_arm", Segment::RightUpperArm),
    ("right_forearm", Segment::RightForearm),
    ("left_thigh", Segment::LeftThigh),
    ("left_shin", Segment::LeftShin),
    ("right_thigh", Segment::RightThigh),
    ("right_shin", Segment::RightShin),
];

/// The name of a segment.
pub fn segment_name(segment: Segment) -> &'static str {
    SEGMENT_NAMES
        .iter()
        .find(|(_, s)| *s == segment)
        .map_or("unknown", |(n, _)| n)
}

/// The file's shape (what serde reads before validation).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
struct RawConfig {
    garment: RawGarment,
    sensor: Vec<RawSensor>,
    body: RawBody,
    filter: RawFilter,
    calibration: RawCalibration,
    recording: RawRecording,
    network: RawNetwork,
}

/// `[network]`.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
struct RawNetwork {
    vmc: Option<String>,
    zenoh: Option<String>,
    zenoh_connect: Vec<String>,
    zenoh_listen: Vec<String>,
}

/// `[body]`: the wearer's stature (`height`, m: segment lengths from Winter's fractions,
/// `BodyDimensions::from_height`) and/or any subset of [`BodyDimensions`]' fields, which win
/// (measured lengths); the rest default. `heading`: where the figure's headings come from
/// (`fusion::body::heading::HeadingMode`: `"compass"`, `"joints"`, `"no-compass"`).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct RawBody {
    heading: HeadingMode,
    height: Option<f32>,
    torso_length: Option<f32>,
    torso_depth: Option<f32>,
    shoulder_width: Option<f32>,
    hip_width: Option<f32>,
    upper_arm: Option<f32>,
    forearm: Option<f32>,
    thigh: Option<f32>,
    shin: Option<f32>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct RawGarment {
    sample_rate_hz: f64,
}

impl Default for RawGarment {
    fn default() -> Self {
        RawGarment {
            sample_rate_hz: 60.0,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    id: i64,
    segment: String,
    #[serde(default)]
    mounting: RawMounting,
}

#[derive(Debug, Clone, Copy, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
struct RawMounting {
    roll_deg: f64,
    pitch_deg: f64,
    yaw_deg: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct RawFilter {
    name: FilterKind,
    // The thesis filter's options; refused with any other filter.
    mapping: Option<String>,
    kalman: Option<bool>,
    kalman_q: Option<f64>,
    kalman_r: Option<f64>,
    // The quaternion filter's parameters (`[filter.quaternion]`, fusion's QuaternionConfig
    // field names); refused with any other filter.
    quaternion: Option<QuaternionConfig>,
}

/// The filter a configuration without `[filter] name` runs: the quaternion filter, far more
/// accurate than the thesis' on real data (docs/results.md, BROAD).
pub const DEFAULT_FILTER: FilterKind = FilterKind::Quaternion;

impl Default for RawFilter {
    fn default() -> Self {
        RawFilter {
            name: DEFAULT_FILTER,
            mapping: None,
            kalman: None,
            kalman_q: None,
            kalman_r: None,
            quaternion: None,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
struct RawCalibration {
    file: Option<PathBuf>,
    sensor: Vec<SensorCalibration>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct RawRecording {
    out: PathBuf,
    raw: bool,
    packets: bool,
    rotate_mib: Option<f64>,
    rotate_minutes: Option<f64>,
}

impl Default for RawRecording {
    fn default() -> Self {
        RawRecording {
            out: PathBuf::from("suit.mcap"),
            raw: true,
            packets: true,
            rotate_mib: None,
            rotate_minutes: None,
        }
    }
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

/// The orientation filters by name (`--filter`, `[filter] name`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FilterKind {
    /// The thesis' filter (ch. 4): eq. 4.6 gyro mapping, compass overwrite, Kalman smoothing.
    Thesis,
    /// The quaternion filter: accelerometer inclination, magnetic-disturbance rejection, gyro
    /// bias estimation.
    Quaternion,
}

impl FilterKind {
    /// Its name on the command line and in the configuration.
    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Thesis => "thesis",
            FilterKind::Quaternion => "quaternion",
        }
    }

    /// The filter with default parameters.
    pub fn with_defaults(self) -> FilterChoice {
        match self {
            FilterKind::Thesis => FilterChoice::Thesis(ThesisConfig::default()),
            FilterKind::Quaternion => FilterChoice::Quaternion(QuaternionConfig::default()),
        }
    }
}

/// Orientation filters the daemon can run, with their parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FilterChoice {
    /// The thesis' filter (ch. 4).
    Thesis(ThesisConfig),
    /// The quaternion filter (accelerometer inclination, magnetic-disturbance rejection, gyro
    /// bias estimation).
    Quaternion(QuaternionConfig),
}

impl FilterChoice {
    /// Which filter it is.
    pub fn kind(&self) -> FilterKind {
        match self {
            FilterChoice::Thesis(_) => FilterKind::Thesis,
            FilterChoice::Quaternion(_) => FilterKind::Quaternion,
        }
    }

    /// Its name.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// A fresh estimator for a sensor with `calibration`: the quaternion filter takes its
    /// inclination from an ADXL345 with a fitted calibration (`tier2 calibrate accel`, 0 g
    /// offsets known to a fraction of a mg) as it is, otherwise with its offsets learnt against
    /// the HMC6343's tilt (datasheet values leave up to ≈ 2.3° per axis;
    /// `QuaternionConfig::compass_inclination`).
    pub fn build_for(
        &self,
        calibration: &SensorCalibration,
    ) -> Box<dyn fusion::OrientationEstimator + Send> {
        match self.quaternion_config_for(calibration) {
            Some(c) => Box::new(fusion::QuaternionFilter::new(c).unwrap_or_default()),
            None => self.build(),
        }
    }

    /// The quaternion filter's parameters for a sensor with `calibration` (`None` for the
    /// thesis filter): a fitted accelerometer is its own inclination reference.
    pub fn quaternion_config_for(
        &self,
        calibration: &SensorCalibration,
    ) -> Option<QuaternionConfig> {
        match self {
            FilterChoice::Quaternion(c) if calibration.accel != AccelCalibration::DATASHEET => {
                Some(QuaternionConfig {
                    compass_inclination: false,
                    ..*c
                })
            }
            FilterChoice::Quaternion(c) => Some(*c),
            FilterChoice::Thesis(_) => None,
        }
    }

    /// A fresh estimator.
    pub fn build(&self) -> Box<dyn fusion::OrientationEstimator + Send> {
        match self {
            FilterChoice::Thesis(c) => Box::new(fusion::ThesisFilter::new(*c).unwrap_or_default()),
            FilterChoice::Quaternion(c) => {
                Box::new(fusion::QuaternionFilter::new(*c).unwrap_or_default())
            }
        }
    }
}

/// Recording options.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingOptions {
    /// Where the recording goes.
    pub out: PathBuf,
    /// Record the raw byte chunks (needed for `tier2 replay`).
    pub raw: bool,
    /// Record every decoded packet.
    pub packets: bool,
    /// Start a new numbered file by size or recorded duration.
    pub rotation: crate::record::Rotation,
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
    /// VMC protocol target, `host:port` (see `crate::network::vmc`).
    pub vmc: Option<String>,
    /// Publish through Zenoh under `etextile/<this name>/…` (see `crate::network::publish`).
    pub zenoh: Option<String>,
    /// Zenoh endpoints to connect to (e.g. `tcp/192.168.1.5:7447`); none: multicast scouting.
    pub zenoh_connect: Vec<String>,
    /// Zenoh endpoints to listen on (default: Zenoh's, any interface, a free port).
    pub zenoh_listen: Vec<String>,
}

impl Default for SuitConfig {
    /// The thesis' garment: sensors 0..=8 on the nine segments in [`SEGMENT_NAMES`] order,
    /// mounted straight, datasheet calibration.
    fn default() -> Self {
        SuitConfig {
            sample_rate_hz: 60.0,
            sensors: SEGMENT_NAMES
                .iter()
                .enumerate()
                .map(|(i, (_, segment))| SensorPlacement {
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
                rotation: crate::record::Rotation::default(),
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
        if segment_name(p.segment) != a.name {
            return Err(format!(
                "sensor {id} was calibrated on {} but is placed on {}: take the body \
                 calibration again (`tier2 calibrate body`)",
                a.name,
                segment_name(p.segment)
            ));
        }
        p.board_to_segment = a
            .rotation()
            .ok_or_else(|| format!("sensor {id}: board_to_segment is not a unit quaternion"))?;
    }
    Ok(())
}

impl SuitConfig {
    /// True when the placements' rotations come from a calibration on the wearer.
    pub fn body_aligned(&self) -> bool {
        !self.calibration.segment.is_empty()
    }

    /// Read and validate `path`.
    pub fn load(path: &Path) -> Result<SuitConfig, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            file: path.to_path_buf(),
            source,
        })?;
        SuitConfig::parse(&text, path)
    }

    /// Parse and validate `text`; `file` names it in errors and anchors relative paths.
    pub fn parse(text: &str, file: &Path) -> Result<SuitConfig, ConfigError> {
        let file_buf = file.to_path_buf();
        let mut unknown = Vec::new();
        let de = toml::Deserializer::new(text);
        let raw: RawConfig = serde_ignored::deserialize(de, |path| unknown.push(path.to_string()))
            .map_err(|e| {
                // `deny_unknown_fields` reports unknown keys too; keep toml's key and position.
                ConfigError::Parse {
                    file: file_buf.clone(),
                    message: e.to_string().trim_end().to_string(),
                }
            })?;
        if let Some(key) = unknown.into_iter().next() {
            return Err(ConfigError::UnknownKey {
                file: file_buf,
                key,
            });
        }
        let bad = |key: String, reason: String| ConfigError::BadValue {
            file: file_buf.clone(),
            key,
            reason,
        };

        let rate = raw.garment.sample_rate_hz;
        if !(rate.is_finite() && rate > 0.0 && rate <= 1000.0) {
            return Err(bad(
                "garment.sample_rate_hz".into(),
                format!("{rate} is not a rate in (0, 1000] Hz"),
            ));
        }

        let mut sensors = Vec::with_capacity(raw.sensor.len());
        for (i, s) in raw.sensor.iter().enumerate() {
            let id = u8::try_from(s.id)
                .ok()
                .and_then(SensorId::new)
                .ok_or_else(|| bad(format!("sensor[{i}].id"), format!("{} is not 0..=15", s.id)))?;
            if sensors.iter().any(|p: &SensorPlacement| p.id == id) {
                return Err(bad(
                    format!("sensor[{i}].id"),
                    format!("sensor {} is listed twice", s.id),
                ));
            }
            let segment = SEGMENT_NAMES
                .iter()
                .find(|(n, _)| *n == s.segment)
                .map(|(_, seg)| *seg)
                .ok_or_else(|| {
                    let names: Vec<&str> = SEGMENT_NAMES.iter().map(|(n, _)| *n).collect();
                    bad(
                        format!("sensor[{i}].segment"),
                        format!(
                            "unknown segment {:?}; expected one of {}",
                            s.segment,
                            names.join(", ")
                        ),
                    )
                })?;
            if let Some(other) = sensors
                .iter()
                .find(|p: &&SensorPlacement| p.segment == segment)
            {
                return Err(bad(
                    format!("sensor[{i}].segment"),
                    format!("{} already carries sensor {}", s.segment, other.id.get()),
                ));
            }
            let m = s.mounting;
            if ![m.roll_deg, m.pitch_deg, m.yaw_deg]
                .iter()
                .all(|a| a.is_finite())
            {
                return Err(bad(
                    format!("sensor[{i}].mounting"),
                    "angles must be finite numbers of degrees".into(),
                ));
            }
            sensors.push(SensorPlacement {
                id,
                segment,
                board_to_segment: UnitQuaternion::from_euler_angles(
                    (m.roll_deg as f32).to_radians(),
                    (m.pitch_deg as f32).to_radians(),
                    (m.yaw_deg as f32).to_radians(),
                ),
            });
        }
        if sensors.is_empty() {
            sensors = SuitConfig::default().sensors;
        }

        let b = &raw.body;
        if let Some(h) = b.height {
            if !(h.is_finite() && (0.5..=2.5).contains(&h)) {
                return Err(bad(
                    "body.height".into(),
                    format!("{h} m is not a stature in [0.5, 2.5] m"),
                ));
            }
        }
        let d = b
            .height
            .map(BodyDimensions::from_height)
            .unwrap_or_default();
        let body = BodyDimensions {
            torso_length: b.torso_length.unwrap_or(d.torso_length),
            torso_depth: b.torso_depth.unwrap_or(d.torso_depth),
            shoulder_width: b.shoulder_width.unwrap_or(d.shoulder_width),
            hip_width: b.hip_width.unwrap_or(d.hip_width),
            upper_arm: b.upper_arm.unwrap_or(d.upper_arm),
            forearm: b.forearm.unwrap_or(d.forearm),
            thigh: b.thigh.unwrap_or(d.thigh),
            shin: b.shin.unwrap_or(d.shin),
        };
        for (key, v) in [
            ("torso_length", body.torso_length),
            ("torso_depth", body.torso_depth),
            ("shoulder_width", body.shoulder_width),
            ("hip_width", body.hip_width),
            ("upper_arm", body.upper_arm),
            ("forearm", body.forearm),
            ("thigh", body.thigh),
            ("shin", body.shin),
        ] {
            if !(v.is_finite() && v > 0.0 && v < 3.0) {
                return Err(bad(
                    format!("body.{key}"),
                    format!("{v} m is not a length in (0, 3) m"),
                ));
            }
        }

        let f = &raw.filter;
        if f.quaternion.is_some() && f.name != FilterKind::Quaternion {
            return Err(bad(
                "filter.quaternion".into(),
                format!(
                    "applies to the quaternion filter only, and filter.name is {:?}",
                    f.name.name()
                ),
            ));
        }
        if f.name != FilterKind::Thesis {
            for (key, set) in [
                ("mapping", f.mapping.is_some()),
                ("kalman", f.kalman.is_some()),
                ("kalman_q", f.kalman_q.is_some()),
                ("kalman_r", f.kalman_r.is_some()),
            ] {
                if set {
                    return Err(bad(
                        format!("filter.{key}"),
                        format!(
                            "applies to the thesis filter only, and filter.name is {:?}",
                            f.name.name()
                        ),
                    ));
                }
            }
        }
        let filter = match f.name {
            FilterKind::Thesis => {
                let mapping = match f.mapping.as_deref().unwrap_or("thesis") {
                    "thesis" => GyroMapping::Thesis,
                    "exact_zyx" => GyroMapping::ExactZyx,
                    other => {
                        return Err(bad(
                            "filter.mapping".into(),
                            format!("unknown mapping {other:?}; expected thesis or exact_zyx"),
                        ))
                    }
                };
                let kalman = KalmanConfig {
                    q: f.kalman_q.map_or(KalmanConfig::DEFAULT.q, |q| q as f32),
                    r: f.kalman_r.map_or(KalmanConfig::DEFAULT.r, |r| r as f32),
                    p0: KalmanConfig::DEFAULT.p0,
                };
                let use_kalman = f.kalman.unwrap_or(true);
                if use_kalman && !kalman.is_valid() {
                    return Err(bad(
                        "filter.kalman_q".into(),
                        format!(
                            "Q = {}, R = {}: need finite Q >= 0 and R > 0",
                            kalman.q, kalman.r
                        ),
                    ));
                }
                FilterChoice::Thesis(ThesisConfig {
                    mapping,
                    kalman: use_kalman.then_some(kalman),
                })
            }
            FilterKind::Quaternion => {
                let q = f.quaternion.unwrap_or_default();
                if !q.is_valid() {
                    return Err(bad(
                        "filter.quaternion".into(),
                        "every time constant, threshold and standard deviation must be finite \
                         and positive, mag_rejection_factor at least 1 and compass_dip_deg \
                         within ±85°"
                            .into(),
                    ));
                }
                FilterChoice::Quaternion(q)
            }
        };

        let mut calibration = CalibrationSet::default();
        if let Some(cal_file) = &raw.calibration.file {
            let cal_path = file.parent().map_or(cal_file.clone(), |d| d.join(cal_file));
            let text = std::fs::read_to_string(&cal_path).map_err(|e| {
                bad(
                    "calibration.file".into(),
                    format!("cannot read {}: {e}", cal_path.display()),
                )
            })?;
            calibration = parse_calibration(&text, &cal_path)?;
        }
        // Inline entries: the same checks, named by their place in this file.
        let inline = CalibrationSet {
            sensor: raw.calibration.sensor.clone(),
            segment: Vec::new(),
        };
        if let Err((i, e)) = inline.validate() {
            return Err(bad(format!("calibration.sensor[{i}]"), e.to_string()));
        }
        for cal in &raw.calibration.sensor {
            calibration.insert(*cal);
        }

        let mut rotation = crate::record::Rotation::default();
        if let Some(mib) = raw.recording.rotate_mib {
            if !(mib.is_finite() && mib >= 1.0) {
                return Err(bad(
                    "recording.rotate_mib".into(),
                    format!("{mib} MiB: a file must be allowed at least 1 MiB"),
                ));
            }
            rotation.max_bytes = Some((mib * 1024.0 * 1024.0) as u64);
        }
        if let Some(min) = raw.recording.rotate_minutes {
            if !(min.is_finite() && min >= 1.0 / 60.0) {
                return Err(bad(
                    "recording.rotate_minutes".into(),
                    format!("{min} minutes: a file must span at least one second"),
                ));
            }
            rotation.max_duration_ns = Some((min * 60e9) as u64);
        }

        if let Some(vmc) = &raw.network.vmc {
            // Resolution waits for the run (DNS may not be up yet); the shape is checked here.
            let port = vmc.rsplit_once(':').map(|(h, p)| (h, p.parse::<u16>()));
            if !matches!(port, Some((h, Ok(p))) if !h.is_empty() && p != 0) {
                return Err(bad(
                    "network.vmc".into(),
                    format!("`{vmc}` is not host:port (e.g. 127.0.0.1:39539)"),
                ));
            }
        }

        apply_alignment(&mut sensors, &calibration).map_err(|reason| {
            bad(
                "calibration.file".into(),
                format!("its [[segment]] alignment: {reason}"),
            )
        })?;

        if let Some(name) = &raw.network.zenoh {
            crate::network::keys::check_suit_name(name)
                .map_err(|reason| bad("network.zenoh".into(), reason))?;
        }
        for (key, endpoints) in [
            ("network.zenoh_connect", &raw.network.zenoh_connect),
            ("network.zenoh_listen", &raw.network.zenoh_listen),
        ] {
            for e in endpoints {
                crate::network::keys::check_endpoint(e)
                    .map_err(|reason| bad(key.into(), reason))?;
            }
        }

        Ok(SuitConfig {
            sample_rate_hz: rate,
            sensors,
            body,
            heading: raw.body.heading,
            filter,
            calibration,
            recording: RecordingOptions {
                out: raw.recording.out,
                raw: raw.recording.raw,
                packets: raw.recording.packets,
                rotation,
            },
            network: NetworkOptions {
                vmc: raw.network.vmc,
                zenoh: raw.network.zenoh,
                zenoh_connect: raw.network.zenoh_connect,
                zenoh_listen: raw.network.zenoh_listen,
            },
        })
    }

    /// The placement of sensor `id`, if configured.
    pub fn placement(&self, id: SensorId) -> Option<&SensorPlacement> {
        self.sensors.iter().find(|s| s.id == id)
    }
}
