//! The `tier2` command line. The command and flag names are the interface (issue 6): keep them.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// Tier-2 daemon of the e-textile motion-capture garment: serial frames in, orientations, a
/// stick figure and an MCAP recording out.
#[derive(Debug, Clone, PartialEq, Parser)]
#[command(name = "tier2", version, about)]
pub struct Cli {
    /// Log filter (tracing's EnvFilter syntax), e.g. `info` or `tier2_daemon=debug`; without it,
    /// the `TIER2_LOG` environment variable.
    #[arg(long, global = true, default_value = "info")]
    pub log: String,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Clone, PartialEq, Subcommand)]
pub enum Command {
    /// Simulate the whole garment through the same pipeline and report accuracy against truth.
    Simulate(SimulateArgs),
    /// The live daemon: read one or more bridge serial ports.
    Run(RunArgs),
    /// Re-run a raw capture, or an MCAP recording's raw channel, through the pipeline.
    Replay(ReplayArgs),
    /// Print the frames of a raw capture (or stdin) and the decoder's counters.
    Decode(DecodeArgs),
    /// Offline orientation for any IMU log (CSV in, quaternion CSV out).
    Fuse(FuseArgs),
    /// Relative orientation of two IMUs across a joint, magnetometer-free (two CSVs in).
    Joint(JointArgs),
    /// A folder of per-sensor IMU CSVs and a map of file → segment become a body: joint
    /// angles (CSV) and an MCAP recording.
    Import(ImportArgs),
    /// Measure throughput, latency and memory on this machine.
    Bench(BenchArgs),
    /// Calibrate one sensor's accelerometer, gyros or compass from a recording of still poses.
    Calibrate(CalibrateArgs),
    /// Export a recording as a BVH animation, a tidy CSV or its bridge bytes (a raw capture).
    Export(ExportArgs),
    /// Draw a recording's limb vectors, errors and stick figures as SVG figures.
    Plot(PlotArgs),
    /// Reproduce the thesis' ch. 5 tables on the simulated rigs (real firmware, wire, pipeline).
    Reproduce,
    /// Rewrite a recording cut short (a killed daemon) as a complete, indexed MCAP file.
    Recover(RecoverArgs),
    /// Record every suit publishing through Zenoh into one MCAP, with one live view of all.
    Studio(StudioArgs),
}

/// `tier2 studio`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct StudioArgs {
    /// Recording to write (topics `/<suit>/…`).
    #[arg(long, default_value = "studio.mcap")]
    pub out: PathBuf,
    /// Record only this suit (repeatable; default: every suit seen).
    #[arg(long = "suit", value_name = "NAME")]
    pub suits: Vec<String>,
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to (repeatable; none: multicast scouting on the LAN).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Serve the Foxglove WebSocket protocol on ADDR:PORT: every performer, side by side.
    #[arg(long, value_name = "ADDR:PORT")]
    pub live: Option<String>,
    /// Allow `--live` to bind an address other than loopback.
    #[arg(long)]
    pub live_allow_remote: bool,
    /// Stop after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Metres between performers in the live view and the recorded scenes (east).
    #[arg(long, default_value_t = 1.5)]
    pub spacing: f32,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `tier2 recover`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct RecoverArgs {
    /// The damaged or unfinished recording.
    pub input: PathBuf,
    /// The recovered file (never the input).
    pub output: PathBuf,
}

