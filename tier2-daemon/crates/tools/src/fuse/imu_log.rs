//! The IMU log `tier2 fuse` and `tier2 joint` read: CSV with a header naming its columns, in any order.
//!
//! Required: `gx,gy,gz` (rad/s) and `ax,ay,az` (m/s²); optional a time column and `mx,my,mz`
//! (µT, all three or none; empty fields in a row mean "no magnetometer sample"). The time
//! column's name gives its unit ([`time::unit_of_name`]: `t_ms`, `timestamp_ns`, `time (us)`,
//! …; a bare `t`, `time` or `timestamp` is taken as seconds) unless `--time-unit` says
//! otherwise; rows carry it in seconds. Other columns (a pandas index, a label) are ignored. A
//! UTF-8 byte-order mark (Excel's "CSV UTF-8") is skipped, names are matched without case,
//! surrounding blanks or double quotes.

use std::io::BufRead;

use super::time::{self, TimeColumn, TimeUnit, UnitSource};

/// One parsed row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuRow {
    /// Time, s (converted from the column's unit), when the log has a time column.
    pub t: Option<f64>,
    /// Gyro, rad/s.
    pub gyro: [f32; 3],
    /// Accelerometer, m/s².
    pub accel: [f32; 3],
    /// Magnetometer, µT, if the row has one.
    pub mag: Option<[f32; 3]>,
    /// 1-based line number in its file.
    pub line: usize,
}

/// Why a log could not be read.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ImuLogError {
    /// Nothing at all, not even a header.
    #[error("the file is empty: expected a header naming the columns gx,gy,gz,ax,ay,az (and optionally t, mx,my,mz)")]
    Empty,
    /// A header without a column the filter needs.
    #[error("line 1: no column `{missing}` in the header `{header}` (needed: gx,gy,gz,ax,ay,az; optional: t, mx,my,mz)")]
    MissingColumn {
        /// The first missing column.
        missing: &'static str,
        /// The header as read.
        header: String,
    },
    /// Two columns that both name a time (`t` and `t_ms`).
    #[error("line 1: two time columns, `{first}` and `{second}`: keep one")]
    TwoTimeColumns {
        /// The first, as written.
        first: String,
        /// The second.
        second: String,
    },
    /// Some but not all of mx, my, mz in the header.
    #[error("line 1: the header has some of mx,my,mz but not all three: `{0}`")]
    PartialMagHeader(String),
    /// A column named twice.
    #[error("line 1, column {column}: `{name}` appears twice in the header")]
    DuplicateColumn {
        /// 1-based column.
        column: usize,
        /// Its name.
        name: &'static str,
    },
    /// A header and no data.
    #[error("no data rows after the header")]
    NoRows,
    /// A row too short to hold every column the header names.
    #[error("line {line}: {got} comma-separated fields, the header has {expected}")]
    FieldCount {
        /// 1-based line number.
        line: usize,
        /// Fields found.
        got: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// A field that is not a number.
    #[error("line {line}, column {column} (`{field}`): not a number: `{text}`")]
    NotANumber {
        /// 1-based line number.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Column name.
        field: &'static str,
        /// The text found.
        text: String,
    },
    /// NaN, infinity, or a value beyond f32's range (it would become infinite).
    #[error("line {line}, column {column} (`{field}`): `{text}` is not a finite 32-bit value; NaN, infinity and magnitudes above 3.4e38 are refused")]
    NotFinite {
        /// 1-based line number.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Column name.
        field: &'static str,
        /// The text found.
        text: String,
    },
    /// Some but not all magnetometer fields of a row empty.
    #[error("line {line}: magnetometer fields mx,my,mz must be all present or all empty")]
    PartialMag {
        /// 1-based line number.
        line: usize,
    },
    /// Not UTF-8, or reading failed.
    #[error("line {line}: {message}")]
    Io {
        /// 1-based line number.
        line: usize,
        /// The I/O error.
        message: String,
    },
}

/// Column names, in the order of [`Layout::index`].
const NAMES: [&str; 10] = ["t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz"];

/// A whole log: its rows and its time column, if it has one.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuLog {
    /// The rows, times in seconds.
    pub rows: Vec<ImuRow>,
    /// The time column: name, unit and where the unit came from.
    pub time: Option<TimeColumn>,
}

/// Where each known column is (0-based field index), from the header.
#[derive(Debug, Clone, PartialEq)]
struct Layout {
    index: [Option<usize>; 10],
    fields: usize,
    /// The time column's name as written and the unit it names.
    time: Option<(String, Option<TimeUnit>)>,
}

