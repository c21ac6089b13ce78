//! Issue 15's structural faults on version 3 files: damage behind forged
//! checksums (every CRC recomputed, so only the structural checks can find it),
//! streaming that must end, and flags that must not be silently ignored. Each
//! load path (`info`, `render`, `render --stream`) must judge a file the same
//! way, with a clear error naming it and never a panic.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use svocast::octree::NODE_BYTES;
// Recomputes every checksum, as an attacker would: whatever was changed then
// passes every CRC.
use svocast::store::file::{reseal, HEADER_BYTES, SECTION_BYTES, SECTION_LINKS, SECTION_NODES};
use svocast::store::SubspaceLink;

fn svocast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_svocast")).args(args).output().expect("runs")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) -> String {
    let err = stderr(o);
    assert!(o.status.success() && !err.contains("panicked"), "{err}");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}

fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}

/// The next state of a xorshift64 generator: seeded flips, the same every run.
fn xorshift(seed: &mut u64) -> u64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    *seed
}

/// The bunny voxelized at `levels` into `dir/name`, uncompressed.
fn bunny_svo(dir: &Path, name: &str, levels: u32, page_size: u32) -> PathBuf {
    let p = dir.join(name);
    let (l, ps) = (levels.to_string(), page_size.to_string());
    ok(&svocast(&[
        "voxelize",
        &common::arg(&common::bunny()),
        "-o",
        s(&p),
        "--levels",
        &l,
        "--page-size",
        &ps,
    ]));
    p
}

/// A section table entry: (index, offset, length).
fn section(b: &[u8], kind: u32) -> (usize, usize, usize) {
    let count = u32_at(b, 64) as usize;
    (0..count)
        .map(|i| (i, HEADER_BYTES + i * SECTION_BYTES))
        .find(|&(_, o)| u32_at(b, o) == kind)
        .map(|(i, o)| (i, u64_at(b, o + 8) as usize, u64_at(b, o + 16) as usize))
        .expect("section present")
}

/// The file's SubspaceLinks, and where the link table starts.
fn links(b: &[u8]) -> (Vec<SubspaceLink>, usize) {
    let (_, o, len) = section(b, SECTION_LINKS);
    (bytemuck::pod_collect_to_vec(&b[o..o + len]), o)
}

fn put_links(b: &mut [u8], links: &[SubspaceLink]) {
    let (_, o, len) = section(b, SECTION_LINKS);
    b[o..o + len].copy_from_slice(bytemuck::cast_slice(links));
}

/// What each load path makes of `p`: `info`, a whole render, a streamed render
/// to the end of its load. None may panic or die of a signal.
fn every_load_path(p: &Path, out: &Path) -> [Output; 3] {
    let png = out.join("x.png");
    let (png, file) = (s(&png), s(p));
    let size = ["--width", "64", "--height", "48"];
    let whole = [&["render", file, "-o", png][..], &size].concat();
    let streamed = [&["render", file, "-o", png, "--stream", "--until-loaded"][..], &size].concat();
    let runs = [svocast(&["info", file]), svocast(&whole), svocast(&streamed)];
    for (o, what) in runs.iter().zip(["info", "render", "render --stream"]) {
        let err = stderr(o);
        assert!(
            o.status.code().is_some() && !err.contains("panicked"),
            "{what} {file}: {:?} {err}",
            o.status
        );
    }
    runs
}

/// Every load path refuses `p` with an error naming the file and saying it is
/// damaged, and `needle`.
fn refused_everywhere(p: &Path, out: &Path, needle: &str) {
    for (o, what) in every_load_path(p, out).iter().zip(["info", "render", "render --stream"]) {
        let err = stderr(o);
        assert_eq!(o.status.code(), Some(1), "{what}: {err}");
        let name = p.file_name().unwrap().to_str().unwrap();
        assert!(err.contains(name) && err.contains("damaged") && err.contains(needle), "{what}: {err}");
    }
}

/// Row 3: a SubspaceLink listing itself, or an ancestor, as its child would
/// make the links a cycle; the link check requires a tree.
#[test]
fn a_link_naming_itself_or_an_ancestor_as_its_child_is_damage_on_every_path() {
    let d = tempfile::tempdir().unwrap();
    let p = bunny_svo(d.path(), "b.svo", 8, 64);
    let good = std::fs::read(&p).unwrap();
    let (ls, _) = links(&good);
    // A link with a parent and children of its own.
    let k = (1..ls.len()).find(|&i| ls[i].children.iter().any(|&c| c != u32::MAX)).expect("a middle link");
    for child in [k as u32, 0, ls[k].parent] {
        let mut b = good.clone();
        let mut l = ls.clone();
        let slot = l[k].children.iter().position(|&c| c != u32::MAX).unwrap();
        l[k].children[slot] = child;
        put_links(&mut b, &l);
        reseal(&mut b);
        std::fs::write(&p, &b).unwrap();
        refused_everywhere(&p, d.path(), &format!("link {k} names a child link {child}"));
    }
}