/// `tier2 calibrate`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct CalibrateArgs {
    /// What to calibrate.
    #[arg(value_enum)]
    pub kind: tier2_tools::calibrate::CalibrateKind,
    /// A tier2 MCAP recording or a raw capture of bridge bytes, of still poses.
    #[arg(long)]
    pub input: PathBuf,
    /// Sensor id (0..=15); not for `body`, which calibrates every board.
    #[arg(long)]
    pub sensor: Option<u8>,
    /// `body`: suit configuration (which board is on which segment, the mountings as sewn).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// `body`: poses only, no functional step (bow, elbow and knee movements).
    #[arg(long)]
    pub no_functional: bool,
    /// `body`: shortest still stretch taken for a pose, s.
    #[arg(long, default_value_t = tier2_tools::calibrate::body::DEFAULT_STILL_S)]
    pub still: f64,
    /// `body`: use the N-pose holding this time (s from the recording's first estimate)
    /// instead of the last one before the T-pose.
    #[arg(long, value_name = "SECONDS")]
    pub npose_at: Option<f64>,
    /// Calibration file to merge the result into (other sensors and parts are kept).
    #[arg(long, default_value = "calib.toml")]
    pub out: PathBuf,
    /// Accelerometer model: 6 (sensitivity, offset) or 9 (plus cross-axis terms).
    #[arg(long, default_value_t = tier2_tools::calibrate::DEFAULT_PARAMS)]
    pub params: u8,
    /// Still window, s.
    #[arg(long, default_value_t = tier2_tools::calibrate::DEFAULT_WINDOW_S)]
    pub window: f64,
    /// Largest 4x gyro standard deviation in a still window, counts.
    #[arg(long, default_value_t = tier2_tools::calibrate::DEFAULT_GYRO_SD)]
    pub gyro_sd: f64,
    /// Largest accelerometer standard deviation in a still window, counts.
    #[arg(long, default_value_t = tier2_tools::calibrate::DEFAULT_ACCEL_SD)]
    pub accel_sd: f64,
    /// Packet rate of a capture without times, Hz (default: the announced rate, else 60).
    #[arg(long)]
    pub rate: Option<f64>,
}

/// `tier2 export`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct ExportArgs {
    /// Output format.
    #[arg(value_enum)]
    pub format: tier2_tools::export::ExportFormat,
    /// A tier2 MCAP recording.
    pub input: PathBuf,
    /// File to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Suit configuration (segment lengths, mountings; default: the built-in garment).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Export the simulation's ground truth instead of the estimates.
    #[arg(long)]
    pub truth: bool,
    /// In a studio's recording (`tier2 studio`), the suit to read (its topics `/NAME/…`).
    #[arg(long, value_name = "NAME")]
    pub suit: Option<String>,
}

/// `tier2 plot`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct PlotArgs {
    /// A tier2 MCAP recording.
    pub input: PathBuf,
    /// Directory for the figures.
    #[arg(long)]
    pub out: PathBuf,
    /// Instants for stick figures, s from the recording's first estimate (default: a quarter,
    /// half and three quarters through).
    #[arg(long, value_delimiter = ',')]
    pub at: Vec<f64>,
    /// Suit configuration (segment lengths, mountings; default: the built-in garment).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// In a studio's recording (`tier2 studio`), the suit to read (its topics `/NAME/…`).
    #[arg(long, value_name = "NAME")]
    pub suit: Option<String>,
}

/// `tier2 bench`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct BenchArgs {
    /// Print one JSON object (keys name the measurements) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Runs of each measurement; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
}

/// `tier2 fuse`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct FuseArgs {
    /// IMU log: CSV (or gzip-compressed CSV) with a header naming `gx,gy,gz` (rad/s),
    /// `ax,ay,az` (m/s²) and optionally a time column (`t`/`t_s` s, `t_ms`, `t_us`, `t_ns`, …)
    /// and `mx,my,mz` (µT), in any order (other columns are ignored); `-` for stdin.
    #[arg(long)]
    pub imu: String,
    /// Output CSV (`t,qw,qx,qy,qz`), or `-` for stdout.
    #[arg(long)]
    pub out: String,
    /// Sample rate of the log, Hz: needed only when it has no time column (with one, the time
    /// steps come from it, and a rate more than 10 % from its median spacing is refused).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Unit of the time column, over what its name says (a bare `t` is taken as seconds).
    #[arg(long, value_enum, value_name = "s|ms|us|ns")]
    pub time_unit: Option<tier2_tools::fuse::TimeUnit>,
    /// Orientation filter.
    #[arg(long, value_enum, default_value_t = FilterArg::of(tier2_pipeline::config::DEFAULT_FILTER))]
    pub filter: FilterArg,
    /// Rate of the emulated compass for filters that need compass words, Hz.
    #[arg(long, default_value_t = 10.0)]
    pub compass_rate: f64,
    /// Smooth the whole recording (forward and backward; non-causal) instead of filtering
    /// sample by sample (quaternion filter).
    #[arg(long)]
    pub offline: bool,
    /// Parameters of the quaternion filter: a TOML file of `QuaternionConfig` fields (those
    /// not given keep their defaults), e.g. for tuning on held-out trials.
    #[arg(long)]
    pub quaternion_config: Option<PathBuf>,
}

