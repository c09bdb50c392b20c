//! VMC out: the body as VMC protocol messages (protocol.vmc.info, "Performer → Marionette") in
//! one OSC bundle per body frame, as VSeeFace and EVMC4U read them, over UDP.
//!
//! Each bundle holds `/VMC/Ext/OK` (loaded, calibration state, calibration mode, tracking
//! status), `/VMC/Ext/T` (the frame's acquisition time, s), `/VMC/Ext/Root/Pos` (the placed
//! pelvis, unrotated: the body's root, where the figure walks) and one `/VMC/Ext/Bone/Pos` per
//! bone: name, local position (m), local rotation (x, y, z, w). Positions and rotations are in
//! Unity axes ([`super::unity`]: left-handed, y up; an ENU point `(e, n, u)` is `(e, u, n)`,
//! floor at y = 0), the same change of axes for both. The root is the pelvis, so Hips sits at it
//! (local position 0). We have one torso sensor, so Hips carries the torso and Spine and Chest
//! are sent unbent.
//!
//! The socket is non-blocking: a full send buffer or an unreachable peer costs that bundle and
//! a counter, never the pipeline's time.

use fusion::body::{PerSegment, SEGMENT_COUNT};
use std::io::ErrorKind;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};

use fusion::body::{BodyDimensions, Segment};
use nalgebra::{UnitQuaternion, Vector3};
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};
use serde::Serialize;

use super::unity;

/// Errors opening the sink (sending never fails; see [`VmcStats`]).
#[derive(Debug, thiserror::Error)]
pub enum VmcError {
    /// The target is not `host:port` or does not resolve.
    #[error("VMC target `{target}`: {reason}")]
    Target {
        /// As given.
        target: String,
        /// Why.
        reason: String,
    },
    /// No local UDP socket.
    #[error("VMC: cannot open a UDP socket: {0}")]
    Socket(#[from] std::io::Error),
}

/// What the sink did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub struct VmcStats {
    /// Bundles handed to the network.
    pub bundles: u64,
    /// Bytes of those bundles.
    pub bytes: u64,
    /// Bundles dropped because the socket's buffer was full.
    pub would_block: u64,
    /// Bundles lost to other send errors (no route, peer port closed: the socket is connected,
    /// so a peer's ICMP refusal is the next send's error, ...).
    pub send_errors: u64,
}

/// Bones sent, Unity `HumanBodyBones` names, with the segment that drives each (`None`: unbent).
pub const BONES: [(&str, Option<Segment>); 11] = [
    ("Hips", Some(Segment::Torso)),
    ("Spine", None),
    ("Chest", None),
    ("LeftUpperArm", Some(Segment::LeftUpperArm)),
    ("LeftLowerArm", Some(Segment::LeftForearm)),
    ("RightUpperArm", Some(Segment::RightUpperArm)),
    ("RightLowerArm", Some(Segment::RightForearm)),
    ("LeftUpperLeg", Some(Segment::LeftThigh)),
    ("LeftLowerLeg", Some(Segment::LeftShin)),
    ("RightUpperLeg", Some(Segment::RightThigh)),
    ("RightLowerLeg", Some(Segment::RightShin)),
];

/// The body's root: the pelvis placed from the legs (ENU, m, floor z = 0), or — while a
/// segment is missing and nothing is placed — the pelvis of the figure standing at the origin.
pub fn root_position(body: &tier2_pipeline::figure::PlacedBody) -> Vector3<f32> {
    body.placed.root.map_or_else(
        || {
            let d = &body.dims;
            Vector3::new(
                0.0,
                0.0,
                tier2_pipeline::figure::ankle_height(d) + d.shin + d.thigh,
            )
        },
        |r| r.pelvis,
    )
}