/// Row 4: child link indices past the table, and random flips anywhere in the
/// link table: an error naming the file or a file every path accepts alike,
/// never a panic, and a streamed render of a refused file never exits 0.
#[test]
fn link_children_past_the_table_and_random_link_flips_are_judged_alike_on_every_path() {
    let d = tempfile::tempdir().unwrap();
    let p = bunny_svo(d.path(), "b.svo", 7, 64);
    let good = std::fs::read(&p).unwrap();
    let (ls, at) = links(&good);
    for past in [ls.len() as u32, ls.len() as u32 + 31, u32::MAX - 1] {
        let mut b = good.clone();
        let mut l = ls.clone();
        l[0].children[7] = past;
        put_links(&mut b, &l);
        reseal(&mut b);
        std::fs::write(&p, &b).unwrap();
        refused_everywhere(&p, d.path(), &format!("link 0 names a child link {past}"));
    }
    let link_bytes = ls.len() * std::mem::size_of::<SubspaceLink>();
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut refused = 0;
    for _ in 0..120 {
        xorshift(&mut seed);
        let mut b = good.clone();
        let off = (seed as usize >> 8) % link_bytes;
        b[at + off] ^= 1 << (seed % 8);
        reseal(&mut b);
        std::fs::write(&p, &b).unwrap();
        let [info, whole, streamed] = every_load_path(&p, d.path());
        let codes = [info.status.code(), whole.status.code(), streamed.status.code()];
        let all = [&info, &whole, &streamed].map(stderr).join(" | ");
        let (link, field) =
            (off / std::mem::size_of::<SubspaceLink>(), off % std::mem::size_of::<SubspaceLink>());
        let what = format!("link {link}, byte {field}, bit {}", seed % 8);
        assert!(codes == [Some(0); 3] || codes == [Some(1); 3], "{what}: {codes:?}: {all}");
        if codes[0] == Some(1) {
            refused += 1;
            assert!(stderr(&streamed).contains("b.svo") && stderr(&streamed).contains("damaged"));
        }
    }
    assert!(refused > 0, "some flips are damage the checks find");
}

/// Row 5: a file re-paged at 1024 nodes per page whose first link claims every
/// node (so its range spans every page): damage, found before any page is used.
#[test]
fn a_link_spanning_every_page_is_damage_on_every_path() {
    let d = tempfile::tempdir().unwrap();
    let p = bunny_svo(d.path(), "b.svo", 8, 1024);
    let mut b = std::fs::read(&p).unwrap();
    let (mut l, _) = links(&b);
    let slots = u64_at(&b, 48);
    assert!(slots > 4 * 1024, "several pages");
    l[0].node_count = slots as u32;
    put_links(&mut b, &l);
    reseal(&mut b);
    std::fs::write(&p, &b).unwrap();
    refused_everywhere(&p, d.path(), "link 0's nodes straddle a page");
}

/// The summary line of `render --stream ... --json`.
fn summary(o: &Output) -> serde_json::Value {
    serde_json::from_str(ok(o).lines().last().unwrap()).unwrap()
}

/// Row 6: a header claiming pages of 2^31 nodes (consistent otherwise: one
/// page holds the whole file) is damage, not a 26 GB allocation; a budget past
/// the file's size is capped at the file; an infinite one is a usage error.
#[test]
fn a_huge_page_size_is_damage_and_a_huge_budget_is_capped_at_the_file() {
    let d = tempfile::tempdir().unwrap();
    let p = bunny_svo(d.path(), "b.svo", 6, 1 << 20);
    let good = std::fs::read(&p).unwrap();
    assert_eq!(u64_at(&good, 56), 1, "one page");
    let png = d.path().join("x.png");
    let stream = |extra: &[&str]| {
        let args = [
            &["render", s(&p), "-o", s(&png), "--stream", "--json", "--width", "32", "--height", "24"],
            extra,
        ];
        svocast(&args.concat())
    };
    let whole = summary(&stream(&[]));
    for budget in ["100000000", "1e30"] {
        let capped = summary(&stream(&["--memory-budget", budget]));
        assert_eq!(capped["budget_bytes"], whole["budget_bytes"], "--memory-budget {budget}");
        assert_eq!(capped["pending_loads"], 0);
    }
    for budget in ["inf", "nan", "-1", "0"] {
        let o = stream(&["--memory-budget", budget]);
        assert_eq!(o.status.code(), Some(2), "--memory-budget {budget}: {}", stderr(&o));
    }
    for page_size in [1u32 << 31, 1 << 21] {
        let mut b = good.clone();
        b[20..24].copy_from_slice(&page_size.to_le_bytes());
        reseal(&mut b);
        std::fs::write(&p, &b).unwrap();
        refused_everywhere(&p, d.path(), &format!("page size {page_size} is past the largest"));
    }
}

