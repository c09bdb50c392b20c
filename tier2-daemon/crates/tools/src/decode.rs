//! `tier2 decode FILE|-`: every frame of a raw capture (the bridge's bytes: a serial port read
//! as it comes, or `tier2 export raw` of a recording) as a readable line (or a JSON line), then
//! the decoder's counters. A bring-up tool for a new board. An MCAP recording is refused with
//! the commands that read it: decoded as bytes, its zstd chunks are only CRC errors.

use std::io::{Read, Write};

use anyhow::{bail, Context, Result};
use protocol::{Decoder, Packet};

use tier2_recording::messages::{frame_name, PacketMsg};
use tier2_recording::MCAP_MAGIC;

/// Read until `buf` is full or the input ends; bytes read.
fn read_full(input: &mut dyn Read, buf: &mut [u8]) -> Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match input.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e).context("cannot read the capture"),
        }
    }
    Ok(n)
}

/// Decode `input` (named `name` in messages: a path, or `-`) and write lines to `out`;
/// counters go to `out` too, after the frames.
pub fn decode(input: &mut dyn Read, name: &str, out: &mut dyn Write, json: bool) -> Result<()> {
    let mut decoder = Decoder::new();
    let mut buf = vec![0u8; 64 * 1024];
    let mut frames = 0u64;
    // The first bytes tell a recording from a capture before anything is printed.
    let mut n = read_full(input, &mut buf[..MCAP_MAGIC.len()])?;
    if buf[..n] == MCAP_MAGIC[..] {
        bail!(
            "{name} is an MCAP recording, not a raw capture of bridge bytes: \
             `tier2 replay {name}` runs it through the pipeline again, \
             `tier2 export raw {name} --out capture.bin` writes its bridge bytes for \
             `tier2 decode capture.bin`"
        );
    }
    loop {
        if n == 0 {
            n = match input.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e).context("cannot read the capture"),
            };
        }
        let chunk = &buf[..std::mem::take(&mut n)];
        for item in decoder.feed(chunk) {
            frames += 1;
            match item {
                Ok(packet) => {
                    if json {
                        serde_json::to_writer(&mut *out, &PacketMsg::new(0, &packet))?;
                        writeln!(out)?;
                    } else {
                        writeln!(out, "{}", describe(&packet))?;
                    }
                }
                Err(e) => {
                    if json {
                        let line =
                            serde_json::json!({"error": e.error.to_string(), "offset": e.offset});
                        writeln!(out, "{line}")?;
                    } else {
                        writeln!(out, "error: {e}")?;
                    }
                }
            }
        }
    }
    if let Some(e) = decoder.finish() {
        frames += 1;
        if json {
            let line = serde_json::json!({"error": e.error.to_string(), "offset": e.offset});
            writeln!(out, "{line}")?;
        } else {
            writeln!(out, "error: {e}")?;
        }
    }
    let s = decoder.stats();
    if json {
        let sensors: Vec<_> = s
            .sensors
            .iter()
            .enumerate()
            .filter(|(_, c)| c.packets + c.announces > 0)
            .map(|(id, c)| {
                serde_json::json!({"sensor": id, "packets": c.packets, "lost": c.lost,
                    "duplicates": c.duplicates, "announces": c.announces})
            })
            .collect();
        let line = serde_json::json!({"counters": {
            "bytes_received": s.bytes_received, "frames_accepted": s.frames_accepted,
            "frames_rejected": s.frames_rejected(), "bytes_discarded": s.bytes_discarded,
            "crc_errors": s.crc_errors, "cobs_errors": s.cobs_errors,
            "oversize_frames": s.oversize_frames, "version_errors": s.version_errors,
            "length_errors": s.length_errors, "field_errors": s.field_errors,
            "lost_packets": s.lost_packets(), "sensors": sensors}});
        writeln!(out, "{line}")?;
    } else {
        writeln!(out, "--")?;
        writeln!(
            out,
            "{} bytes, {frames} frames: {} accepted, {} rejected ({} CRC, {} COBS, {} oversize, \
             {} version, {} length, {} field), {} bytes discarded, {} packets lost",
            s.bytes_received,
            s.frames_accepted,
            s.frames_rejected(),
            s.crc_errors,
            s.cobs_errors,
            s.oversize_frames,
            s.version_errors,
            s.length_errors,
            s.field_errors,
            s.bytes_discarded,
            s.lost_packets()
        )?;
        for (id, c) in s.sensors.iter().enumerate() {
            if c.packets + c.announces > 0 {
                writeln!(
                    out,
                    "sensor {id:>2}: {} packets, {} lost, {} duplicates, {} announces",
                    c.packets, c.lost, c.duplicates, c.announces
                )?;
            }
        }
    }
    Ok(())
}