/// One body frame as a VMC bundle. `t_s`: acquisition time; `segments`: segment → ENU, as the
/// pipeline holds them; `pelvis`: the root, ENU m ([`root_position`]).
pub fn bundle(
    t_s: f64,
    segments: &PerSegment<Option<UnitQuaternion<f32>>>,
    pelvis: &Vector3<f32>,
    dims: &BodyDimensions,
) -> OscBundle {
    let local = unity::local_rotations(segments);
    let tracked = segments.iter().all(Option::is_some);
    let mut content = Vec::with_capacity(3 + BONES.len());
    // Loaded; calibration state 3 (calibrated: a suit needs no avatar calibration); mode 0
    // (normal); tracking status.
    content.push(message(
        "/VMC/Ext/OK",
        vec![
            OscType::Int(1),
            OscType::Int(3),
            OscType::Int(0),
            OscType::Int(i32::from(tracked)),
        ],
    ));
    content.push(message("/VMC/Ext/T", vec![OscType::Float(t_s as f32)]));
    let mut root = vec![OscType::String("root".into())];
    root.extend(
        unity::vector(*pelvis)
            .into_iter()
            .chain([0.0, 0.0, 0.0, 1.0])
            .map(OscType::Float),
    );
    content.push(message("/VMC/Ext/Root/Pos", root));
    for (name, segment) in BONES {
        let q = segment.map_or([0.0, 0.0, 0.0, 1.0], |s| unity::rotation(&local[s.index()]));
        let mut args = vec![OscType::String(name.into())];
        args.extend(
            rest_offset(name, dims)
                .into_iter()
                .chain(q)
                .map(OscType::Float),
        );
        content.push(message("/VMC/Ext/Bone/Pos", args));
    }
    OscBundle {
        // "Immediately" (OSC 1.0).
        timetag: OscTime {
            seconds: 0,
            fractional: 1,
        },
        content,
    }
}

fn message(addr: &str, args: Vec<OscType>) -> OscPacket {
    OscPacket::Message(OscMessage {
        addr: addr.into(),
        args,
    })
}

/// Where a bone's joint sits from its parent's in the T-pose, Unity axes, m: hips at the root
/// (the root is the placed pelvis), the torso box split in thirds up to the shoulder line.
fn rest_offset(name: &str, d: &BodyDimensions) -> [f32; 3] {
    let third = d.torso_length / 3.0;
    match name {
        "Hips" => [0.0; 3],
        "Spine" | "Chest" => [0.0, third, 0.0],
        "LeftUpperArm" => [-d.shoulder_width / 2.0, third, 0.0],
        "RightUpperArm" => [d.shoulder_width / 2.0, third, 0.0],
        "LeftLowerArm" => [-d.upper_arm, 0.0, 0.0],
        "RightLowerArm" => [d.upper_arm, 0.0, 0.0],
        "LeftUpperLeg" => [-d.hip_width / 2.0, 0.0, 0.0],
        "RightUpperLeg" => [d.hip_width / 2.0, 0.0, 0.0],
        "LeftLowerLeg" | "RightLowerLeg" => [0.0, -d.thigh, 0.0],
        _ => [0.0; 3],
    }
}

/// The sink `flag` names, else the one `[network] vmc` names, else none.
pub fn open(
    flag: Option<&str>,
    network: &tier2_pipeline::config::NetworkOptions,
) -> Result<Option<VmcSink>, VmcError> {
    flag.or(network.vmc.as_deref())
        .map(VmcSink::open)
        .transpose()
}

/// The sink: a non-blocking UDP socket aimed at one marionette.
#[derive(Debug)]
pub struct VmcSink {
    socket: UdpSocket,
    /// Connected to the target (its refusals then come back as send errors).
    connected: bool,
    target: SocketAddr,
    stats: VmcStats,
}

impl VmcSink {
    /// Aim at `target` (`host:port`; VMC's usual marionette port is 39539).
    pub fn open(target: &str) -> Result<VmcSink, VmcError> {
        let bad = |reason: String| VmcError::Target {
            target: target.to_string(),
            reason,
        };
        let addr = target
            .to_socket_addrs()
            .map_err(|e| bad(format!("not host:port or does not resolve ({e})")))?
            .next()
            .ok_or_else(|| bad("resolves to no address".into()))?;
        let local: SocketAddr = if addr.is_ipv4() {
            "0.0.0.0:0".parse().map_err(|_| bad("bad local".into()))?
        } else {
            "[::]:0".parse().map_err(|_| bad("bad local".into()))?
        };
        let socket = UdpSocket::bind(local)?;
        // Connected, so the peer's "port unreachable" comes back as the next send's error and
        // is counted: unconnected, nobody listening looked like bundles delivered (issue 31).
        // A target with no route yet must not stop the recording: then unconnected.
        let connected = match socket.connect(addr) {
            Ok(()) => true,
            Err(e) => {
                tracing::warn!(target = %addr, error = %e, "VMC target not reachable now; sending anyway");
                false
            }
        };
        socket.set_nonblocking(true)?;
        Ok(VmcSink {
            socket,
            connected,
            target: addr,
            stats: VmcStats::default(),
        })
    }

