//! Worst-case stack depth of a Thumb-2 (Cortex-M) ELF, computed from the machine code.
//!
//! For each function symbol the prologue's stack growth is read off its instructions (`push`,
//! `str rX, [sp, #-4]!`, `vpush`, `sub sp, #imm`, `subw sp, #imm`; ARMv7-M ARM, A7.7), and its
//! callees from `bl`, and from `b`/`b.w`/`b<cond>.w` that leave the function (tail calls). The
//! bound is the deepest path through that call graph from `Reset`, plus one exception: the
//! deepest handler in the vector table with the 104 bytes the core stacks for it (8 words plus
//! the 18-word FP context of a Cortex-M4F, ARMv7-M ARM B1.5.7).
//!
//! It is refused, not guessed, when the code could grow the stack in a way the analysis cannot
//! see: recursion, `sub sp, sp, rN` (a dynamic allocation), or an indirect call (`blx rN`,
//! `bx rN` other than `bx lr`) on a path from a root. Data in code (ARM ELF `$d` mapping
//! symbols) is skipped. Over-counting is possible (a function with two prologues on different
//! paths counts both); under-counting is not, for code the decoder accepts.

use std::collections::{BTreeMap, HashMap};

use object::{Object, ObjectSection, ObjectSymbol, SymbolKind};

/// What the decoder learnt about one function.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Function {
    /// Symbol name.
    pub name: String,
    /// Bytes its prologue(s) take off the stack.
    pub frame: u64,
    /// Addresses it calls or tail-calls.
    pub calls: Vec<u64>,
    /// It makes an indirect call or jump.
    pub indirect: bool,
    /// It moves `sp` by a register amount.
    pub dynamic: bool,
}

/// Effect of one instruction, as far as the analysis cares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effect {
    /// Grows the stack by this many bytes.
    Grow(u64),
    /// Calls (or branches to) this address.
    Branch(u64),
    /// Indirect call or jump.
    Indirect,
    /// `sub sp, sp, rN`.
    Dynamic,
    /// Nothing of interest.
    None,
}

fn sign_extend(value: u32, bits: u32) -> i64 {
    let shift = 32 - bits;
    ((value << shift) as i32 >> shift) as i64
}

/// ThumbExpandImm (ARMv7-M ARM A5.3.2) for the plain and rotated forms `sub.w` uses.
fn thumb_expand_imm(imm12: u32) -> u32 {
    if imm12 >> 10 == 0 {
        let imm8 = imm12 & 0xFF;
        match (imm12 >> 8) & 3 {
            0 => imm8,
            1 => imm8 << 16 | imm8,
            2 => imm8 << 24 | imm8 << 8,
            _ => imm8 << 24 | imm8 << 16 | imm8 << 8 | imm8,
        }
    } else {
        let unrotated = 0x80 | (imm12 & 0x7F);
        unrotated.rotate_right(imm12 >> 7)
    }
}

/// Decode a 16-bit instruction at `pc`.
pub fn decode16(pc: u64, hw: u16) -> Effect {
    let hw = u32::from(hw);
    if hw & 0xFE00 == 0xB400 {
        // PUSH T1: registers r0–r7, M = lr.
        let regs = (hw & 0xFF).count_ones() + (hw >> 8 & 1);
        return Effect::Grow(4 * u64::from(regs));
    }
    if hw & 0xFF80 == 0xB080 {
        // SUB SP, SP, #imm7·4 (T1).
        return Effect::Grow(4 * u64::from(hw & 0x7F));
    }
    if hw & 0xFF87 == 0x4780 {
        // BLX Rm.
        return Effect::Indirect;
    }
    if hw & 0xFF87 == 0x4700 && (hw >> 3 & 0xF) != 14 {
        // BX Rm, not a return through lr.
        return Effect::Indirect;
    }
    if hw & 0xF800 == 0xE000 {
        // B T2.
        let off = sign_extend((hw & 0x7FF) << 1, 12);
        return Effect::Branch((pc as i64 + 4 + off) as u64);
    }
    if hw & 0xF000 == 0xD000 && (hw >> 8 & 0xF) < 0xE {
        // B<cond> T1.
        let off = sign_extend((hw & 0xFF) << 1, 9);
        return Effect::Branch((pc as i64 + 4 + off) as u64);
    }
    Effect::None
}

