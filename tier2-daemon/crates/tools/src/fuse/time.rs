//! The time column of an IMU log (`tier2 fuse`, `tier2 joint`): its unit from the header name
//! (`t_ms`, `timestamp_ns`, `time (us)`, …) or `--time-unit`, and the checks that keep a log in
//! milliseconds from being integrated as seconds: a `--rate` that contradicts the times, and a
//! spacing no IMU log has while the unit was only assumed.

use std::fmt;

/// A unit of the time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TimeUnit {
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds.
    Us,
    /// Nanoseconds.
    Ns,
}

impl TimeUnit {
    /// Every unit, largest first.
    pub const ALL: [TimeUnit; 4] = [TimeUnit::S, TimeUnit::Ms, TimeUnit::Us, TimeUnit::Ns];

    /// Units of this kind in a second.
    pub fn per_second(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e3,
            TimeUnit::Us => 1e6,
            TimeUnit::Ns => 1e9,
        }
    }

    /// Its flag value and symbol (`s`, `ms`, `us`, `ns`).
    pub fn name(self) -> &'static str {
        match self {
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "us",
            TimeUnit::Ns => "ns",
        }
    }

    /// A value in this unit as seconds (a division: 20 ms is exactly the double nearest 0.02).
    pub fn to_seconds(self, v: f64) -> f64 {
        v / self.per_second()
    }

    /// The unit a spelling names: `s`, `sec`, `seconds`, `ms`, `msec`, `millis`, `us`, `µs`,
    /// `usec`, `ns`, `nsec`, `nanos`, …
    fn parse(text: &str) -> Option<TimeUnit> {
        Some(match text {
            "s" | "sec" | "secs" | "second" | "seconds" => TimeUnit::S,
            "ms" | "msec" | "msecs" | "millis" | "millisecond" | "milliseconds" => TimeUnit::Ms,
            "us" | "µs" | "μs" | "usec" | "usecs" | "micros" | "microsecond" | "microseconds" => {
                TimeUnit::Us
            }
            "ns" | "nsec" | "nsecs" | "nanos" | "nanosecond" | "nanoseconds" => TimeUnit::Ns,
            _ => return None,
        })
    }
}

impl fmt::Display for TimeUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Where the unit of a log's time column came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitSource {
    /// The header named it (`t_ms`).
    Header,
    /// `--time-unit`, over what the header said (if anything).
    Flag,
    /// A bare name (`t`, `time`, `timestamp`): taken as seconds.
    Assumed,
}

/// A log's time column: its name as written, its unit and where that came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TimeColumn {
    /// The header's name for it, as written (trimmed).
    pub name: String,
    /// Its unit.
    pub unit: TimeUnit,
    /// Where the unit came from.
    pub source: UnitSource,
    /// The unit the header names, if any (what `--time-unit` overrode).
    pub named: Option<TimeUnit>,
}

impl TimeColumn {
    /// When `--time-unit` overrides the unit the header names: the sentence that says so.
    pub fn override_note(&self) -> Option<String> {
        match (self.source, self.named) {
            (UnitSource::Flag, Some(n)) if n != self.unit => Some(format!(
                "--time-unit {} overrides the {n} that the column name `{}` says",
                self.unit, self.name
            )),
            (UnitSource::Flag, None) => Some(format!(
                "--time-unit {}: the `{}` column is read in {}",
                self.unit, self.name, self.unit
            )),
            _ => None,
        }
    }
}

/// Bare names of a time column.
const BASES: [&str; 5] = ["t", "time", "timestamp", "ts", "stamp"];

/// The unit a header name gives a time column: `Some(Some(unit))` for `t_ms`, `time (s)`,
/// `timestamp[ns]`, `timeUs` lowered to `timeus` …; `Some(None)` for a bare `t`/`time`/
/// `timestamp`; `None` when the name is not a time column. `name` is lower-case and trimmed.
pub fn unit_of_name(name: &str) -> Option<Option<TimeUnit>> {
    let name = name.trim();
    if BASES.contains(&name) {
        return Some(None);
    }
    for base in BASES {
        let Some(rest) = name.strip_prefix(base) else {
            continue;
        };
        // `t_ms`, `t-ms`, `t ms`, `t(ms)`, `t [ms]`, `t.ms`; or glued on a long base (`timems`,
        // from `timeMs`) — not on `t`/`ts`, where `tus` or `tsec` would be too easy a guess.
        let sep = rest.starts_with(['_', '-', ' ', '(', '[', '.']);
        if !sep && base.len() < 4 {
            continue;
        }
        let unit = rest
            .trim_start_matches(['_', '-', ' ', '(', '[', '.'])
            .trim_end_matches([')', ']', ' ']);
        if let Some(u) = TimeUnit::parse(unit) {
            return Some(Some(u));
        }
    }
    None
}

