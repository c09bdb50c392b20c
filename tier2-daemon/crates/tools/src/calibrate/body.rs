//! `tier2 calibrate body --input pose.mcap [--config suit.toml] --out calib.toml`: each board's
//! rotation to its segment from a recording of the wearer (Xsens MVN's and OpenSense's
//! garment calibration), written into the calibration file as `[[segment]]` tables.
//!
//! The recording's orientation estimates are all it needs (`/sensor/N/orientation`, board →
//! ENU). The tool finds the poses itself:
//! - **still stretches**: every board turning slower than [`STILL_RAD_S`] (rates from
//!   consecutive estimates, 3-sample median against the filter's correction steps) for at
//!   least `--still` seconds, from [`SETTLE_S`] after the first estimate on;
//! - a stretch is an **N-pose** when, with the configured mountings (boards sewn roughly
//!   square, which crooked straps stay within 30° of), the torso is within 45° of upright and
//!   every limb within 45° of hanging; a **T-pose** when the arms are instead within 30° of
//!   horizontal;
//! - the N-pose used is the last one before the first T-pose after it (or the last one; or
//!   the one holding `--npose-at`), its last [`NPOSE_HOLD_S`] s less a 0.5 s margin at each end
//!   (a stretch often begins while the filters still settle);
//! - the **functional step** (unless `--no-functional`) uses every sample after the poses: the
//!   torso's principal rotation axis (a bow) and the elbows' and knees' hinge axes
//!   (`fusion::body::alignment::hinge_axes`); an axis more than [`MAX_AXIS_CHANGE_DEG`] from
//!   the poses' estimate is not the movement asked for and is not used (the report says so).

use fusion::body::{PerSegment, SEGMENT_COUNT};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use fusion::body::alignment::{self, segment_axes};
use fusion::body::Segment;
use fusion::calibration::SegmentAlignment;
use nalgebra::{UnitQuaternion, Vector3};

use tier2_pipeline::config::SuitConfig;
use tier2_recording::reader::Want;

/// A board turning slower than this counts as still, rad/s (≈ 6 °/s).
pub const STILL_RAD_S: f32 = 0.1;
/// Movement shorter than this does not end a still stretch, s (a filter's correction step).
pub const STILL_GAP_S: f64 = 0.2;
/// Estimates of the recording's first seconds are not still poses: the filters are still
/// converging (seed 1's garment, standing from power-up: boards 7–18° off at 1–2 s).
pub const SETTLE_S: f64 = 4.0;
/// Shortest still stretch taken for a pose, s (`--still`).
pub const DEFAULT_STILL_S: f64 = 2.0;
/// The N-pose's window: the last this many seconds of its stretch (less the margins), s.
pub const NPOSE_HOLD_S: f64 = 3.0;
/// The T-pose's window, s.
pub const TPOSE_HOLD_S: f64 = 2.0;
/// Margin cut from each end of a pose window, s.
pub const POSE_MARGIN_S: f64 = 0.5;
/// Largest change of an axis by the functional step, degrees: the poses leave a few degrees
/// (headings, the limb's hang), a wrong movement tens.
pub const MAX_AXIS_CHANGE_DEG: f32 = 25.0;

/// Options of `tier2 calibrate body`.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyCalibrateOptions {
    /// The recording.
    pub input: PathBuf,
    /// Suit configuration: which board is on which segment, roughly how (its mountings).
    pub config: Option<PathBuf>,
    /// Calibration file to merge into.
    pub out: PathBuf,
    /// Run the functional step on what follows the poses.
    pub functional: bool,
    /// Shortest still stretch, s.
    pub still_s: f64,
    /// Use the N-pose holding this time, s from the recording's first estimate.
    pub npose_at: Option<f64>,
}

impl BodyCalibrateOptions {
    /// The command with its defaults.
    pub fn new(input: PathBuf, out: PathBuf) -> BodyCalibrateOptions {
        BodyCalibrateOptions {
            input,
            config: None,
            out,
            functional: true,
            still_s: DEFAULT_STILL_S,
            npose_at: None,
        }
    }
}

/// One board's estimates: seconds from the recording's first estimate, board → ENU.
pub type Track = Vec<(f64, UnitQuaternion<f32>)>;

/// A still stretch and what it looks like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stretch {
    /// Start and end, s.
    pub span: (f64, f64),
    /// N-pose, T-pose or neither.
    pub pose: Pose,
}

