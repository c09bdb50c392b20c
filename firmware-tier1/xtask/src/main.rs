//! `cargo xtask size [--board NAME] [--elf PATH] [--no-build] [--top N]`: build a board in
//! release mode and print its footprint, read from the ELF's section headers with `object`.
//!
//! - flash = `.vector_table` + `.text` + `.rodata` + `.data` (the initial values of `.data`
//!   live in flash and are copied at reset);
//! - static RAM = `.data` + `.bss` + `.uninit` (the stack is not static: it is measured at run
//!   time, see the board READMEs).
//!
//! - stack: a worst-case bound computed from the machine code (`stack.rs`: prologues, call
//!   graph from `Reset`, one exception on top), or the reason it cannot be given.
//!
//! For `stm32f411` the limits are those of the thesis' PIC18 class (SENSORS.md: ≤ 32 KiB flash,
//! ≤ 4 KiB static RAM; the PIC's 4 KB is all its SRAM, so static RAM plus the stack bound are
//! held to it too) and exceeding any exits with status 1, so CI can run it as a check.

mod stack;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use object::{Object, ObjectSection, ObjectSymbol, SectionKind};

/// A board the xtask knows: its folder under `boards/`, its binary, its limits.
struct Board {
    name: &'static str,
    binary: &'static str,
    max_flash: Option<u64>,
    max_ram: Option<u64>,
}

const BOARDS: [Board; 2] = [
    Board {
        name: "stm32f411",
        binary: "tier1-stm32f411",
        max_flash: Some(32 * 1024),
        max_ram: Some(4 * 1024),
    },
    Board {
        // Nine nodes and the simulated garment: reported, not held to a single board's budget.
        name: "qemu-an386",
        binary: "tier1-qemu-an386",
        max_flash: None,
        max_ram: None,
    },
];

/// Section sizes sorted into what they cost.
#[derive(Debug, Default, PartialEq, Eq)]
struct Footprint {
    sections: BTreeMap<String, u64>,
    flash: u64,
    ram: u64,
}

/// Sort allocated sections into flash and RAM by name (cortex-m-rt's `link.x` names them);
/// an unknown allocated section with file contents is counted as flash, one without as RAM, so
/// nothing the linker placed is left out.
fn classify<'a>(sections: impl IntoIterator<Item = (&'a str, SectionKind, u64)>) -> Footprint {
    let mut f = Footprint::default();
    for (name, kind, size) in sections {
        if size == 0 {
            continue;
        }
        let (flash, ram) = match name {
            ".vector_table" | ".text" | ".rodata" => (true, false),
            ".data" => (true, true),
            ".bss" | ".uninit" => (false, true),
            _ => match kind {
                SectionKind::Text | SectionKind::ReadOnlyData | SectionKind::ReadOnlyString => {
                    (true, false)
                }
                SectionKind::Data => (true, true),
                SectionKind::UninitializedData => (false, true),
                // Debug info, symbol tables, notes: not loaded on the target.
                _ => continue,
            },
        };
        if flash {
            f.flash += size;
        }
        if ram {
            f.ram += size;
        }
        *f.sections.entry(name.to_string()).or_default() += size;
    }
    f
}

fn footprint(elf: &[u8]) -> Result<(Footprint, Vec<(String, u64)>), String> {
    let file = object::File::parse(elf).map_err(|e| format!("not an ELF object: {e}"))?;
    let sections: Vec<(String, SectionKind, u64)> = file
        .sections()
        .map(|s| (s.name().unwrap_or("?").to_string(), s.kind(), s.size()))
        .collect();
    let f = classify(sections.iter().map(|(n, k, s)| (n.as_str(), *k, *s)));
    let mut symbols: Vec<(String, u64)> = file
        .symbols()
        .filter(|s| s.size() > 0)
        .map(|s| (s.name().unwrap_or("?").to_string(), s.size()))
        .collect();
    symbols.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    Ok((f, symbols))
}

fn usage() -> String {
    "usage: cargo xtask size [--board stm32f411|qemu-an386] [--elf PATH] [--no-build] [--top N]"
        .to_string()
}

struct Args {
    board: String,
    elf: Option<PathBuf>,
    build: bool,
    top: usize,
}

fn parse(args: &[String]) -> Result<Args, String> {
    let mut it = args.iter();
    match it.next().map(String::as_str) {
        Some("size") => {}
        Some(other) => return Err(format!("unknown command {other:?}\n{}", usage())),
        None => return Err(usage()),
    }
    let mut out = Args {
        board: "stm32f411".into(),
        elf: None,
        build: true,
        top: 0,
    };
    while let Some(a) = it.next() {
        let mut value = || {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{a} needs a value"))
        };
        match a.as_str() {
            "--board" => out.board = value()?,
            "--elf" => {
                out.elf = Some(PathBuf::from(value()?));
                out.build = false;
            }
            "--no-build" => out.build = false,
            "--top" => out.top = value()?.parse().map_err(|e| format!("--top: {e}"))?,
            other => return Err(format!("unknown option {other:?}\n{}", usage())),
        }
    }
    Ok(out)
}

fn kib(bytes: u64) -> String {
    format!("{:.2} KiB", bytes as f64 / 1024.0)
}