/// Row 18: `--memory-budget` (and `--until-loaded`) mean nothing to a whole
/// load, so without `--stream` they are usage errors, not silently ignored.
#[test]
fn streaming_flags_without_stream_are_usage_errors() {
    let d = tempfile::tempdir().unwrap();
    let p = bunny_svo(d.path(), "b.svo", 5, 64);
    let png = d.path().join("x.png");
    for flags in [&["--memory-budget", "1"][..], &["--until-loaded"], &["--until-loaded-timeout", "5"]] {
        let o = svocast(&[&["render", s(&p), "-o", s(&png)][..], flags].concat());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        assert!(err.contains(flags[0]) && err.contains("--stream"), "{flags:?}: {err}");
        assert!(!png.exists());
    }
}

/// Row 17: no stored normal can be NaN any more (every 16-bit octahedral code
/// decodes to a finite unit vector), and child-mask flips behind forged page
/// checksums meet the same descriptor check on every load path: `info` and a
/// whole render agree, a streamed render that loads the page reports it, and
/// no traversal panics on what passes.
#[test]
fn every_normal_code_is_finite_and_child_mask_flips_are_judged_alike_on_every_path() {
    for code in 0..=u16::MAX {
        let n = svocast::geom::oct_decode(code);
        assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-3, "code {code:#x}: {n}");
    }
    let d = tempfile::tempdir().unwrap();
    let p = bunny_svo(d.path(), "b.svo", 7, 64);
    let good = std::fs::read(&p).unwrap();
    let (_, nodes, _) = section(&good, SECTION_NODES);
    let (page_size, slots) = (u32_at(&good, 20) as usize, u64_at(&good, 48) as usize);
    let nb = NODE_BYTES as usize;
    let png = d.path().join("x.png");
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut refused = 0;
    for _ in 0..40 {
        xorshift(&mut seed);
        // A descriptor's child mask: byte 4 of its 8 bytes, in its page's
        // descriptor half.
        let node = (seed >> 8) as usize % slots;
        let (page, k) = (node / page_size, node % page_size);
        let at = nodes + page * page_size * nb + k * 8 + 4;
        let mut b = good.clone();
        b[at] ^= 1 << (seed % 8);
        reseal(&mut b);
        std::fs::write(&p, &b).unwrap();
        let what = format!("node {node}, mask bit {}", seed % 8);
        let [info, whole, _] = every_load_path(&p, d.path());
        assert_eq!(info.status.code(), whole.status.code(), "{what}: {} | {}", stderr(&info), stderr(&whole));
        let streamed = svocast(&[
            "render",
            s(&p),
            "-o",
            s(&png),
            "--stream",
            "--until-loaded",
            "--width",
            "640",
            "--height",
            "480",
        ]);
        let err = stderr(&streamed);
        assert!(streamed.status.code().is_some() && !err.contains("panicked"), "{what}: {err}");
        if info.status.code() == Some(1) {
            refused += 1;
            assert!(stderr(&info).contains("names children outside one page"), "{what}: {}", stderr(&info));
            assert!(err.contains("b.svo") && err.contains("damaged"), "{what}: streamed: {err}");
        } else {
            assert!(!err.contains("damaged") && streamed.status.success(), "{what}: {err}");
            for algo in ["scalar", "packet", "esvo"] {
                let o = svocast(&[
                    "render",
                    s(&p),
                    "-o",
                    s(&png),
                    "--algo",
                    algo,
                    "--width",
                    "64",
                    "--height",
                    "48",
                ]);
                assert!(
                    o.status.success() && !stderr(&o).contains("panicked"),
                    "{what}, {algo}: {}",
                    stderr(&o)
                );
            }
        }
    }
    assert!(refused > 0, "some flips name children outside one page");
}