/// Decode a 32-bit instruction (halfwords `hw1`, `hw2`) at `pc`.
pub fn decode32(pc: u64, hw1: u16, hw2: u16) -> Effect {
    let (h1, h2) = (u32::from(hw1), u32::from(hw2));
    if h1 == 0xE92D {
        // PUSH T2 (STMDB sp!, {..}); bit 13 must be 0, bit 15 (pc) too.
        return Effect::Grow(4 * u64::from((h2 & 0x5FFF).count_ones()));
    }
    if h1 == 0xF84D && h2 & 0x0FFF == 0x0D04 {
        // PUSH T3: STR Rt, [sp, #-4]!.
        return Effect::Grow(4);
    }
    if h1 & 0xFFBF == 0xED2D {
        // VPUSH T1/T2: imm8 words.
        return Effect::Grow(4 * u64::from(h2 & 0xFF));
    }
    if h1 & 0xFBFF == 0xF1AD && h2 & 0x8F00 == 0x0D00 {
        // SUB.W SP, SP, #const (T2, S = 0).
        let imm12 = (h1 >> 10 & 1) << 11 | (h2 >> 12 & 7) << 8 | (h2 & 0xFF);
        return Effect::Grow(u64::from(thumb_expand_imm(imm12)));
    }
    if h1 & 0xFBFF == 0xF2AD && h2 & 0x8F00 == 0x0D00 {
        // SUBW SP, SP, #imm12 (T3).
        let imm12 = (h1 >> 10 & 1) << 11 | (h2 >> 12 & 7) << 8 | (h2 & 0xFF);
        return Effect::Grow(u64::from(imm12));
    }
    if h1 == 0xEBAD && h2 & 0x0F00 == 0x0D00 {
        // SUB.W SP, SP, Rm (register): a dynamic frame.
        return Effect::Dynamic;
    }
    if h1 & 0xF800 == 0xF000 && h2 & 0x8000 == 0x8000 {
        let s = h1 >> 10 & 1;
        let (j1, j2) = (h2 >> 13 & 1, h2 >> 11 & 1);
        match h2 & 0x5000 {
            // BL (T1) and B.W (T4): S:I1:I2:imm10:imm11:0.
            0x5000 | 0x1000 => {
                let i1 = !(j1 ^ s) & 1;
                let i2 = !(j2 ^ s) & 1;
                let imm = s << 24 | i1 << 23 | i2 << 22 | (h1 & 0x3FF) << 12 | (h2 & 0x7FF) << 1;
                return Effect::Branch((pc as i64 + 4 + sign_extend(imm, 25)) as u64);
            }
            // B<cond>.W (T3): S:J2:J1:imm6:imm11:0 (cond 111x are other instructions).
            0x0000 if (h1 >> 6 & 0xF) < 0xE => {
                let imm = s << 20 | j2 << 19 | j1 << 18 | (h1 & 0x3F) << 12 | (h2 & 0x7FF) << 1;
                return Effect::Branch((pc as i64 + 4 + sign_extend(imm, 21)) as u64);
            }
            _ => {}
        }
    }
    Effect::None
}

/// Walk `code` (starting at `start`), skipping `data` ranges, and sum up what it does.
fn scan(name: &str, start: u64, code: &[u8], data: &[(u64, u64)]) -> Function {
    let mut f = Function {
        name: name.to_string(),
        ..Function::default()
    };
    let end = start + code.len() as u64;
    let mut i = 0usize;
    while i + 1 < code.len() {
        let pc = start + i as u64;
        if let Some(&(_, to)) = data.iter().find(|(from, to)| (*from..*to).contains(&pc)) {
            i = (to - start) as usize;
            continue;
        }
        let hw1 = u16::from_le_bytes([code[i], code[i + 1]]);
        let wide = matches!(hw1 >> 11, 0b11101..=0b11111);
        let effect = if wide {
            if i + 3 >= code.len() {
                break;
            }
            let hw2 = u16::from_le_bytes([code[i + 2], code[i + 3]]);
            i += 4;
            decode32(pc, hw1, hw2)
        } else {
            i += 2;
            decode16(pc, hw1)
        };
        match effect {
            Effect::Grow(n) => f.frame += n,
            // A branch inside the function is control flow, not a call.
            Effect::Branch(t) if !(start..end).contains(&t) => f.calls.push(t),
            Effect::Branch(_) | Effect::None => {}
            Effect::Indirect => f.indirect = true,
            Effect::Dynamic => f.dynamic = true,
        }
    }
    f
}

/// The analysis' result.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StackBound {
    /// Deepest path from `Reset`, bytes, and its functions.
    pub main: (u64, Vec<String>),
    /// Deepest exception handler path, bytes (hardware frame included), and its functions.
    pub exception: (u64, Vec<String>),
}

impl StackBound {
    /// The bound: the main path with one exception on top.
    pub fn total(&self) -> u64 {
        self.main.0 + self.exception.0
    }
}

/// Bytes the Cortex-M4F stacks on exception entry with the FP context (26 words).
pub const EXCEPTION_FRAME: u64 = 104;