    /// Where it sends.
    pub fn target(&self) -> SocketAddr {
        self.target
    }

    /// What it has sent and lost.
    pub fn stats(&self) -> VmcStats {
        self.stats
    }

    /// Send one body frame; failures are counted, never returned.
    pub fn send(
        &mut self,
        t_s: f64,
        segments: &PerSegment<Option<UnitQuaternion<f32>>>,
        pelvis: &Vector3<f32>,
        dims: &BodyDimensions,
    ) {
        let packet = OscPacket::Bundle(bundle(t_s, segments, pelvis, dims));
        let bytes = match rosc::encoder::encode(&packet) {
            Ok(b) => b,
            Err(e) => {
                self.fail(&format!("encode: {e}"));
                return;
            }
        };
        let sent = if self.connected {
            self.socket.send(&bytes)
        } else {
            self.socket.send_to(&bytes, self.target)
        };
        match sent {
            Ok(n) => {
                self.stats.bundles += 1;
                self.stats.bytes += n as u64;
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => self.stats.would_block += 1,
            Err(e) => self.fail(&e.to_string()),
        }
    }

    fn fail(&mut self, what: &str) {
        if self.stats.send_errors == 0 {
            tracing::warn!(target = %self.target, error = what, "VMC send failed (counting further failures)");
        }
        self.stats.send_errors += 1;
    }
}

/// Loopback figures for `tier2 bench`: `n` frames of the natural pose sent through a
/// [`VmcSink`] to a socket on 127.0.0.1 and read back one at a time. Returns bundles per second
/// (build, encode, send and receive, serially), and the send→receive latency's median and 99th
/// percentile, µs.
pub fn loopback_figures(n: usize) -> std::io::Result<(f64, f64, f64)> {
    let peer = UdpSocket::bind("127.0.0.1:0")?;
    peer.set_read_timeout(Some(std::time::Duration::from_secs(1)))?;
    let target = peer.local_addr()?.to_string();
    let mut sink = VmcSink::open(&target).map_err(std::io::Error::other)?;
    let dims = BodyDimensions::default();
    let mut segments = [None; SEGMENT_COUNT];
    for s in Segment::ALL {
        segments[s.index()] = Some(unity::t_pose(s));
    }
    let mut buf = [0u8; 4096];
    let mut latency_us = Vec::with_capacity(n);
    let start = std::time::Instant::now();
    for i in 0..n.max(1) {
        // A moving torso, so every bundle is built from fresh rotations.
        segments[0] = Some(
            UnitQuaternion::from_euler_angles(0.0, 0.0, i as f32 * 0.01)
                * unity::t_pose(Segment::Torso),
        );
        let sent = std::time::Instant::now();
        let pelvis = Vector3::new(i as f32 * 0.02, 0.0, 0.9);
        sink.send(i as f64 / 60.0, &segments, &pelvis, &dims);
        peer.recv(&mut buf)?;
        latency_us.push(sent.elapsed().as_secs_f64() * 1e6);
    }
    let rate = latency_us.len() as f64 / start.elapsed().as_secs_f64();
    latency_us.sort_by(f64::total_cmp);
    let at = |p: f64| latency_us[((latency_us.len() - 1) as f64 * p).round() as usize];
    Ok((rate, at(0.5), at(0.99)))
}

/// The VMC peer of the fan-out: one bundle per placed body; its counts logged at the end.
impl crate::Outlet for VmcSink {
    fn event(
        &mut self,
        event: &tier2_pipeline::Event<'_>,
    ) -> Result<(), tier2_pipeline::SinkError> {
        if let tier2_pipeline::Event::Body(b) = event {
            self.send(
                b.t_ns as f64 * 1e-9,
                &b.segments,
                &root_position(b),
                &b.dims,
            );
        }
        Ok(())
    }

