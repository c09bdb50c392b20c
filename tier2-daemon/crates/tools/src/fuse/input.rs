//! Opening an IMU log: a file or stdin (`-`), gzip-compressed or not. Compression is told by
//! the gzip magic bytes (1f 8b), not by the name, so `log.csv.gz`, a renamed file and a pipe
//! from `curl` all read the same; a `.gz` name on something else is refused.

use std::io::{BufRead, BufReader, Read};

use anyhow::{bail, Context, Result};
use flate2::bufread::MultiGzDecoder;

/// The first two bytes of every gzip member (RFC 1952).
pub const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Errors of the decompressor, marked as such (a truncated `.gz` is not a CSV error).
struct Gzip<R>(MultiGzDecoder<R>);

impl<R: BufRead> Read for Gzip<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.0
            .read(buf)
            .map_err(|e| std::io::Error::new(e.kind(), format!("gzip: {e}")))
    }
}

/// `input` as lines, decompressed when it starts with [`GZIP_MAGIC`]; `name` is for errors.
pub fn decompressed<'a, R: BufRead + 'a>(
    mut input: R,
    name: &str,
) -> Result<Box<dyn BufRead + 'a>> {
    let head = input
        .fill_buf()
        .with_context(|| format!("cannot read {name}"))?;
    if head.starts_with(&GZIP_MAGIC) {
        return Ok(Box::new(BufReader::new(Gzip(MultiGzDecoder::new(input)))));
    }
    if name.ends_with(".gz") && !head.is_empty() {
        bail!(
            "{name} is named .gz but is not gzip-compressed (it starts with {:02x?}, not 1f 8b)",
            &head[..head.len().min(2)]
        );
    }
    Ok(Box::new(input))
}

/// Open `path` (`-`: stdin) as lines, decompressing gzip.
pub fn open_log(path: &str) -> Result<Box<dyn BufRead>> {
    if path == "-" {
        return decompressed(BufReader::new(std::io::stdin()), "stdin");
    }
    let f = std::fs::File::open(path).with_context(|| format!("cannot open {path}"))?;
    decompressed(BufReader::new(f), path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use flate2::{write::GzEncoder, Compression};
    use std::io::Write;

    fn gz(text: &str) -> Vec<u8> {
        let mut e = GzEncoder::new(Vec::new(), Compression::default());
        e.write_all(text.as_bytes()).unwrap();
        e.finish().unwrap()
    }

    fn read_all(bytes: &[u8], name: &str) -> Result<String> {
        let mut s = String::new();
        decompressed(bytes, name)?.read_to_string(&mut s)?;
        Ok(s)
    }

    #[test]
    fn gzip_is_told_by_its_magic_not_its_name() {
        let text = "t,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0,9.8\n";
        assert_eq!(read_all(&gz(text), "log.csv.gz").unwrap(), text);
        assert_eq!(read_all(&gz(text), "renamed.csv").unwrap(), text);
        assert_eq!(read_all(text.as_bytes(), "log.csv").unwrap(), text);
        let e = read_all(text.as_bytes(), "log.csv.gz").unwrap_err();
        assert!(e.to_string().contains("not gzip-compressed"), "{e}");
        // Cut short: the error says it is the compression.
        let mut cut = gz(text);
        cut.truncate(cut.len() - 6);
        let e = read_all(&cut, "cut.csv.gz").unwrap_err();
        assert!(format!("{e:#}").contains("gzip:"), "{e:#}");
    }
}