/// The median of the steps between consecutive times, s (`None` with fewer than two).
pub fn median_spacing(t: &[f64]) -> Option<f64> {
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f64::total_cmp);
    Some(steps[steps.len() / 2])
}

/// A duration, s, in the unit that reads best (`20 ms`, `2.5 s`, `125 µs`).
pub fn human_period(s: f64) -> String {
    let (v, u) = if s >= 1.0 {
        (s, "s")
    } else if s >= 1e-3 {
        (s * 1e3, "ms")
    } else if s >= 1e-6 {
        (s * 1e6, "µs")
    } else {
        (s * 1e9, "ns")
    };
    format!("{} {u}", short(v))
}

/// A number with at most 4 significant digits, no trailing zeros.
pub fn short(v: f64) -> String {
    let digits = if v.abs() >= 1000.0 {
        0
    } else if v.abs() >= 100.0 {
        1
    } else if v.abs() >= 10.0 {
        2
    } else {
        3
    };
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Sample rates an IMU log plausibly has, Hz: a period of 0.5 s or more, or under 10 µs,
/// is a unit misread (milliseconds taken as seconds make a 100-Hz log 0.1 Hz).
pub const PLAUSIBLE_HZ: (f64, f64) = (2.0, 100_000.0);

/// Rates an IMU log typically has, Hz: what a suggested unit must give.
const TYPICAL_HZ: (f64, f64) = (10.0, 10_000.0);

/// Another unit that makes `period_s` (computed in the column's unit) a typical rate — or,
/// given `target_hz`, the rate `--rate` says — and that rate.
fn other_reading(
    period_s: f64,
    column: &TimeColumn,
    target_hz: Option<f64>,
) -> Option<(TimeUnit, f64)> {
    let raw = period_s * column.unit.per_second();
    TimeUnit::ALL.into_iter().find_map(|u| {
        let hz = u.per_second() / raw;
        let fits = match target_hz {
            Some(r) => (r / hz - 1.0).abs() <= RATE_TOLERANCE,
            None => (TYPICAL_HZ.0..=TYPICAL_HZ.1).contains(&hz),
        };
        (u != column.unit && fits).then_some((u, hz))
    })
}

/// What to tell a user whose unit may be wrong: how it was read, and a unit that reads right.
fn unit_hint(period_s: f64, column: &TimeColumn, target_hz: Option<f64>) -> String {
    let how = match column.source {
        UnitSource::Assumed => format!("`{}` names no unit and is taken as seconds", column.name),
        UnitSource::Header => format!("`{}` is read as {}", column.name, column.unit),
        UnitSource::Flag => format!("--time-unit {} was given", column.unit),
    };
    match other_reading(period_s, column, target_hz) {
        Some((u, hz)) => format!(
            "{how}; in {u} it would be {} Hz: give --time-unit {u} (or name the column `t_{u}`)",
            short(hz)
        ),
        None => format!("{how}; --time-unit s|ms|us|ns gives its unit"),
    }
}

/// Refuse a spacing that no IMU log has, when the unit was only assumed (a bare `t`): the
/// likeliest cause is a column in ms or µs. A unit named by the header or the flag is taken
/// at its word (the filters' own limit still applies).
pub fn check_plausible(period_s: f64, column: &TimeColumn) -> Result<(), String> {
    let hz = 1.0 / period_s;
    if column.source != UnitSource::Assumed || (PLAUSIBLE_HZ.0..=PLAUSIBLE_HZ.1).contains(&hz) {
        return Ok(());
    }
    Err(format!(
        "the `{}` column's median spacing is {} ({} Hz), not an IMU's sample rate: {}; \
         or --time-unit s if it is in seconds",
        column.name,
        human_period(period_s),
        short(hz),
        unit_hint(period_s, column, None)
    ))
}

/// A `--rate` more than this fraction off the times' median spacing is refused.
pub const RATE_TOLERANCE: f64 = 0.1;

/// Refuse a `--rate` that contradicts the times: both numbers, and the unit hint.
pub fn check_rate(rate_hz: f64, period_s: f64, column: &TimeColumn) -> Result<(), String> {
    let from_t = 1.0 / period_s;
    if (rate_hz / from_t - 1.0).abs() <= RATE_TOLERANCE {
        return Ok(());
    }
    Err(format!(
        "--rate {} Hz but the `{}` column's median spacing is {} ({} Hz), more than {} % apart: \
         fix --rate, or check the column's unit ({})",
        short(rate_hz),
        column.name,
        human_period(period_s),
        short(from_t),
        RATE_TOLERANCE * 100.0,
        unit_hint(period_s, column, Some(rate_hz))
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_names_give_units() {
        for (name, unit) in [
            ("t_s", TimeUnit::S),
            ("time_s", TimeUnit::S),
            ("time (s)", TimeUnit::S),
            ("t_sec", TimeUnit::S),
            ("t_ms", TimeUnit::Ms),
            ("timestamp_ms", TimeUnit::Ms),
            ("time_ms", TimeUnit::Ms),
            ("time[ms]", TimeUnit::Ms),
            ("timems", TimeUnit::Ms),
            ("t_us", TimeUnit::Us),
            ("time_us", TimeUnit::Us),
            ("t_µs", TimeUnit::Us),
            ("timestamp_us", TimeUnit::Us),
            ("t_ns", TimeUnit::Ns),
            ("timestamp_ns", TimeUnit::Ns),
            ("time_nsec", TimeUnit::Ns),
        ] {
            assert_eq!(unit_of_name(name), Some(Some(unit)), "{name}");
        }
        for bare in ["t", "time", "timestamp"] {
            assert_eq!(unit_of_name(bare), Some(None), "{bare}");
        }
        for other in ["temp", "tus", "gx", "tilt_ms", "t_hours", "timestamp_x"] {
            assert_eq!(unit_of_name(other), None, "{other}");
        }
    }

    fn bare() -> TimeColumn {
        TimeColumn {
            name: "t".into(),
            unit: TimeUnit::S,
            source: UnitSource::Assumed,
            named: None,
        }
    }

    #[test]
    fn milliseconds_read_as_seconds_get_the_hint() {
        // A 50-Hz log in ms read as s: 20 "s" apart.
        let e = check_plausible(20.0, &bare()).unwrap_err();
        assert!(e.contains("median spacing is 20 s (0.05 Hz)"), "{e}");
        assert!(
            e.contains("in ms it would be 50 Hz: give --time-unit ms"),
            "{e}"
        );
        // 100 Hz in ms: 10 "s", under the filters' 10-s step, so it used to pass.
        assert!(check_plausible(10.0, &bare()).is_err());
        assert!(check_plausible(0.01, &bare()).is_ok());
        // Named in the header or given: taken at its word.
        let named = TimeColumn {
            source: UnitSource::Header,
            name: "t_s".into(),
            ..bare()
        };
        assert!(check_plausible(20.0, &named).is_ok());
    }

    #[test]
    fn a_rate_against_the_times_is_refused_with_both_numbers() {
        let e = check_rate(100.0, 0.02, &bare()).unwrap_err();
        assert!(
            e.starts_with("--rate 100 Hz but the `t` column's median spacing is 20 ms (50 Hz)"),
            "{e}"
        );
        assert!(check_rate(50.0, 0.02, &bare()).is_ok());
        assert!(check_rate(54.0, 0.02, &bare()).is_ok());
        assert!(check_rate(56.0, 0.02, &bare()).is_err());
        // ms as s at --rate 100: the hint names the unit that agrees.
        let e = check_rate(100.0, 10.0, &bare()).unwrap_err();
        assert!(e.contains("in ms it would be 100 Hz"), "{e}");
    }

    #[test]
    fn numbers_read_short() {
        assert_eq!(human_period(0.02), "20 ms");
        assert_eq!(human_period(2.5), "2.5 s");
        assert_eq!(human_period(125e-6), "125 µs");
        assert_eq!(short(1.0 / 3.0), "0.333");
        assert_eq!(short(100.0), "100");
    }
}