/// `tier2 import`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct ImportArgs {
    /// Folder of the recording: one CSV per sensor (`t,gx,gy,gz,ax,ay,az`, optional
    /// `mx,my,mz`; s, rad/s, m/s²), plain or `.gz`.
    pub dir: PathBuf,
    /// Map of file → segment, with optional placement hints (TOML; docs/body.md, "The map").
    #[arg(long)]
    pub map: PathBuf,
    /// Joint angles to write: CSV `t,knee_flex_l,knee_flex_r,hip_flex_l,hip_flex_r,
    /// elbow_flex_l,elbow_flex_r`, degrees.
    #[arg(long)]
    pub angles: Option<PathBuf>,
    /// MCAP recording to write (segment orientations, figure, joint angles).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `tier2 joint`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct JointArgs {
    /// Log of sensor a, the reference segment (`t,gx,gy,gz,ax,ay,az`: s, rad/s, m/s²; the time
    /// column may be `t_ms`, `t_us`, `t_ns`; gzip-compressed or not).
    #[arg(long)]
    pub a: PathBuf,
    /// Log of sensor b, row for row with A.
    #[arg(long)]
    pub b: PathBuf,
    /// Output CSV (`t,qw,qx,qy,qz`: b's frame in a's).
    #[arg(long)]
    pub out: PathBuf,
    /// Sample rate of both logs, Hz (refused when more than 10 % from the times' spacing).
    #[arg(long)]
    pub rate: f64,
    /// Unit of both logs' time columns, over what their names say.
    #[arg(long, value_enum, value_name = "s|ms|us|ns")]
    pub time_unit: Option<tier2_tools::fuse::TimeUnit>,
    /// Rotational degrees of freedom of the joint.
    #[arg(long, value_enum, default_value = "3")]
    pub dof: DofArg,
    /// Position of sensor a from the joint centre (centre → sensor), in a's frame, m (`X,Y,Z`,
    /// the convention of `dfjimu` and `shared/data/joints`); estimated online when not given.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, requires = "lever_b", allow_hyphen_values = true)]
    pub lever_a: Option<[f32; 3]>,
    /// Position of sensor b from the joint centre, in b's frame, m (`X,Y,Z`).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, requires = "lever_a", allow_hyphen_values = true)]
    pub lever_b: Option<[f32; 3]>,
}

/// `--filter`: the orientation filters by name (`tier2_pipeline::config::FilterKind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FilterArg {
    /// The thesis' filter (ch. 4): eq. 4.6 gyro mapping, compass overwrite, Kalman smoothing.
    Thesis,
    /// The quaternion filter: accelerometer inclination, magnetic-disturbance rejection, gyro
    /// bias estimation.
    Quaternion,
}

impl FilterArg {
    /// The flag value of a filter.
    pub fn of(kind: tier2_pipeline::config::FilterKind) -> FilterArg {
        match kind {
            tier2_pipeline::config::FilterKind::Thesis => FilterArg::Thesis,
            tier2_pipeline::config::FilterKind::Quaternion => FilterArg::Quaternion,
        }
    }

    /// The filter it names.
    pub fn kind(self) -> tier2_pipeline::config::FilterKind {
        match self {
            FilterArg::Thesis => tier2_pipeline::config::FilterKind::Thesis,
            FilterArg::Quaternion => tier2_pipeline::config::FilterKind::Quaternion,
        }
    }

    /// The filter with default parameters.
    pub fn with_defaults(self) -> tier2_pipeline::config::FilterChoice {
        self.kind().with_defaults()
    }
}