/// One readable line for a packet.
pub fn describe(packet: &Packet) -> String {
    let h = packet.header();
    let mut flags = String::new();
    let f = &h.faults;
    for (on, name) in [
        (f.accel, " FAULT:accel"),
        (f.gyro_a, " FAULT:gyro_a"),
        (f.gyro_b, " FAULT:gyro_b"),
        (f.compass, " FAULT:compass"),
    ] {
        if on {
            flags.push_str(name);
        }
    }
    let s = &h.saturation;
    for (on, name) in [
        (s.a_x, " 1x:a_x"),
        (s.a_z, " 1x:a_z"),
        (s.b_y, " 1x:b_y"),
        (s.b_z, " 1x:b_z"),
    ] {
        if on {
            flags.push_str(name);
        }
    }
    let head = format!(
        "sensor {:>2} seq {:>3} {:<13}",
        h.sensor.get(),
        h.seq,
        frame_name(h.compass_frame)
    );
    match packet {
        Packet::Half(p) => format!(
            "{head} half accel {:>5} {:>5} {:>5} gyro {:>4} {:>4} {:>4} {:>4}{flags}",
            p.accel.x, p.accel.y, p.accel.z, p.gyro.a_x, p.gyro.a_z, p.gyro.b_y, p.gyro.b_z
        ),
        Packet::Full(p) => format!(
            "{head} full accel {:>5} {:>5} {:>5} gyro {:>4} {:>4} {:>4} {:>4} compass {:>6.1} \
             {:>6.1} {:>6.1} vref{:?} {}{flags}",
            p.accel.x,
            p.accel.y,
            p.accel.z,
            p.gyro.a_x,
            p.gyro.a_z,
            p.gyro.b_y,
            p.gyro.b_z,
            f64::from(p.compass.heading) / 10.0,
            f64::from(p.compass.pitch) / 10.0,
            f64::from(p.compass.roll) / 10.0,
            p.vref.chip,
            p.vref.counts
        ),
        Packet::Announce(p) => {
            let a = &p.announce;
            format!(
                "{head} announce protocol {} firmware {}.{}.{} {} Hz compass every {} accel {:?}{} \
                 gyro {:?} adc {} mV vref {} {} announce every {}{flags}",
                a.protocol_version,
                a.firmware.major,
                a.firmware.minor,
                a.firmware.patch,
                a.sample_rate_hz,
                a.compass_every,
                a.accel_range,
                if a.accel_full_resolution { " full-res" } else { "" },
                a.gyro_mode,
                a.adc_reference_mv,
                a.vref_a,
                a.vref_b,
                a.announce_every
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reader that gives one byte per read, as a slow pipe does.
    struct Trickle<'a>(&'a [u8]);

    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let Some((&b, rest)) = self.0.split_first() else {
                return Ok(0);
            };
            if buf.is_empty() {
                return Ok(0);
            }
            buf[0] = b;
            self.0 = rest;
            Ok(1)
        }
    }

    #[test]
    fn a_recording_is_refused_with_the_commands_that_read_it() {
        let mut bytes = MCAP_MAGIC.to_vec();
        bytes.extend_from_slice(&[0x55; 300]);
        let mut out = Vec::new();
        let e = decode(&mut Trickle(&bytes), "suit.mcap", &mut out, false).unwrap_err();
        let e = e.to_string();
        assert!(e.starts_with("suit.mcap is an MCAP recording"), "{e}");
        assert!(e.contains("`tier2 replay suit.mcap`"), "{e}");
        assert!(
            e.contains("`tier2 export raw suit.mcap --out capture.bin`"),
            "{e}"
        );
        assert!(out.is_empty(), "printed before refusing");
        // Shorter than the magic, or not it: decoded as bytes.
        for bytes in [&MCAP_MAGIC[..5], b"\x00junk that is no frame"] {
            let mut out = Vec::new();
            decode(&mut Trickle(bytes), "x", &mut out, false).unwrap();
            let text = String::from_utf8(out).unwrap();
            assert!(text.contains(&format!("{} bytes", bytes.len())), "{text}");
        }
    }
}