struct Graph {
    functions: BTreeMap<u64, Function>,
    /// (start, end) of every function, for mapping branch targets.
    ranges: Vec<(u64, u64)>,
}

impl Graph {
    fn owner(&self, addr: u64) -> Option<u64> {
        self.ranges
            .iter()
            .find(|(s, e)| (*s..*e).contains(&addr))
            .map(|(s, _)| *s)
    }

    /// Deepest path from `root`: (bytes, names), or why there is none.
    fn deepest(
        &self,
        root: u64,
        memo: &mut HashMap<u64, (u64, Vec<String>)>,
        path: &mut Vec<u64>,
    ) -> Result<(u64, Vec<String>), String> {
        if let Some(r) = memo.get(&root) {
            return Ok(r.clone());
        }
        let Some(f) = self.functions.get(&root) else {
            return Err(format!("call to {root:#x}, which is not a function symbol"));
        };
        if path.contains(&root) {
            let names: Vec<&str> = path
                .iter()
                .skip_while(|a| **a != root)
                .filter_map(|a| self.functions.get(a).map(|f| f.name.as_str()))
                .collect();
            return Err(format!("recursion: {} → {}", names.join(" → "), f.name));
        }
        if f.dynamic {
            return Err(format!("{} moves sp by a register amount", f.name));
        }
        if f.indirect {
            return Err(format!("{} makes an indirect call", f.name));
        }
        path.push(root);
        let mut best = (0u64, Vec::new());
        for &t in &f.calls {
            let Some(callee) = self.owner(t) else {
                path.pop();
                return Err(format!(
                    "{} branches to {t:#x}, outside every function",
                    f.name
                ));
            };
            let r = self.deepest(callee, memo, path)?;
            if r.0 > best.0 {
                best = r;
            }
        }
        path.pop();
        let mut names = vec![f.name.clone()];
        names.extend(best.1);
        let result = (f.frame + best.0, names);
        memo.insert(root, result.clone());
        Ok(result)
    }
}