impl Layout {
    fn from_header(text: &str) -> Result<Layout, ImuLogError> {
        let mut index = [None; 10];
        let mut fields = 0;
        let mut time: Option<(String, Option<TimeUnit>)> = None;
        for (i, raw) in text.split(',').enumerate() {
            fields += 1;
            let written = raw.trim().trim_matches('"').trim();
            let name = written.to_lowercase();
            if let Some(unit) = time::unit_of_name(&name) {
                if let Some((first, _)) = &time {
                    return Err(ImuLogError::TwoTimeColumns {
                        first: first.clone(),
                        second: written.to_string(),
                    });
                }
                time = Some((written.to_string(), unit));
                index[0] = Some(i);
                continue;
            }
            if let Some(k) = NAMES.iter().position(|n| *n == name) {
                if index[k].is_some() {
                    return Err(ImuLogError::DuplicateColumn {
                        column: i + 1,
                        name: NAMES[k],
                    });
                }
                index[k] = Some(i);
            }
        }
        if let Some(k) = (1..7).find(|&k| index[k].is_none()) {
            return Err(ImuLogError::MissingColumn {
                missing: NAMES[k],
                header: text.to_string(),
            });
        }
        let mags = (7..10).filter(|&k| index[k].is_some()).count();
        if mags != 0 && mags != 3 {
            return Err(ImuLogError::PartialMagHeader(text.to_string()));
        }
        Ok(Layout {
            index,
            fields,
            time,
        })
    }

    fn has_mag(&self) -> bool {
        self.index[7].is_some()
    }

    /// The last field a row must have.
    fn needed(&self) -> usize {
        self.index.iter().flatten().max().map_or(0, |m| m + 1)
    }
}

/// Parse a whole log, the time unit from the header. Rows are checked as they come; the first
/// bad one ends the read with an error naming its line and column.
pub fn read_imu_log(input: &mut dyn BufRead) -> Result<Vec<ImuRow>, ImuLogError> {
    read_log(input, None).map(|log| log.rows)
}

/// Parse a whole log; `unit`, if given, is the time column's unit whatever its name says.
pub fn read_log(input: &mut dyn BufRead, unit: Option<TimeUnit>) -> Result<ImuLog, ImuLogError> {
    let mut rows = Vec::new();
    let mut line = String::new();
    let mut number = 0usize;
    let mut layout = None;
    loop {
        line.clear();
        let n = input.read_line(&mut line).map_err(|e| ImuLogError::Io {
            line: number + 1,
            message: e.to_string(),
        })?;
        if n == 0 {
            break;
        }
        number += 1;
        let mut text = line.trim_end_matches(['\n', '\r']);
        if number == 1 {
            text = text.strip_prefix('\u{feff}').unwrap_or(text);
        }
        let Some(l) = &layout else {
            layout = Some(Layout::from_header(text)?);
            continue;
        };
        if text.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = text.split(',').collect();
        rows.push(parse_row(&fields, l, number, time_unit(l, unit))?);
    }
    let Some(l) = layout else {
        return Err(ImuLogError::Empty);
    };
    if rows.is_empty() {
        return Err(ImuLogError::NoRows);
    }
    let time = l.time.as_ref().map(|(name, named)| TimeColumn {
        name: name.clone(),
        unit: time_unit(&l, unit),
        source: match (unit, named) {
            (Some(_), _) => UnitSource::Flag,
            (None, Some(_)) => UnitSource::Header,
            (None, None) => UnitSource::Assumed,
        },
        named: *named,
    });
    Ok(ImuLog { rows, time })
}

/// The time column's unit: the flag's, else the header's, else seconds.
fn time_unit(l: &Layout, flag: Option<TimeUnit>) -> TimeUnit {
    flag.or(l.time.as_ref().and_then(|t| t.1))
        .unwrap_or(TimeUnit::S)
}