    fn finish(
        self: Box<Self>,
    ) -> Result<Option<tier2_recording::writer::RecordingSummary>, tier2_pipeline::SinkError> {
        tracing::info!(target = %self.target, stats = ?self.stats, "VMC out");
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_comes_from_the_flag_else_the_config() {
        let dir = std::path::Path::new("suit.toml");
        let c = tier2_pipeline::config::SuitConfig::parse(
            "[network]\nvmc = \"127.0.0.1:39539\"\n",
            dir,
        )
        .unwrap();
        assert_eq!(
            open(None, &c.network).unwrap().unwrap().target().port(),
            39539
        );
        assert_eq!(
            open(Some("127.0.0.1:40000"), &c.network)
                .unwrap()
                .unwrap()
                .target()
                .port(),
            40000
        );
        assert!(open(None, &Default::default()).unwrap().is_none());
        for bad in ["39539", "host:", ":39539", "host:0", "host:99999"] {
            let text = format!("[network]\nvmc = \"{bad}\"\n");
            let e = tier2_pipeline::config::SuitConfig::parse(&text, dir)
                .unwrap_err()
                .to_string();
            assert!(e.contains("network.vmc") && e.contains(bad), "{e}");
        }
    }

    #[test]
    fn loopback_figures_are_measured() {
        let (rate, p50, p99) = loopback_figures(2000).unwrap();
        eprintln!("VMC loopback: {rate:.0} bundles/s, latency p50 {p50:.1} µs, p99 {p99:.1} µs");
        assert!(rate > 0.0 && p50 > 0.0 && p99 >= p50, "{rate} {p50} {p99}");
    }

    #[test]
    fn bundle_round_trips_through_rosc_with_every_bone() {
        let segments = [Some(UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3)); SEGMENT_COUNT];
        let pelvis = Vector3::new(1.0, 2.0, 0.9);
        let b = bundle(1.5, &segments, &pelvis, &BodyDimensions::default());
        let bytes = rosc::encoder::encode(&OscPacket::Bundle(b)).unwrap();
        let (rest, packet) = rosc::decoder::decode_udp(&bytes).unwrap();
        assert!(rest.is_empty());
        let OscPacket::Bundle(b) = packet else {
            panic!("not a bundle")
        };
        let names: Vec<String> = b
            .content
            .iter()
            .filter_map(|p| match p {
                OscPacket::Message(m) if m.addr == "/VMC/Ext/Bone/Pos" => match &m.args[0] {
                    OscType::String(s) => Some(s.clone()),
                    _ => None,
                },
                _ => None,
            })
            .collect();
        assert_eq!(names, BONES.map(|(n, _)| n.to_string()));
        let t = b.content.iter().find_map(|p| match p {
            OscPacket::Message(m) if m.addr == "/VMC/Ext/T" => Some(m.args.clone()),
            _ => None,
        });
        assert_eq!(t, Some(vec![OscType::Float(1.5)]));
        // The pelvis 1 m east, 2 m north, 0.9 m up: Unity x east, y up, z north.
        let root = b.content.iter().find_map(|p| match p {
            OscPacket::Message(m) if m.addr == "/VMC/Ext/Root/Pos" => Some(m.args.clone()),
            _ => None,
        });
        let mut want = vec![OscType::String("root".into())];
        want.extend([1.0, 0.9, 2.0, 0.0, 0.0, 0.0, 1.0].map(OscType::Float));
        assert_eq!(root, Some(want));
    }

    #[test]
    fn an_unreachable_or_absent_peer_is_counted_not_fatal() {
        // A port nobody listens on: loopback answers ICMP port unreachable; sends go on.
        let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
        let target = probe.local_addr().unwrap().to_string();
        drop(probe);
        let mut sink = VmcSink::open(&target).unwrap();
        for i in 0..20 {
            sink.send(
                f64::from(i),
                &[None; SEGMENT_COUNT],
                &Vector3::zeros(),
                &BodyDimensions::default(),
            );
        }
        let s = sink.stats();
        assert_eq!(s.bundles + s.would_block + s.send_errors, 20);
        assert!(s.bundles > 0);
        // The refusals are counted (each send reports the one before it was refused).
        assert!(s.send_errors > 0, "{s:?}");
    }

    #[test]
    fn a_bad_target_names_itself() {
        let e = VmcSink::open("no-port-here").unwrap_err().to_string();
        assert!(e.contains("no-port-here"), "{e}");
    }
}