fn run(args: Args) -> Result<bool, String> {
    let board = BOARDS
        .iter()
        .find(|b| b.name == args.board)
        .ok_or_else(|| format!("unknown board {:?}\n{}", args.board, usage()))?;
    let firmware = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = firmware.join("boards").join(board.name);
    let target_dir = dir.join("target");
    if args.build {
        // The board's own target dir, whatever CARGO_TARGET_DIR the caller's shell has, so the
        // ELF is where this command reads it.
        let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .args(["build", "--release"])
            .current_dir(&dir)
            .env("CARGO_TARGET_DIR", &target_dir)
            .status()
            .map_err(|e| format!("running cargo build in {}: {e}", dir.display()))?;
        if !status.success() {
            return Err(format!(
                "cargo build --release in {} failed: {status}",
                dir.display()
            ));
        }
    }
    let elf = args.elf.unwrap_or_else(|| {
        target_dir
            .join("thumbv7em-none-eabihf")
            .join("release")
            .join(board.binary)
    });
    let data = std::fs::read(&elf).map_err(|e| format!("reading {}: {e}", elf.display()))?;
    let (f, symbols) = footprint(&data).map_err(|e| format!("{}: {e}", elf.display()))?;

    println!("{} ({})", board.name, elf.display());
    for (name, size) in &f.sections {
        println!("  {name:<16} {size:>8} B");
    }
    let mut ok = true;
    for (what, used, limit) in [
        ("flash", f.flash, board.max_flash),
        ("static RAM", f.ram, board.max_ram),
    ] {
        match limit {
            Some(max) => {
                let verdict = if used <= max { "ok" } else { "OVER" };
                ok &= used <= max;
                println!(
                    "  {what:<16} {used:>8} B  ({}) of {} — {verdict}",
                    kib(used),
                    kib(max)
                );
            }
            None => println!("  {what:<16} {used:>8} B  ({})", kib(used)),
        }
    }
    match stack::analyse(&data) {
        Ok(bound) => {
            let total = bound.total();
            println!(
                "  stack bound      {total:>8} B  (main {} via {}; exception {} incl. {} B frame, via {})",
                bound.main.0,
                bound.main.1.len(),
                bound.exception.0,
                stack::EXCEPTION_FRAME,
                bound.exception.1.len()
            );
            println!("  deepest path     {}", demangle_path(&bound.main.1));
            if let Some(max) = board.max_ram {
                let used = f.ram + total;
                let verdict = if used <= max { "ok" } else { "OVER" };
                ok &= used <= max;
                println!(
                    "  RAM + stack      {used:>8} B  ({}) of {} — {verdict}",
                    kib(used),
                    kib(max)
                );
            }
        }
        Err(why) => println!("  stack bound      not computed: {why}"),
    }
    if args.top > 0 {
        println!("  largest symbols:");
        for (name, size) in symbols.iter().take(args.top) {
            println!("    {size:>7} B  {name}");
        }
    }
    Ok(ok)
}

/// Short names for a path of mangled symbols: the last path segment before the hash.
fn demangle_path(names: &[String]) -> String {
    names
        .iter()
        .map(|n| short_name(n))
        .collect::<Vec<_>>()
        .join(" → ")
}

fn short_name(mangled: &str) -> String {
    // Legacy mangling: _ZN<len><seg>...17h<hash>E; keep the last segment before the hash.
    let Some(body) = mangled.strip_prefix("_ZN") else {
        return mangled.to_string();
    };
    let mut rest = body;
    let mut segments = Vec::new();
    while let Some(len_end) = rest.find(|c: char| !c.is_ascii_digit()) {
        let Ok(len) = rest[..len_end].parse::<usize>() else {
            break;
        };
        let start = len_end;
        if len == 0 || start + len > rest.len() {
            break;
        }
        segments.push(&rest[start..start + len]);
        rest = &rest[start + len..];
    }
    segments.retain(|s| !(s.len() == 17 && s.starts_with('h')));
    segments
        .last()
        .map_or(mangled.to_string(), |s| s.to_string())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match parse(&args).and_then(run) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("footprint over the board's limit");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flash_and_ram_sums() {
        let f = classify([
            (".vector_table", SectionKind::ReadOnlyData, 0x400),
            (".text", SectionKind::Text, 10_000),
            (".rodata", SectionKind::ReadOnlyData, 2_000),
            (".data", SectionKind::Data, 16),
            (".gnu.sgstubs", SectionKind::Text, 0),
            (".bss", SectionKind::UninitializedData, 300),
            (".uninit", SectionKind::UninitializedData, 4),
            (".debug_info", SectionKind::Debug, 999_999),
            (".ARM.attributes", SectionKind::Other, 50),
        ]);
        assert_eq!(f.flash, 0x400 + 10_000 + 2_000 + 16);
        assert_eq!(f.ram, 16 + 300 + 4);
        assert_eq!(f.sections.len(), 6);
    }

    #[test]
    fn unknown_allocated_sections_are_not_dropped() {
        let f = classify([
            (".ramfunc", SectionKind::Data, 64),
            (".noinit2", SectionKind::UninitializedData, 8),
        ]);
        assert_eq!((f.flash, f.ram), (64, 72));
    }

    #[test]
    fn arguments() {
        let a = parse(&[
            "size".into(),
            "--board".into(),
            "qemu-an386".into(),
            "--top".into(),
            "5".into(),
        ])
        .unwrap();
        assert_eq!((a.board.as_str(), a.build, a.top), ("qemu-an386", true, 5));
        let a = parse(&["size".into(), "--elf".into(), "x.elf".into()]).unwrap();
        assert!(!a.build);
        assert!(parse(&["flash".into()]).is_err());
        assert!(parse(&["size".into(), "--top".into()]).is_err());
    }

    #[test]
    fn garbage_is_not_an_elf() {
        assert!(footprint(b"not an elf at all").is_err());
    }
}
