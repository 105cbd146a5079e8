//! The per-item event logs of the two simulators read as one kind of record, and compared
//! item for item (docs/correlate.md §What is compared).

use crate::Error;
use crate::pipeline::{LinkId, UnitId};
use crate::timing::sim::{EventKind, TraceEvent};
use std::collections::BTreeMap;
use std::path::Path;

/// Hex digits of one event word (`cycle`, `kind`, `part`, `item`, `arg`:
/// docs/simulate.md §Trace).
const DIGITS: [usize; 5] = [16, 2, 4, 12, 8];

/// One event of either log.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Event {
    /// The cycle it happened in.
    pub cycle: u64,
    /// [`EventKind`] as its number.
    pub kind: u8,
    /// The unit, link or context, by `kind`.
    pub part: u16,
    /// The tile or pixel.
    pub item: u64,
    /// Operations, beats, bytes, pixels or a context, by `kind`.
    pub arg: u32,
}

impl From<&TraceEvent> for Event {
    fn from(e: &TraceEvent) -> Self {
        Event {
            cycle: e.cycle,
            kind: e.kind as u8,
            part: e.part,
            item: e.item,
            arg: e.arg,
        }
    }
}

/// Reads an `events.hex` file: one 168-bit word of hex digits per line.
pub fn parse(text: &str, file: &Path) -> Result<Vec<Event>, Error> {
    let width: usize = DIGITS.iter().sum();
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with("//") {
            continue;
        }
        let bad = |m: &str| Error::input(file, format!("line {}", n + 1), m.to_string());
        if line.len() != width {
            return Err(bad(&format!(
                "expected {width} hex digits, got {}",
                line.len()
            )));
        }
        let mut v = [0u64; 5];
        let mut at = 0;
        for (slot, &w) in v.iter_mut().zip(&DIGITS) {
            *slot = u64::from_str_radix(&line[at..at + w], 16)
                .map_err(|_| bad("not a hex word (x or z bits?)"))?;
            at += w;
        }
        out.push(Event {
            cycle: v[0],
            kind: v[1] as u8,
            part: v[2] as u16,
            item: v[3],
            arg: v[4] as u32,
        });
    }
    Ok(out)
}

/// The event kinds by number, with the names `manifest.json` gives them.
pub const KINDS: [(EventKind, &str); 12] = [
    (EventKind::Issue, "issue"),
    (EventKind::Retire, "retire"),
    (EventKind::Push, "push"),
    (EventKind::Pop, "pop"),
    (EventKind::StackPush, "stack_push"),
    (EventKind::StackPop, "stack_pop"),
    (EventKind::Steal, "steal"),
    (EventKind::Spill, "spill"),
    (EventKind::Refill, "refill"),
    (EventKind::Write, "write"),
    (EventKind::Fill, "fill"),
    (EventKind::Cull, "cull"),
];

/// The name of kind number `k`.
pub fn kind_name(k: u8) -> &'static str {
    KINDS
        .iter()
        .find(|(e, _)| *e as u8 == k)
        .map_or("unknown", |(_, n)| n)
}

/// An item id as the paper's terms: `tile (level L, x X, y Y)` or `pixel (X, Y)` when
/// `level` is the quadtree's `levels`.
pub fn item_name(id: u64, levels: u32) -> String {
    let (level, y, x) = (id >> 40, (id >> 20) & 0xF_FFFF, id & 0xF_FFFF);
    if level == u64::from(levels) {
        format!("pixel ({x}, {y})")
    } else {
        format!("tile (level {level}, x {x}, y {y})")
    }
}

/// What `part` names for an event of kind `k`.
fn part_name(k: u8, part: u16, has_pmu: bool) -> String {
    let unit = |p: u16| match UnitId::ALL.get(p as usize) {
        Some(u) => u.name().to_string(),
        None if p == 5 => "framebuffer".to_string(),
        None => format!("part {p}"),
    };
    match k {
        3 | 4 => LinkId::ALL
            .get(part as usize)
            .map_or(format!("link {part}"), |l| l.name_in(has_pmu).to_string()),
        5..=9 => format!("context {part}"),
        _ => unit(part),
    }
}

/// Item for item: for each (kind, part, item) the cycles it happened at.
type Keyed = BTreeMap<(u8, u16, u64), Vec<u64>>;

fn keyed<'a>(events: impl Iterator<Item = &'a Event>, kinds: &[u8]) -> Keyed {
    let mut m = Keyed::new();
    for e in events.filter(|e| kinds.contains(&e.kind)) {
        m.entry((e.kind, e.part, e.item)).or_default().push(e.cycle);
    }
    for v in m.values_mut() {
        v.sort_unstable();
    }
    m
}