/// What a still stretch is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pose {
    /// Standing, arms hanging.
    N,
    /// Standing, arms out sideways.
    T,
    /// Anything else (sitting, lying, arms forward …).
    Other,
}

/// The alignment found.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyAlignment {
    /// `board_to_segment` by [`Segment::index`].
    pub board_to_segment: PerSegment<UnitQuaternion<f32>>,
    /// Stages that contributed, e.g. `N-pose + T-pose + functional`.
    pub stage: String,
    /// The N-pose window, s.
    pub npose: (f64, f64),
    /// The T-pose window, s, if one was found.
    pub tpose: Option<(f64, f64)>,
    /// Every still stretch found.
    pub stretches: Vec<Stretch>,
    /// What the functional step did or why it left an axis alone, one line each.
    pub notes: Vec<String>,
}

/// Angular rate in board axes between consecutive estimates, rad/s, at their midpoint, with a
/// 3-sample median per axis (the quaternion filter's orientation steps by about 1.4° every
/// 30th estimate, a 1.5 rad/s spike when differenced; docs/body.md).
pub fn rates(track: &Track) -> Vec<(f64, Vector3<f32>)> {
    let raw: Vec<(f64, Vector3<f32>)> = track
        .windows(2)
        .filter_map(|w| {
            let dt = (w[1].0 - w[0].0) as f32;
            (dt > 1e-4 && dt < 0.1).then(|| {
                (
                    0.5 * (w[0].0 + w[1].0),
                    (w[0].1.inverse() * w[1].1).scaled_axis() / dt,
                )
            })
        })
        .collect();
    (0..raw.len())
        .map(|k| {
            if k == 0 || k + 1 == raw.len() {
                return raw[k];
            }
            let med = |i: usize| {
                let mut v = [raw[k - 1].1[i], raw[k].1[i], raw[k + 1].1[i]];
                v.sort_by(f32::total_cmp);
                v[1]
            };
            (raw[k].0, Vector3::new(med(0), med(1), med(2)))
        })
        .collect()
}

/// `r` at time `t` by linear interpolation (`r` sorted by time).
pub fn rate_at(r: &[(f64, Vector3<f32>)], t: f64) -> Option<Vector3<f32>> {
    let k = r.partition_point(|s| s.0 < t);
    if k == 0 || k >= r.len() {
        return None;
    }
    let (a, b) = (r[k - 1], r[k]);
    let f = ((t - a.0) / (b.0 - a.0)) as f32;
    Some(a.1 * (1.0 - f) + b.1 * f)
}

/// The sample of `track` nearest before `t`.
fn at(track: &Track, t: f64) -> Option<UnitQuaternion<f32>> {
    let k = track.partition_point(|s| s.0 <= t);
    (k > 0).then(|| track[k - 1].1)
}

/// Still stretches of all nine boards at once, at least `min_s` long, classified with the
/// configured mountings `nominal` (board → segment, by segment).
pub fn still_stretches(
    tracks: &PerSegment<Track>,
    nominal: &PerSegment<UnitQuaternion<f32>>,
    min_s: f64,
) -> Vec<Stretch> {
    let r: Vec<_> = tracks.iter().map(rates).collect();
    let mut out = Vec::new();
    let mut start: Option<f64> = None;
    // The last still instant.
    let mut last = 0.0;
    let close = |start: f64, end: f64, out: &mut Vec<Stretch>| {
        if end - start >= min_s {
            let mid = 0.5 * (start + end);
            out.push(Stretch {
                span: (start, end),
                pose: classify(tracks, nominal, mid),
            });
        }
    };
    for &(t, _) in r[0].iter().filter(|s| s.0 >= SETTLE_S) {
        let still = r
            .iter()
            .all(|ri| rate_at(ri, t).is_some_and(|w| w.norm() < STILL_RAD_S));
        match (still, start) {
            (true, None) => start = Some(t),
            (false, Some(s)) if t - last > STILL_GAP_S => {
                close(s, last, &mut out);
                start = None;
            }
            _ => {}
        }
        if still {
            last = t;
        }
    }
    if let Some(s) = start {
        close(s, last, &mut out);
    }
    out
}

