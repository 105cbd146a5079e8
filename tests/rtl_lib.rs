//! The RTL's combinational building blocks against `Fx`: `lib/fx_add.v`, `lib/fx_mul.v`,
//! `lib/fx_cast.v` and `units/depth_step.v` (the binary-depth step) pass every vector of
//! edge-case and random operands in formats of every kind (each rounding and overflow
//! mode, unsigned, more fraction bits than bits, a negative fraction, 64-bit words), and a
//! flipped result bit fails. The units' benches cover the rest of `lib/` and `units/`.
//!
//! Needs cocotb 2.x and a simulator (skipped with a message without them, and on purpose
//! with `CONVPIPE_SKIP_RTL=1`); every format is a build, so with Verilator alone only the
//! first two formats of each block run.

use convpipe::arith::fixed::{Datapath, Format, Fx, Overflow, Round};
use convpipe::units::Coefs;
use convpipe::units::coefficient_transformer::depth_child;
use convpipe::vectors::funits::edge_operands;
use convpipe::vectors::layout::Layout;
use serde_json::{Value, json};
use std::path::Path;
use std::process::Command;

#[path = "common/bench.rs"]
mod bench;
use bench::{run_bench, simulator, stream, temp_dir};

/// Words of `f`: its edge cases, then random words of every magnitude.
fn words(f: Format, random: usize, r: &mut impl FnMut() -> u64) -> Vec<u64> {
    let bits = u32::from(f.bits);
    let mask = if bits == 64 {
        u64::MAX
    } else {
        (1u64 << bits) - 1
    };
    let mut out = edge_operands(f);
    for _ in 0..random {
        let v = r() >> (r() % u64::from(bits));
        out.push((if r() & 1 == 1 { v.wrapping_neg() } else { v }) & mask);
    }
    out
}

/// One block's vectors: the manifest entry and the two files.
struct Block {
    name: String,
    function: &'static str,
    stim: Layout,
    resp: Layout,
    stim_hex: String,
    resp_hex: String,
    count: usize,
}

impl Block {
    fn new(name: String, function: &'static str, stim: Layout, resp: Layout) -> Self {
        Self {
            name,
            function,
            stim,
            resp,
            stim_hex: String::new(),
            resp_hex: String::new(),
            count: 0,
        }
    }

    fn push(&mut self, s: &[u64], r: &[u64]) {
        self.stim.hex(s, &mut self.stim_hex);
        self.stim_hex.push('\n');
        self.resp.hex(r, &mut self.resp_hex);
        self.resp_hex.push('\n');
        self.count += 1;
    }

    fn entry(&self) -> Value {
        let info = |l: &Layout, ext: &str| {
            json!({
                "file": format!("{}.{ext}.hex", self.name),
                "word_bits": l.word_bits(),
                "hex_digits": l.hex_digits(),
                "fields": l.fields(),
            })
        };
        json!({
            "function": self.function,
            "stimulus": info(&self.stim, "stim"),
            "response": info(&self.resp, "resp"),
            "count": self.count,
            "limited": false,
        })
    }
}

fn write(dir: &Path, blocks: &[Block]) {
    let mut units = serde_json::Map::new();
    for b in blocks {
        std::fs::write(dir.join(format!("{}.stim.hex", b.name)), &b.stim_hex).unwrap();
        std::fs::write(dir.join(format!("{}.resp.hex", b.name)), &b.resp_hex).unwrap();
        units.insert(b.name.clone(), b.entry());
    }
    let m = json!({ "generator": "convpipe vectors", "units": units });
    std::fs::write(
        dir.join("manifest.json"),
        serde_json::to_string_pretty(&m).unwrap(),
    )
    .unwrap();
}

const COEFS: [&str; 10] = [
    "a11", "a22", "a33", "a12", "a13", "a23", "a14", "a24", "a34", "a44",
];