fn parse_row(
    fields: &[&str],
    l: &Layout,
    line: usize,
    unit: TimeUnit,
) -> Result<ImuRow, ImuLogError> {
    if fields.len() < l.needed() {
        return Err(ImuLogError::FieldCount {
            line,
            got: fields.len(),
            expected: l.fields,
        });
    }
    let text = |k: usize| l.index[k].map(|i| fields[i].trim());
    let num = |k: usize| -> Result<f64, ImuLogError> {
        let i = l.index[k].unwrap_or(0);
        let t = fields[i].trim();
        let v: f64 = t.parse().map_err(|_| ImuLogError::NotANumber {
            line,
            column: i + 1,
            field: NAMES[k],
            text: t.to_string(),
        })?;
        // Every value goes on as f32 except t; one that overflows it would turn infinite.
        if !v.is_finite() || (k > 0 && !(v as f32).is_finite()) {
            return Err(ImuLogError::NotFinite {
                line,
                column: i + 1,
                field: NAMES[k],
                text: t.to_string(),
            });
        }
        Ok(v)
    };
    let t = match l.index[0] {
        Some(_) => Some(unit.to_seconds(num(0)?)),
        None => None,
    };
    let gyro = [num(1)? as f32, num(2)? as f32, num(3)? as f32];
    let accel = [num(4)? as f32, num(5)? as f32, num(6)? as f32];
    let mag = if l.has_mag() {
        let empty = (7..10).filter(|&k| text(k) == Some("")).count();
        match empty {
            3 => None,
            0 => Some([num(7)? as f32, num(8)? as f32, num(9)? as f32]),
            _ => return Err(ImuLogError::PartialMag { line }),
        }
    } else {
        None
    };
    Ok(ImuRow {
        t,
        gyro,
        accel,
        mag,
        line,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(s: &str) -> Result<Vec<ImuRow>, ImuLogError> {
        read_imu_log(&mut s.as_bytes())
    }

    #[test]
    fn columns_by_name_in_any_order_with_extras() {
        let rows = read("az,label,gx,gy,gz,ax,ay\n9.8,a,0.1,0.2,0.3,1,2\n").unwrap();
        assert_eq!(rows[0].gyro, [0.1, 0.2, 0.3]);
        assert_eq!(rows[0].accel, [1.0, 2.0, 9.8]);
        assert_eq!((rows[0].t, rows[0].mag), (None, None));
    }

    #[test]
    fn bom_and_quoted_names_are_accepted() {
        let rows = read("\u{feff}\"t\",\"gx\",gy,gz,ax,ay,az\r\n0.5,1,2,3,4,5,6\r\n").unwrap();
        assert_eq!(rows[0].t, Some(0.5));
    }

    #[test]
    fn time_units_from_the_header_or_the_flag() {
        let rows = read("t_ms,gx,gy,gz,ax,ay,az\n20,1,2,3,4,5,6\n").unwrap();
        assert_eq!(rows[0].t, Some(0.02));
        let log = read_log(
            &mut "Timestamp_ns,gx,gy,gz,ax,ay,az\n5000000,1,2,3,4,5,6\n".as_bytes(),
            None,
        )
        .unwrap();
        assert_eq!(log.rows[0].t, Some(0.005));
        let time = log.time.unwrap();
        assert_eq!(
            (time.name.as_str(), time.unit, time.source),
            ("Timestamp_ns", TimeUnit::Ns, UnitSource::Header)
        );
        assert_eq!(time.override_note(), None);
        // A bare `t` is seconds, said to be assumed; the flag overrides either, and says so.
        let log = read_log(
            &mut "t,gx,gy,gz,ax,ay,az\n20,1,2,3,4,5,6\n".as_bytes(),
            None,
        )
        .unwrap();
        assert_eq!(
            (log.rows[0].t, log.time.unwrap().source),
            (Some(20.0), UnitSource::Assumed)
        );
        let log = read_log(
            &mut "t_s,gx,gy,gz,ax,ay,az\n20,1,2,3,4,5,6\n".as_bytes(),
            Some(TimeUnit::Ms),
        )
        .unwrap();
        assert_eq!(log.rows[0].t, Some(0.02));
        let note = log.time.unwrap().override_note().unwrap();
        assert_eq!(
            note,
            "--time-unit ms overrides the s that the column name `t_s` says"
        );
        let e = read("t,t_ms,gx,gy,gz,ax,ay,az\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 1: two time columns, `t` and `t_ms`: keep one"
        );
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = read("t,gx,gy,gz,ax,ay,az\n0,1,2,3,4,5,6\n0.1,1,x,3,4,5,6\n").unwrap_err();
        assert_eq!(e.to_string(), "line 3, column 3 (`gy`): not a number: `x`");
        let e = read("t,gx,gy,gz,ax,ay,az\n0,1e300,2,3,4,5,6\n").unwrap_err();
        assert!(
            matches!(
                e,
                ImuLogError::NotFinite {
                    line: 2,
                    column: 2,
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(read("").unwrap_err(), ImuLogError::Empty);
        assert_eq!(
            read("gx,gy,gz,ax,ay,az\n").unwrap_err(),
            ImuLogError::NoRows
        );
        let e = read("t,gx,gy,ax,ay,az\n").unwrap_err();
        assert!(e.to_string().contains("no column `gz`"), "{e}");
        let e = read("gx,gy,gz,ax,ay,az,mx,my\n").unwrap_err();
        assert!(matches!(e, ImuLogError::PartialMagHeader(_)));
        let e = read("gx,gy,gz,ax,ay,az,gx\n").unwrap_err();
        assert_eq!(
            e,
            ImuLogError::DuplicateColumn {
                column: 7,
                name: "gx"
            }
        );
        let e = read("gx,gy,gz,ax,ay,az,mx,my,mz\n1,2,3,4,5,6,1,,\n").unwrap_err();
        assert_eq!(e, ImuLogError::PartialMag { line: 2 });
        let e = read("gx,gy,gz,ax,ay,az\n1,2,3\n").unwrap_err();
        assert!(matches!(
            e,
            ImuLogError::FieldCount {
                line: 2,
                got: 3,
                expected: 6
            }
        ));
    }
}