/// The pose at `t` with the configured mountings (module docs).
fn classify(tracks: &PerSegment<Track>, nominal: &PerSegment<UnitQuaternion<f32>>, t: f64) -> Pose {
    let x = |s: Segment| -> Option<f32> {
        let board = at(&tracks[s.index()], t)?;
        let segment = fusion::body::alignment::segment_orientation(&board, &nominal[s.index()]);
        Some((segment * Vector3::x()).z)
    };
    let cos45 = core::f32::consts::FRAC_1_SQRT_2;
    let Some(torso) = x(Segment::Torso) else {
        return Pose::Other;
    };
    let legs = [
        Segment::LeftThigh,
        Segment::LeftShin,
        Segment::RightThigh,
        Segment::RightShin,
    ];
    let arms = [
        Segment::LeftUpperArm,
        Segment::LeftForearm,
        Segment::RightUpperArm,
        Segment::RightForearm,
    ];
    let hanging = |s: &Segment| x(*s).is_some_and(|z| z < -cos45);
    if torso < cos45 || !legs.iter().all(hanging) {
        return Pose::Other;
    }
    if arms.iter().all(hanging) {
        Pose::N
    } else if arms.iter().all(|s| x(*s).is_some_and(|z| z.abs() < 0.5)) {
        Pose::T
    } else {
        Pose::Other
    }
}

/// Mean up direction (board axes) and the middle orientation over a window.
fn still_in(track: &Track, w: (f64, f64)) -> Option<(Vector3<f32>, UnitQuaternion<f32>)> {
    let inside: Vec<UnitQuaternion<f32>> = track
        .iter()
        .filter(|s| s.0 >= w.0 && s.0 <= w.1)
        .map(|s| s.1)
        .collect();
    let pose = fusion::body::alignment::still_pose(&inside)?;
    Some((pose.up, pose.middle))
}

/// The last `hold` seconds of a stretch, less the margins.
fn window(span: (f64, f64), hold: f64) -> (f64, f64) {
    let end = span.1 - POSE_MARGIN_S;
    ((end - hold).max(span.0 + POSE_MARGIN_S), end)
}