impl ZenohArgs {
    /// The flags as the outlets' Zenoh publisher takes them.
    pub fn parts(&self) -> (Option<&str>, &[String], &[String]) {
        (
            self.zenoh.as_deref(),
            &self.zenoh_connect,
            &self.zenoh_listen,
        )
    }

    /// Whether any Zenoh flag is given.
    pub fn is_given(&self) -> bool {
        self.zenoh.is_some() || !self.zenoh_connect.is_empty() || !self.zenoh_listen.is_empty()
    }
}

/// `--dof`: 1 (hinge), 2 (universal joint), 3 (ball joint).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DofArg {
    /// A hinge.
    #[value(name = "1")]
    One,
    /// Two axes (universal joint).
    #[value(name = "2")]
    Two,
    /// A ball joint.
    #[value(name = "3")]
    Three,
}

/// `X,Y,Z` → three finite numbers.
fn parse_vec3(text: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z (three numbers), got `{text}`"));
    }
    let mut v = [0.0f32; 3];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{p}` is not a finite number"))?;
    }
    Ok(v)
}

/// `tier2 simulate`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct SimulateArgs {
    /// Simulated seconds.
    #[arg(long, default_value_t = 60.0)]
    pub duration: f64,
    /// Seed of every random process in the simulation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Motion script (`--motion list` prints them with what they are).
    #[arg(long, value_enum, default_value_t = tier2_sim::simulate::MotionChoice::Natural)]
    pub motion: tier2_sim::simulate::MotionChoice,
    /// Orientation filter (overrides the config).
    #[arg(long, value_enum)]
    pub filter: Option<FilterArg>,
    /// Recording to write.
    #[arg(long, default_value = "suit.mcap")]
    pub out: PathBuf,
    /// Suit configuration (defaults to the built-in nine-sensor garment).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Calibrate the garment first, as the thesis does (sec. 3.4, 5.4), with the same seed: the
    /// HMC6343s' hard-iron user calibration on the hard-iron-turns jig (the parts keep the
    /// offsets), then the calibration-poses jig (to OUT with extension `poses.mcap`) and every
    /// board's accelerometer, gyros and compass fitted as `tier2 calibrate` does (to OUT with
    /// extension `calib.toml`); then the motion on those boards with that calibration.
    #[arg(long)]
    pub calibrated: bool,
    /// Perfect sensors (no offsets, scale errors, noise, misalignment or hard iron): what the
    /// filters themselves leave, the floor under the table with real chips.
    #[arg(long)]
    pub ideal_sensors: bool,
    /// Print the summary as one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// How the boards sit on their segments (default: `random` on the worn whole-body motions,
    /// as a garment sits; `nominal` on the jigs and single boards).
    #[arg(long, value_enum)]
    pub mounting: Option<tier2_sim::simulate::body::MountingChoice>,
    /// Do not calibrate the garment on its wearer first: the figure assumes every board sits
    /// as sewn (square). With `--mounting nominal`: the thesis' garment and stick figure.
    #[arg(long)]
    pub uncalibrated: bool,
    /// A wearer of this stature, m, with segment proportions drawn from the seed (default: the
    /// motions' 1.75 m skeleton).
    #[arg(long, value_name = "M")]
    pub wearer_height: Option<f64>,
    /// Also calibrate the garment on its wearer (body-calibration script, same seed) and score
    /// the body: joint angles per calibration stage and, on `walk` and `exercises`, the pelvis
    /// from the legs.
    #[arg(long)]
    pub body: bool,
    /// The magnetic environment: the earth's field alone, or indoors (steel in the floor and
    /// furniture along the walk, a phone in the right front pocket; drawn from the seed).
    #[arg(long, value_enum, default_value_t = tier2_sim::simulate::heading::MagneticChoice::Clean)]
    pub magnetic: tier2_sim::simulate::heading::MagneticChoice,
    /// With `--body`: also score the figure's headings kept these ways (comma-separated):
    /// `compass` (each board's own), `joints` (the torso's compass, limbs through their
    /// joints), `no-compass` (the torso's gyro and the joints; the absolute heading drifts).
    #[arg(long, value_enum, value_delimiter = ',', value_name = "MODE,...")]
    pub heading: Vec<tier2_sim::simulate::heading::HeadingChoice>,
    /// Pace the simulated garment in real time, as a worn one sends (for a person watching
    /// `--live`, an avatar over `--vmc`, a studio over `--zenoh`); without it the garment runs
    /// as fast as the pipeline and its peers take it.
    #[arg(long)]
    pub real_time: bool,
    /// Serve the Foxglove WebSocket protocol on ADDR:PORT (add `--real-time` to watch).
    #[arg(long, value_name = "ADDR:PORT")]
    pub live: Option<String>,
    /// Allow `--live` to bind an address other than loopback.
    #[arg(long)]
    pub live_allow_remote: bool,
    /// Send the body as VMC protocol bundles (OSC/UDP) to HOST:PORT, e.g. VSeeFace on
    /// 127.0.0.1:39539 (overrides the config's network.vmc; add `--real-time` for an avatar).
    #[arg(long, value_name = "HOST:PORT")]
    pub vmc: Option<String>,
    /// Publish through Zenoh.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// `tier2 run`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct RunArgs {
    /// Serial port of a bridge (repeat for a garment with several bridges).
    #[arg(long = "port", required = true)]
    pub ports: Vec<PathBuf>,
    /// Baud rate (8N1).
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
    /// Suit configuration.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Recording to write (default: the config's recording.out).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Stop after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Rotate the recording into numbered files of at most this many MiB (overrides the config).
    #[arg(long)]
    pub rotate_mib: Option<f64>,
    /// Rotate the recording into numbered files spanning at most this many minutes.
    #[arg(long)]
    pub rotate_minutes: Option<f64>,
    /// Serve the Foxglove WebSocket protocol on ADDR:PORT (e.g. 127.0.0.1:8765).
    #[arg(long, value_name = "ADDR:PORT")]
    pub live: Option<String>,
    /// Allow `--live` to bind an address other than loopback (anyone who can reach it sees the
    /// wearer's motion; there is no authentication).
    #[arg(long)]
    pub live_allow_remote: bool,
    /// Send the body as VMC protocol bundles (OSC/UDP) to HOST:PORT, e.g. VSeeFace on
    /// 127.0.0.1:39539 (overrides the config's network.vmc).
    #[arg(long, value_name = "HOST:PORT")]
    pub vmc: Option<String>,
    /// Publish through Zenoh.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// Zenoh publishing of `run` and `simulate` (docs/network.md); each flag overrides the config's
/// `[network]` key of the same name.
#[derive(Debug, Clone, PartialEq, Default, Args)]
pub struct ZenohArgs {
    /// Publish everything recorded through Zenoh under etextile/NAME/… (network.zenoh).
    #[arg(long, value_name = "NAME")]
    pub zenoh: Option<String>,
    /// Zenoh endpoint to connect to, e.g. tcp/192.168.1.5:7447 (repeatable; none: multicast
    /// scouting on the LAN).
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_connect: Vec<String>,
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh_listen: Vec<String>,
}

/// `tier2 replay`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct ReplayArgs {
    /// A raw capture (bridge bytes) or an MCAP recording made by tier2; `-` reads stdin.
    pub input: PathBuf,
    /// Suit configuration.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Orientation filter (overrides the config).
    #[arg(long, value_enum)]
    pub filter: Option<FilterArg>,
    /// Recording to write.
    #[arg(long, default_value = "replay.mcap")]
    pub out: PathBuf,
    /// Smooth each sensor over the whole recording (forward and backward, non-causal) instead
    /// of filtering sample by sample; the quaternion filter only.
    #[arg(long)]
    pub offline: bool,
    /// In a studio's recording (`tier2 studio`), the suit to read (its topics `/NAME/…`).
    #[arg(long, value_name = "NAME")]
    pub suit: Option<String>,
}

/// `tier2 decode`.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct DecodeArgs {
    /// Raw capture file, or `-` for stdin.
    pub input: String,
    /// One JSON object per line instead of readable lines.
    #[arg(long)]
    pub json: bool,
}