/// How two logs compare over some event kinds.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Agreement {
    /// Events of those kinds in the timing model's log.
    pub model_events: u64,
    /// Events of those kinds in the RTL's log.
    pub rtl_events: u64,
    /// (kind, part, item) keys whose cycles differ or that one side lacks.
    pub mismatches: u64,
    /// Every key in both logs at the same cycles.
    pub equal: bool,
    /// The earliest disagreement, in words.
    pub first: Option<String>,
}

/// Compares the logs over `kinds` item for item: the same events of every unit, link or
/// context for every item, at the same cycles. `levels` and `has_pmu` name items and
/// links in the message.
pub fn agree(
    model: &[Event],
    rtl: &[Event],
    kinds: &[u8],
    levels: u32,
    has_pmu: bool,
) -> Agreement {
    let (a, b) = (keyed(model.iter(), kinds), keyed(rtl.iter(), kinds));
    let count = |m: &Keyed| m.values().map(|v| v.len() as u64).sum();
    let mut mismatches = 0;
    // The disagreement at the earliest cycle either side saw it.
    let mut first: Option<(u64, String)> = None;
    let mut note = |cycle: u64, text: String| {
        if first.as_ref().is_none_or(|(c, _)| cycle < *c) {
            first = Some((cycle, text));
        }
    };
    let describe = |&(k, p, i): &(u8, u16, u64)| {
        format!(
            "{} {} of {}",
            part_name(k, p, has_pmu),
            kind_name(k),
            item_name(i, levels)
        )
    };
    let cycles = |v: Option<&Vec<u64>>| match v {
        None => "none".to_string(),
        Some(v) if v.len() == 1 => format!("cycle {}", v[0]),
        Some(v) => format!("cycles {v:?}"),
    };
    let keys: std::collections::BTreeSet<_> = a.keys().chain(b.keys()).collect();
    for key in keys {
        let (x, y) = (a.get(key), b.get(key));
        if x == y {
            continue;
        }
        mismatches += 1;
        let at = x
            .into_iter()
            .chain(y)
            .flat_map(|v| v.first().copied())
            .min()
            .unwrap_or(0);
        note(
            at,
            format!("{}: model {}, RTL {}", describe(key), cycles(x), cycles(y)),
        );
    }
    Agreement {
        model_events: count(&a),
        rtl_events: count(&b),
        mismatches,
        equal: mismatches == 0,
        first: first.map(|(_, t)| t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(cycle: u64, kind: u8, part: u16, item: u64) -> Event {
        Event {
            cycle,
            kind,
            part,
            item,
            arg: 0,
        }
    }

    #[test]
    fn a_word_reads_back_field_by_field() {
        let line = format!(
            "{:016x}{:02x}{:04x}{:012x}{:08x}\n",
            123456789u64,
            2,
            4,
            (3u64 << 40) | (5 << 20) | 7,
            99
        );
        let e = parse(&line, Path::new("x")).unwrap();
        assert_eq!(
            e,
            vec![Event {
                cycle: 123456789,
                kind: 2,
                part: 4,
                item: (3 << 40) | (5 << 20) | 7,
                arg: 99
            }]
        );
        assert_eq!(item_name(e[0].item, 6), "tile (level 3, x 7, y 5)");
        assert_eq!(item_name(e[0].item, 3), "pixel (7, 5)");
        let err = parse("12\n", Path::new("rtl_events.hex")).unwrap_err();
        assert!(err.to_string().contains("rtl_events.hex: line 1"), "{err}");
    }

    #[test]
    fn one_cycle_off_is_a_disagreement_named_by_item() {
        let m = [ev(10, 1, 0, 1), ev(12, 2, 0, 1), ev(13, 1, 2, 1)];
        let same = agree(&m, &m, &[1, 2], 6, true);
        assert!(same.equal && same.mismatches == 0 && same.model_events == 3);
        let mut r = m;
        r[1].cycle = 13;
        let off = agree(&m, &r, &[1, 2], 6, true);
        assert!(!off.equal);
        assert_eq!(off.mismatches, 1);
        let first = off.first.unwrap();
        assert!(
            first.contains("coefficient_transformer retire of tile (level 0, x 1, y 0)"),
            "{first}"
        );
        assert!(first.contains("model cycle 12, RTL cycle 13"), "{first}");
        // A kind outside the compared set does not count.
        let other = agree(&m, &r[..2], &[2], 6, true);
        assert!(!other.equal);
        assert!(agree(&m[..2], &m, &[2], 6, true).equal);
    }

    #[test]
    fn a_missing_item_is_a_disagreement() {
        let m = [ev(10, 1, 3, 7), ev(11, 1, 3, 8)];
        let a = agree(&m, &m[..1], &[1], 6, true);
        assert_eq!(a.mismatches, 1);
        assert!(a.first.unwrap().contains("model cycle 11, RTL none"));
    }
}