fn describe(stretches: &[Stretch]) -> String {
    if stretches.is_empty() {
        return "none".into();
    }
    stretches
        .iter()
        .map(|s| {
            let kind = match s.pose {
                Pose::N => "N-pose",
                Pose::T => "T-pose",
                Pose::Other => "not a standing pose",
            };
            format!("{:.1}–{:.1} s ({kind})", s.span.0, s.span.1)
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Calibrate from the nine tracks (by segment); `nominal` are the configured mountings.
pub fn align_tracks(
    tracks: &PerSegment<Track>,
    nominal: &PerSegment<UnitQuaternion<f32>>,
    opts: &BodyCalibrateOptions,
) -> Result<BodyAlignment> {
    let stretches = still_stretches(tracks, nominal, opts.still_s);
    let npose_stretch = match opts.npose_at {
        Some(t) => stretches
            .iter()
            .find(|s| s.span.0 <= t && t <= s.span.1)
            .with_context(|| {
                format!(
                    "--npose-at {t} s: no still stretch holds that time (still stretches: {})",
                    describe(&stretches)
                )
            })?,
        None => {
            let first_t = stretches.iter().position(|s| s.pose == Pose::T);
            let before = &stretches[..first_t.unwrap_or(stretches.len())];
            before
                .iter()
                .rev()
                .find(|s| s.pose == Pose::N)
                .or_else(|| stretches.iter().rev().find(|s| s.pose == Pose::N))
                .with_context(|| {
                    format!(
                        "no still N-pose found: the body calibration needs the wearer standing \
                         straight, arms hanging, every board still (slower than {:.0} °/s) for \
                         at least {} s; still stretches found: {}",
                        STILL_RAD_S.to_degrees(),
                        opts.still_s,
                        describe(&stretches)
                    )
                })?
        }
    };
    let npose_w = window(npose_stretch.span, NPOSE_HOLD_S);
    let mut up = [Vector3::zeros(); SEGMENT_COUNT];
    let mut boards = [UnitQuaternion::identity(); SEGMENT_COUNT];
    for (i, track) in tracks.iter().enumerate() {
        (up[i], boards[i]) = still_in(track, npose_w).with_context(|| {
            format!(
                "{} has no estimate in the N-pose window {:.1}–{:.1} s",
                Segment::ALL[i].name(),
                npose_w.0,
                npose_w.1
            )
        })?;
    }
    let mut b2s = alignment::npose(&up, &boards).context("the N-pose")?;
    let mut stage = String::from("N-pose");
    let tpose = stretches
        .iter()
        .find(|s| s.pose == Pose::T && s.span.0 > npose_stretch.span.1)
        .map(|s| window(s.span, TPOSE_HOLD_S));
    if let Some(w) = tpose {
        let mut up_t = [Vector3::zeros(); SEGMENT_COUNT];
        for (i, track) in tracks.iter().enumerate() {
            up_t[i] = still_in(track, w).map(|s| s.0).unwrap_or(up[i]);
        }
        b2s = alignment::tpose_arms(&b2s, &up_t).context("the T-pose")?;
        stage.push_str(" + T-pose");
    }
    let mut notes = Vec::new();
    if opts.functional {
        let after = tpose.unwrap_or(npose_w).1 + POSE_MARGIN_S;
        if functional(tracks, after, &mut b2s, &mut notes) {
            stage.push_str(" + functional");
        }
    }
    Ok(BodyAlignment {
        board_to_segment: b2s,
        stage,
        npose: npose_w,
        tpose,
        stretches,
        notes,
    })
}

fn y_of(q: &UnitQuaternion<f32>) -> Vector3<f32> {
    segment_axes(q).column(1).into_owned()
}

/// The functional step on everything after `after` s; true if it changed any segment.
fn functional(
    tracks: &PerSegment<Track>,
    after: f64,
    b2s: &mut PerSegment<UnitQuaternion<f32>>,
    notes: &mut Vec<String>,
) -> bool {
    let r: Vec<Vec<(f64, Vector3<f32>)>> = tracks
        .iter()
        .map(|t| rates(t).into_iter().filter(|s| s.0 > after).collect())
        .collect();
    let poses = *b2s;
    let mut changed = false;
    let max_cos = MAX_AXIS_CHANGE_DEG.to_radians().cos();
    // Take a fitted y axis for `seg` unless it is far from the poses' (module docs).
    let mut take = |seg: Segment,
                    axis: Vector3<f32>,
                    b2s: &mut PerSegment<UnitQuaternion<f32>>,
                    notes: &mut Vec<String>| {
        let i = seg.index();
        let off = axis.normalize().dot(&y_of(&poses[i])).abs();
        if off < max_cos {
            notes.push(format!(
                "{}: fitted axis {:.0}° from the poses' — not the movement asked for, kept the poses'",
                seg.name(),
                off.clamp(-1.0, 1.0).acos().to_degrees()
            ));
            return;
        }
        if let Ok(q) = alignment::with_y_axis(&poses[i], axis, i) {
            b2s[i] = q;
            changed = true;
        }
    };
    let bow: Vec<Vector3<f32>> = r[0]
        .iter()
        .map(|s| s.1)
        .filter(|w| w.norm() > 0.3)
        .collect();
    match alignment::principal_axis(&bow) {
        Some(axis) if bow.len() >= alignment::MIN_AXIS_SAMPLES => {
            take(Segment::Torso, axis, b2s, notes)
        }
        _ => notes.push("torso: no bow after the poses (too few turning samples)".into()),
    }
    for (p, d) in [
        (Segment::LeftUpperArm, Segment::LeftForearm),
        (Segment::RightUpperArm, Segment::RightForearm),
        (Segment::LeftThigh, Segment::LeftShin),
        (Segment::RightThigh, Segment::RightShin),
    ] {
        let (pi, di) = (p.index(), d.index());
        let pairs: Vec<[Vector3<f32>; 2]> = r[pi]
            .iter()
            .filter_map(|s| Some([s.1, rate_at(&r[di], s.0)?]))
            .collect();
        match alignment::hinge_axes(&pairs, y_of(&poses[pi]), y_of(&poses[di])) {
            Ok((j1, j2, rms)) => {
                notes.push(format!(
                    "{} / {}: hinge axes fitted, residual {rms:.3} rad/s",
                    p.name(),
                    d.name()
                ));
                take(p, j1, b2s, notes);
                take(d, j2, b2s, notes);
            }
            Err(e) => notes.push(format!("{} / {}: no hinge fit ({e})", p.name(), d.name())),
        }
    }
    changed
}

/// The nine boards' tracks of `input`, by segment, as `config` places them.
pub fn read_tracks(input: &Path, config: &SuitConfig) -> Result<PerSegment<Track>> {
    let want = Want {
        orientation: true,
        ..Want::default()
    };
    let rec = crate::progress::read_recording(input, want)?;
    let file = input.display();
    if rec.orientation.is_empty() {
        bail!(
            "{file} has no /sensor/N/orientation messages: the body calibration needs the \
             daemon's orientation estimates (record with `tier2 run`, or `tier2 replay` a raw \
             capture first)"
        );
    }
    let first = rec
        .orientation
        .values()
        .filter_map(|t| t.samples.first().map(|s| s.t_ns))
        .min()
        .unwrap_or(0);
    let mut tracks: PerSegment<Track> = Default::default();
    for p in &config.sensors {
        let id = p.id.get();
        let Some(track) = rec.orientation.get(&id) else {
            let have: Vec<String> = rec.orientation.keys().map(|k| k.to_string()).collect();
            bail!(
                "{file} has no orientation estimates of sensor {id} ({}); the body calibration \
                 needs all nine segments (sensors present: {})",
                p.segment.name(),
                have.join(", ")
            );
        };
        if track.segment != p.segment.name() {
            bail!(
                "{file}: sensor {id} was recorded on {} but the configuration places it on {}",
                track.segment,
                p.segment.name()
            );
        }
        tracks[p.segment.index()] = track
            .samples
            .iter()
            .map(|s| (s.t_ns.saturating_sub(first) as f64 * 1e-9, s.board))
            .collect();
    }
    for (i, t) in tracks.iter().enumerate() {
        if t.is_empty() {
            bail!(
                "{file}: no sensor of the configuration is on {}; the body calibration needs \
                 all nine segments",
                Segment::ALL[i].name()
            );
        }
    }
    Ok(tracks)
}

/// The configured mountings by segment (identity where a segment has no sensor).
pub fn nominal(config: &SuitConfig) -> PerSegment<UnitQuaternion<f32>> {
    let mut n = [UnitQuaternion::identity(); SEGMENT_COUNT];
    for p in &config.sensors {
        n[p.segment.index()] = p.board_to_segment;
    }
    n
}

/// `tier2 calibrate body`: find the alignment, merge it into `opts.out`, and the report.
pub fn calibrate_body(opts: &BodyCalibrateOptions) -> Result<(BodyAlignment, String)> {
    if !(opts.still_s.is_finite() && opts.still_s >= 1.0) {
        bail!("--still must be at least 1 s (the N-pose window is the stretch's last 3 s less margins)");
    }
    let config = match &opts.config {
        Some(p) => SuitConfig::load(p)?,
        None => SuitConfig::default(),
    };
    // Read (and check) the file first: a bad --out is reported before any work.
    let mut set = super::load_set(&opts.out)?;
    let tracks = read_tracks(&opts.input, &config)?;
    // The mountings in use: as sewn, or as an earlier body calibration found them.
    let nominal = nominal(&config);
    let a = align_tracks(&tracks, &nominal, opts)
        .with_context(|| format!("calibrating the body from {}", opts.input.display()))?;
    for p in &config.sensors {
        let q = a.board_to_segment[p.segment.index()];
        set.insert_alignment(SegmentAlignment {
            id: p.id,
            name: p.segment.name().to_string(),
            stage: a.stage.clone(),
            board_to_segment: [q.w, q.i, q.j, q.k],
        });
    }
    super::save_set(&opts.out, &set)?;
    let text = report(&a, &config, &nominal, &opts.out);
    Ok((a, text))
}

fn report(
    a: &BodyAlignment,
    config: &SuitConfig,
    nominal: &PerSegment<UnitQuaternion<f32>>,
    out: &Path,
) -> String {
    use std::fmt::Write as _;
    let mut t = String::new();
    writeln!(t, "still stretches: {}", describe(&a.stretches)).ok();
    writeln!(t, "N-pose {:.1}–{:.1} s", a.npose.0, a.npose.1).ok();
    match a.tpose {
        Some(w) => writeln!(t, "T-pose {:.1}–{:.1} s", w.0, w.1).ok(),
        None => writeln!(
            t,
            "no T-pose after it (the arms keep the N-pose's rotation)"
        )
        .ok(),
    };
    for n in &a.notes {
        writeln!(t, "{n}").ok();
    }
    writeln!(
        t,
        "{:<3} {:<16} {:>26}",
        "id", "segment", "change from the mounting in use"
    )
    .ok();
    for p in &config.sensors {
        let i = p.segment.index();
        writeln!(
            t,
            "{:<3} {:<16} {:>25.1}°",
            p.id.get(),
            p.segment.name(),
            a.board_to_segment[i].angle_to(&nominal[i]).to_degrees()
        )
        .ok();
    }
    writeln!(
        t,
        "wrote the {} alignment of {} boards to {}",
        a.stage,
        config.sensors.len(),
        out.display()
    )
    .ok();
    t
}