#[test]
fn building_blocks_match_fx() {
    let Some(sim) = simulator() else { return };
    // (CONVPIPE_RTL_SIM, when set, decides instead.)
    let icarus = Command::new("iverilog").arg("-V").output().is_ok()
        && std::env::var_os("CONVPIPE_RTL_SIM").is_none();
    let env: &[(&str, &str)] = if icarus && sim != "icarus" {
        &[("CONVPIPE_RTL_SIM", "icarus")]
    } else {
        &[]
    };
    let few = !icarus && sim == "verilator";
    let f = |signed: bool, bits: u8, frac: i8, round, overflow| {
        let f = if signed {
            Format::signed(bits, frac)
        } else {
            Format::unsigned(bits, frac)
        };
        f.with_round(round).with_overflow(overflow)
    };
    use Overflow::{Sat, Wrap};
    use Round::{Rnd, RndConv, Trn};
    // (operand format, a cast target)
    let formats = [
        (f(true, 48, 40, Trn, Sat), f(true, 48, 24, Trn, Sat)),
        (f(true, 18, 15, Rnd, Wrap), f(true, 24, 10, Rnd, Sat)),
        (
            f(true, 26, 22, RndConv, Sat),
            f(true, 40, 30, RndConv, Wrap),
        ),
        (f(false, 32, 28, Trn, Wrap), f(false, 24, 30, Rnd, Sat)),
        (f(true, 12, 14, Rnd, Sat), f(true, 16, -3, RndConv, Sat)),
        (f(true, 16, -3, Trn, Sat), f(true, 64, 60, Trn, Wrap)),
        (f(true, 64, 60, RndConv, Wrap), f(true, 64, 8, Rnd, Sat)),
    ];
    let formats = if few { &formats[..2] } else { &formats[..] };
    let mut r = stream(7);
    let mut blocks = Vec::new();
    for (k, &(fa, fb)) in formats.iter().enumerate() {
        let a = Datapath::with_format(&format!("rtl_lib_a{k}"), fa).unwrap();
        let b = Datapath::with_format(&format!("rtl_lib_b{k}"), fb).unwrap();
        let ws = words(fa, 400, &mut r);
        let pair = |r: &mut dyn FnMut() -> u64| {
            (
                ws[(r() % ws.len() as u64) as usize],
                ws[(r() % ws.len() as u64) as usize],
            )
        };
        let two = |name: &str| {
            let mut s = Layout::new();
            s.fixed("x", fa).fixed("y", fa);
            let mut o = Layout::new();
            o.fixed("q", fa);
            Block::new(format!("{name}{k}"), "", s, o)
        };
        let mut add = two("add");
        add.function = "fx_add";
        let mut mul = two("mul");
        mul.function = "fx_mul";
        for _ in 0..600 {
            let (x, y) = pair(&mut r);
            let (fx, fy) = (Fx::from_bits(x, a), Fx::from_bits(y, a));
            add.push(&[x, y], &[(fx + fy).to_bits()]);
            mul.push(&[x, y], &[(fx * fy).to_bits()]);
        }
        let mut s = Layout::new();
        s.fixed("x", fa);
        let mut o = Layout::new();
        o.fixed("q", fb);
        let mut cast = Block::new(format!("cast{k}"), "fx_cast", s, o);
        for &x in &ws {
            cast.push(&[x], &[Fx::from_bits(x, a).to(b).to_bits()]);
        }
        let mut s = Layout::new();
        for n in COEFS {
            s.fixed(n, fa);
        }
        s.flag("k");
        let mut o = Layout::new();
        for n in COEFS {
            o.fixed(n, fa);
        }
        let mut step = Block::new(format!("step{k}"), "depth_step", s, o);
        for _ in 0..300 {
            let c: Coefs<Fx> =
                std::array::from_fn(|_| Fx::from_bits(ws[(r() % ws.len() as u64) as usize], a));
            let kpos = r() & 1;
            let out = depth_child(&c, if kpos == 1 { 1 } else { -1 });
            let mut sv: Vec<u64> = c.iter().map(|x| x.to_bits()).collect();
            sv.push(kpos);
            let rv: Vec<u64> = out.iter().map(|x| x.to_bits()).collect();
            step.push(&sv, &rv);
        }
        blocks.extend([add, mul, cast, step]);
    }
    let dir = temp_dir("blocks");
    write(&dir, &blocks);
    let (code, out) = run_bench(&dir, &[], env);
    assert_eq!(code, Some(0), "{out}");
    for b in &blocks {
        let want = format!("{}: {} passed, 0 failed", b.name, b.count);
        assert!(out.lines().any(|l| l == want), "{want}:\n{out}");
    }
    // A flipped result bit fails the block's bench at that transaction.
    for b in &blocks[..4] {
        let file = dir.join(format!("{}.resp.hex", b.name));
        let mut ls: Vec<String> = b.resp_hex.lines().map(String::from).collect();
        let k = ls.len() / 3;
        let last = ls[k].pop().unwrap();
        ls[k].push(char::from_digit(last.to_digit(16).unwrap() ^ 1, 16).unwrap());
        std::fs::write(&file, ls.join("\n") + "\n").unwrap();
        let (code, out) = run_bench(&dir, &[&b.name], env);
        assert_eq!(code, Some(1), "{}:\n{out}", b.name);
        assert!(
            out.contains(&format!("{}: {} passed, 1 failed", b.name, b.count - 1))
                && out.contains(&format!("transaction {k}")),
            "{}:\n{out}",
            b.name
        );
        std::fs::write(&file, &b.resp_hex).unwrap();
    }
    let _ = std::fs::remove_dir_all(&dir);
}
