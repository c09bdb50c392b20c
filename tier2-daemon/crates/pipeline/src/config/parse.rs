//! `suit.toml` as written (the `Raw*` shapes serde reads) and its validation into a
//! [`SuitConfig`]: unknown keys and bad values refused with the file, the key and the reason.

use std::path::{Path, PathBuf};

use fusion::body::heading::HeadingMode;
use fusion::body::{BodyDimensions, Segment};
use fusion::calibration::{CalibrationSet, SensorCalibration};
use fusion::{GyroMapping, KalmanConfig, QuaternionConfig, ThesisConfig};
use nalgebra::UnitQuaternion;
use protocol::SensorId;
use serde::Deserialize;

use super::filter::{FilterChoice, FilterKind, DEFAULT_FILTER};
use super::network::{check_endpoint, check_suit_name};
use super::{
    apply_alignment, parse_calibration, ConfigError, NetworkOptions, RecordingOptions, Rotation,
    SensorPlacement, SuitConfig,
};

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
            let segment = Segment::from_name(&s.segment).ok_or_else(|| {
                let names = Segment::ALL.map(Segment::name);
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

        let mut rotation = Rotation::default();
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
            check_suit_name(name).map_err(|reason| bad("network.zenoh".into(), reason))?;
        }
        for (key, endpoints) in [
            ("network.zenoh_connect", &raw.network.zenoh_connect),
            ("network.zenoh_listen", &raw.network.zenoh_listen),
        ] {
            for e in endpoints {
                check_endpoint(e).map_err(|reason| bad(key.into(), reason))?;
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