/// Analyse an ELF: the bound, or why it cannot be given.
pub fn analyse(elf: &[u8]) -> Result<StackBound, String> {
    let file = object::File::parse(elf).map_err(|e| format!("not an ELF object: {e}"))?;
    let text = file.section_by_name(".text").ok_or("no .text section")?;
    let (text_start, text_data) = (text.address(), text.data().map_err(|e| e.to_string())?);
    let text_end = text_start + text_data.len() as u64;

    // ARM mapping symbols: `$d` starts data, `$t` (or the next function) starts code again.
    let mut marks: Vec<(u64, bool)> = file
        .symbols()
        .filter_map(|s| {
            let n = s.name().ok()?;
            let is_data = n == "$d" || n.starts_with("$d.");
            let is_code = n == "$t" || n.starts_with("$t.");
            (is_data || is_code).then_some((s.address() & !1, is_data))
        })
        .collect();
    let mut funcs: Vec<(u64, u64, String)> = file
        .symbols()
        .filter(|s| s.kind() == SymbolKind::Text && s.size() > 0)
        .filter_map(|s| Some((s.address() & !1, s.size(), s.name().ok()?.to_string())))
        .filter(|(a, _, _)| (text_start..text_end).contains(a))
        .collect();
    funcs.sort();
    funcs.dedup_by_key(|f| f.0);
    for (a, _, _) in &funcs {
        marks.push((*a, false));
    }
    marks.sort();
    let mut data = Vec::new();
    for (k, &(addr, is_data)) in marks.iter().enumerate() {
        if is_data {
            let to = marks[k + 1..]
                .iter()
                .find(|(_, d)| !d)
                .map_or(text_end, |(a, _)| *a);
            data.push((addr, to));
        }
    }

    let mut graph = Graph {
        functions: BTreeMap::new(),
        ranges: Vec::new(),
    };
    for (addr, size, name) in &funcs {
        let from = (addr - text_start) as usize;
        let to = (from + *size as usize).min(text_data.len());
        graph
            .functions
            .insert(*addr, scan(name, *addr, &text_data[from..to], &data));
        graph.ranges.push((*addr, addr + size));
    }

    let reset = funcs
        .iter()
        .find(|(_, _, n)| n == "Reset")
        .map(|(a, _, _)| *a)
        .ok_or("no Reset symbol (not a cortex-m-rt program?)")?;
    let mut memo = HashMap::new();
    let main = graph.deepest(reset, &mut memo, &mut Vec::new())?;

    // Exception handlers from the vector table (entry 0 is the initial SP, 1 is Reset).
    let vectors = file
        .section_by_name(".vector_table")
        .ok_or("no .vector_table")?;
    let words: Vec<u64> = vectors
        .data()
        .map_err(|e| e.to_string())?
        .chunks_exact(4)
        .skip(2)
        .map(|w| u64::from(u32::from_le_bytes([w[0], w[1], w[2], w[3]])) & !1)
        .filter(|&a| a != 0)
        .collect();
    let mut exception = (0u64, Vec::new());
    for h in words {
        let Some(start) = graph.owner(h) else {
            continue;
        };
        let r = graph.deepest(start, &mut memo, &mut Vec::new())?;
        if r.0 + EXCEPTION_FRAME > exception.0 {
            exception = (r.0 + EXCEPTION_FRAME, r.1);
        }
    }
    Ok(StackBound { main, exception })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prologue_instructions() {
        assert_eq!(decode16(0, 0xB580), Effect::Grow(8)); // push {r7, lr}
        assert_eq!(decode16(0, 0xB5F0), Effect::Grow(20)); // push {r4-r7, lr}
        assert_eq!(decode16(0, 0xB0D2), Effect::Grow(328)); // sub sp, #328
        assert_eq!(decode32(0, 0xE92D, 0x4FF0), Effect::Grow(36)); // push.w {r4-r11, lr}
        assert_eq!(decode32(0, 0xF84D, 0xBD04), Effect::Grow(4)); // str r11, [sp, #-4]!
        assert_eq!(decode32(0, 0xED2D, 0x8B04), Effect::Grow(16)); // vpush {d8, d9}
        assert_eq!(decode32(0, 0xF5AD, 0x7D00), Effect::Grow(512)); // sub.w sp, sp, #512
        assert_eq!(decode32(0, 0xF2AD, 0x4D04), Effect::Grow(1028)); // subw sp, sp, #1028
        assert_eq!(decode32(0, 0xEBAD, 0x0D00), Effect::Dynamic); // sub.w sp, sp, r0
    }

    #[test]
    fn calls_and_branches() {
        // bl +0x100 at 0x1000: S=0, imm10=0, J1=J2=1, imm11=0x80.
        assert_eq!(decode32(0x1000, 0xF000, 0xF880), Effect::Branch(0x1104));
        // bl -4 at 0x1000: S=1, imm10=0x3FF, J1=J2=1, imm11=0x7FE.
        assert_eq!(decode32(0x1000, 0xF7FF, 0xFFFE), Effect::Branch(0x1000));
        // b.w +8 (T4).
        assert_eq!(decode32(0x1000, 0xF000, 0xB804), Effect::Branch(0x100C));
        // beq.w +8 (T3, cond 0).
        assert_eq!(decode32(0x1000, 0xF000, 0x8004), Effect::Branch(0x100C));
        // b -4 (T2) and bne +2 (T1).
        assert_eq!(decode16(0x1000, 0xE7FE), Effect::Branch(0x1000));
        assert_eq!(decode16(0x1000, 0xD101), Effect::Branch(0x1006));
        assert_eq!(decode16(0, 0x4798), Effect::Indirect); // blx r3
        assert_eq!(decode16(0, 0x4770), Effect::None); // bx lr
        assert_eq!(decode16(0, 0x4718), Effect::Indirect); // bx r3
        assert_eq!(decode16(0, 0xBD80), Effect::None); // pop {r7, pc}
    }

    #[test]
    fn rotated_immediates() {
        assert_eq!(thumb_expand_imm(0x0FF), 0xFF);
        assert_eq!(thumb_expand_imm(0x100 | 0x12), 0x0012_0012);
        assert_eq!(thumb_expand_imm(0x700), 0x0200_0000); // 0x80 ror 14
        assert_eq!(thumb_expand_imm(0xF00), 0x200); // 0x80 ror 30
    }

    #[test]
    fn a_call_graph_with_recursion_has_no_bound() {
        let mut g = Graph {
            functions: BTreeMap::new(),
            ranges: vec![(0x100, 0x110), (0x200, 0x210)],
        };
        g.functions.insert(
            0x100,
            Function {
                name: "a".into(),
                frame: 8,
                calls: vec![0x200],
                ..Function::default()
            },
        );
        g.functions.insert(
            0x200,
            Function {
                name: "b".into(),
                frame: 16,
                calls: vec![0x100],
                ..Function::default()
            },
        );
        let e = g
            .deepest(0x100, &mut HashMap::new(), &mut Vec::new())
            .unwrap_err();
        assert!(e.contains("recursion"), "{e}");
        g.functions.get_mut(&0x200).unwrap().calls.clear();
        let (bytes, names) = g
            .deepest(0x100, &mut HashMap::new(), &mut Vec::new())
            .unwrap();
        assert_eq!((bytes, names), (24, vec!["a".to_string(), "b".to_string()]));
    }
}
