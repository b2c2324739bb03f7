//! `tetcast report` against the JSON it renders: a real replay's report and
//! frames, and a hand-written report whose misses and stops are known.
//!
//! The page is checked by counting and decoding, not by eye: one miss mark
//! per frame with `hit: false`, one timeline cell per frame, each miss mark
//! centred on its frame's cell and above the budget line, thumbnails that
//! are whole PNG files (chunk CRCs checked here, with a base64 decoder and
//! CRC-32 of this file's own) of the size the page states, and no reference
//! to anything outside the page.
//!
//! The tests run the `tetcast` binary ([`crate::tetcast`]).

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::tetcast;

/// Run tetcast with `args` for the test whose folder is `dir`; (success,
/// stdout, stderr).
fn run(dir: &Path, args: &[&str]) -> (bool, String, String) {
    // Pyramids (replay has the levels of detail in its loop) go to a
    // cache of the test's own, not the user's nor another test's.
    let out = Command::new(tetcast())
        .env("TETCAST_CACHE", dir.join("cache"))
        .args(args)
        .output()
        .expect("running tetcast");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn tmp(name: &str) -> PathBuf {
    crate::fresh_dir(&format!("report-{name}"))
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Every element `<tag ...>` (its attribute text) whose attributes contain
/// `marker`.
fn elements<'a>(doc: &'a str, tag: &str, marker: &str) -> Vec<&'a str> {
    let open = format!("<{tag} ");
    doc.match_indices(&open)
        .filter_map(|(i, _)| {
            let rest = &doc[i + open.len()..];
            rest.find('>').map(|e| &rest[..e])
        })
        .filter(|a| a.contains(marker))
        .collect()
}

/// The value of attribute `name` in an element's attribute text.
fn attr<'a>(el: &'a str, name: &str) -> &'a str {
    let key = format!("{name}=\"");
    let start = el
        .match_indices(&key)
        .map(|(i, _)| i)
        .find(|&i| i == 0 || el.as_bytes()[i - 1] == b' ')
        .unwrap_or_else(|| panic!("no attribute {name} in <{el}>"))
        + key.len();
    let end = el[start..].find('"').expect("closing quote");
    &el[start..start + end]
}

fn num(el: &str, name: &str) -> f64 {
    attr(el, name)
        .parse()
        .unwrap_or_else(|_| panic!("{name} of <{el}> not a number"))
}

/// Standard base64 (with padding), decoded.
fn base64_decode(text: &str) -> Vec<u8> {
    let val = |c: u8| -> u32 {
        match c {
            b'A'..=b'Z' => u32::from(c - b'A'),
            b'a'..=b'z' => u32::from(c - b'a') + 26,
            b'0'..=b'9' => u32::from(c - b'0') + 52,
            b'+' => 62,
            b'/' => 63,
            _ => panic!("not base64: {c}"),
        }
    };
    let bytes = text.as_bytes();
    assert_eq!(bytes.len() % 4, 0, "base64 length");
    let mut out = Vec::with_capacity(bytes.len() / 4 * 3);
    for q in bytes.chunks(4) {
        let pad = q.iter().rev().take_while(|&&c| c == b'=').count();
        let mut n = 0u32;
        for &c in &q[..4 - pad] {
            n = n << 6 | val(c);
        }
        n <<= 6 * pad as u32;
        let three = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&three[..3 - pad]);
    }
    out
}

/// CRC-32 (IEEE, as PNG uses), bit by bit.
fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Walk a PNG's chunks, checking the signature, every CRC and that it ends
/// with IEND; return the IHDR size.
fn png_size(png: &[u8]) -> (u32, u32) {
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    let mut at = 8;
    let mut size = None;
    let mut last = [0u8; 4];
    let mut idat = 0;
    while at < png.len() {
        let len = be(&png[at..]) as usize;
        let kind = &png[at + 4..at + 8];
        let body = &png[at + 8..at + 8 + len];
        let crc = be(&png[at + 8 + len..]);
        assert_eq!(crc32(&png[at + 4..at + 8 + len]), crc, "CRC of a chunk");
        if kind == b"IHDR" {
            size = Some((be(body), be(&body[4..])));
        }
        idat += usize::from(kind == b"IDAT");
        last.copy_from_slice(kind);
        at += 12 + len;
    }
    assert_eq!(at, png.len(), "chunks fill the file");
    assert_eq!(&last, b"IEND", "ends with IEND");
    assert!(idat > 0, "has image data");
    size.expect("IHDR")
}

/// The (frame, width, height) of each thumbnail, its PNG decoded.
fn thumbnails(html: &str) -> Vec<(u64, u32, u32)> {
    elements(html, "img", "class=\"thumb\"")
        .into_iter()
        .map(|el| {
            let src = attr(el, "src");
            let b64 = src
                .strip_prefix("data:image/png;base64,")
                .expect("a PNG data URI");
            let (w, h) = png_size(&base64_decode(b64));
            assert_eq!(
                (f64::from(w), f64::from(h)),
                (num(el, "width"), num(el, "height")),
                "thumbnail's stated size"
            );
            (num(el, "data-frame") as u64, w, h)
        })
        .collect()
}

/// Nothing outside the page: no URL, no script, every image inline.
fn assert_self_contained(html: &str) {
    let lower = html.to_ascii_lowercase();
    for bad in ["http://", "https://", "<script", "<link", "@import", "url("] {
        assert!(!lower.contains(bad), "the page contains {bad}");
    }
    for el in elements(html, "img", "") {
        assert!(attr(el, "src").starts_with("data:"), "external image");
    }
}

/// Miss marks and timeline cells, checked against the frames: one mark per
/// missed frame, centred on that frame's cell and above the budget line.
fn check_charts(svg: &str, frames: &[serde_json::Value]) {
    let cells = elements(svg, "rect", "class=\"cell\"");
    assert_eq!(cells.len(), frames.len(), "one timeline cell per frame");
    let misses: Vec<usize> = frames
        .iter()
        .enumerate()
        .filter(|(_, f)| f["hit"] == false)
        .map(|(i, _)| i)
        .collect();
    let marks = elements(svg, "circle", "class=\"miss\"");
    assert_eq!(marks.len(), misses.len(), "one miss mark per missed frame");
    let budget = elements(svg, "line", "class=\"budget\"");
    assert_eq!(budget.len(), 1);
    let budget_y = num(budget[0], "y1");
    // Cells tile the strip left to right in frame order.
    for w in cells.windows(2) {
        let end = num(w[0], "x") + num(w[0], "width");
        assert!((end - num(w[1], "x")).abs() < 0.02, "cells tile");
    }
    for (&i, m) in misses.iter().zip(&marks) {
        let c = cells[i];
        let centre = num(c, "x") + num(c, "width") / 2.0;
        assert!(
            (num(m, "cx") - centre).abs() < 0.1,
            "miss of frame {i} not on its cell"
        );
        // Both are printed to 0.1 px and rounding is monotone, so a frame
        // just over the budget may print on the line, never below it.
        assert!(num(m, "cy") <= budget_y, "miss of frame {i} below budget");
    }
}

#[test]
fn replay_report_renders_what_the_json_says() {
    let dir = tmp("replay");
    let (json, frames, html) = (dir.join("r.json"), dir.join("d"), dir.join("r.html"));
    let (ok, out, err) = run(
        &dir,
        &[
            "replay",
            "demo",
            "--size",
            "160x120",
            "--hz",
            "30",
            "--path",
            "stop-and-go",
            "--seconds",
            "1.5",
            "--threads",
            "2",
            "--report",
            s(&json),
            "--frames-out",
            s(&frames),
        ],
    );
    assert!(ok, "replay failed: {out}{err}");
    let (ok, out, err) = run(
        &dir,
        &[
            "report",
            s(&json),
            "--frames",
            s(&frames),
            "--out",
            s(&html),
        ],
    );
    assert!(ok, "report failed: {out}{err}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = report["frames"].as_array().expect("frames");
    assert_eq!(rows.len(), 46, "1.5 s at 30 Hz, both ends");
    // The levels of detail were in the loop: the default pyramid's five,
    // each coarser than the one before, and every frame's level among them.
    let cells: Vec<u64> = report["cells"]
        .as_array()
        .expect("cells per level")
        .iter()
        .map(|c| c.as_u64().expect("a cell count"))
        .collect();
    assert_eq!(cells.len(), 5, "{cells:?}");
    assert!(cells.windows(2).all(|w| w[1] < w[0]), "{cells:?}");
    assert!(rows
        .iter()
        .all(|r| (r["level"].as_u64().expect("level") as usize) < cells.len()));
    let page = std::fs::read_to_string(&html).unwrap();
    let svg = std::fs::read_to_string(dir.join("r.svg")).unwrap();
    assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
    check_charts(&svg, rows);
    check_charts(&page, rows);
    assert_self_contained(&page);

    // Thumbnails: whole PNGs downscaled to 128 wide at the frame's aspect,
    // of frames that exist, including the first, the last and every miss.
    let thumbs = thumbnails(&page);
    assert!(!thumbs.is_empty());
    assert!(thumbs.iter().all(|&(_, w, h)| (w, h) == (128, 96)));
    let shown: Vec<u64> = thumbs.iter().map(|t| t.0).collect();
    assert!(shown.contains(&0) && shown.contains(&45), "{shown:?}");
    for (i, f) in rows.iter().enumerate() {
        if f["hit"] == false {
            assert!(shown.contains(&(i as u64)), "miss {i} has no thumbnail");
        }
    }
    // Each caption names its frame's configuration from the JSON, as the
    // summary's configurations do (the level past level 0).
    for &(i, _, _) in &thumbs {
        let f = &rows[i as usize];
        let config = match (f["kind"].as_str().unwrap(), f["level"].as_u64().unwrap()) {
            ("idle", _) => "idle".to_string(),
            (k, 0) => format!("{k} p={}", f["block"]),
            (k, l) => format!("{k} L{l} p={}", f["block"]),
        };
        assert!(
            page.contains(&format!("#{i} {config} ")),
            "caption of frame {i}"
        );
    }
    // The summary's numbers appear.
    let misses = report["summary"]["misses"].as_u64().unwrap();
    assert!(page.contains(&format!("<td class=\"n\">{misses} (")));
    std::fs::remove_dir_all(&dir).ok();
}

/// A report written by hand: misses at frames 2, 3 and 7, a stop at 5 with
/// the exact image at 8, predictions on some frames only.
fn synthetic() -> serde_json::Value {
    let frames: Vec<serde_json::Value> = (0..10u64)
        .map(|i| {
            let miss = [2, 3, 7].contains(&i);
            serde_json::json!({
                "frame": i,
                "t": i as f64 / 30.0,
                "moving": !(5..9).contains(&i),
                "kind": if i == 6 { "idle" } else { "render" },
                "level": 0,
                "block": 1 + i % 9,
                "predicted_ms": if i % 2 == 0 { Some(20.0) } else { None },
                "actual_ms": if miss { 45.0 + i as f64 } else { 12.0 },
                "budget_ms": 33.3,
                "hit": !miss,
                "time_to_exact_ms": if i == 8 { Some(99.0) } else { None },
                "some_future_field": "ignored",
            })
        })
        .collect();
    serde_json::json!({
        "mesh": "hand <made>",
        "path": "orbit",
        "controller": "tetcast",
        "hz": 30.0,
        "size": [64, 48],
        "summary": {"frames": 10, "misses": 3, "miss_rate": 0.3, "stops": [{"at": 0.1667, "exact_after_ms": 99.0}]},
        "frames": frames,
    })
}

#[test]
fn hand_written_report_marks_known_misses() {
    let dir = tmp("synthetic");
    let json = dir.join("r.json");
    let v = synthetic();
    std::fs::write(&json, serde_json::to_string(&v).unwrap()).unwrap();
    let html = dir.join("page.html");
    let (ok, out, err) = run(&dir, &["report", s(&json), "--out", s(&html)]);
    assert!(ok, "{out}{err}");
    let page = std::fs::read_to_string(&html).unwrap();
    let svg = std::fs::read_to_string(dir.join("page.svg")).unwrap();
    let rows = v["frames"].as_array().unwrap();
    check_charts(&svg, rows);
    assert_eq!(elements(&svg, "circle", "class=\"miss\"").len(), 3);
    assert_eq!(elements(&svg, "g", "class=\"exact\"").len(), 1);
    assert_eq!(elements(&svg, "path", "class=\"predicted\"").len(), 1);
    // Predictions on every other frame: five separate pieces.
    let d = attr(elements(&svg, "path", "class=\"predicted\"")[0], "d");
    assert_eq!(d.matches('M').count(), 5, "{d}");
    // One still-camera band, frames 5..=8.
    assert_eq!(elements(&svg, "rect", "class=\"still\"").len(), 1);
    assert!(page.contains("hand &lt;made&gt;") && !page.contains("hand <made>"));
    assert!(page.contains("99.0 ms"), "the stop's time to exact");
    assert!(
        elements(&page, "img", "").is_empty(),
        "no frames, no images"
    );
    assert_self_contained(&page);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_names_the_file() {
    let dir = tmp("bad");
    let out = dir.join("o.html");
    let cases = [
        ("broken.json", "{ not json", "not valid JSON"),
        ("shape.json", "[1, 2, 3]", "not a tetcast replay report"),
        ("empty.json", "{}", "no frames"),
    ];
    for (name, text, why) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let (ok, _, err) = run(&dir, &["report", s(&p), "--out", s(&out)]);
        assert!(!ok, "{name} accepted");
        assert!(err.contains(s(&p)), "{name}: {err}");
        assert!(err.contains(why), "{name}: {err}");
    }
    let missing = dir.join("missing.json");
    let (ok, _, err) = run(&dir, &["report", s(&missing), "--out", s(&out)]);
    assert!(!ok && err.contains(s(&missing)), "{err}");
    // A frames folder without the frames the report names.
    let good = dir.join("good.json");
    std::fs::write(&good, serde_json::to_string(&synthetic()).unwrap()).unwrap();
    let (ok, _, err) = run(
        &dir,
        &["report", s(&good), "--frames", s(&dir), "--out", s(&out)],
    );
    assert!(!ok && err.contains("frame_00000.png"), "{err}");
    assert!(!out.exists(), "no page written on failure");
    std::fs::remove_dir_all(&dir).ok();
}

/// The page that loads the report in a frame and, once it has loaded,
/// writes what a reader sees into its own `#result`: the images and how
/// many decoded, and the charts drawn at a non-zero size.
const PROBE: &str = r#"<!doctype html><html><body><pre id="result">not loaded</pre>
<iframe id="page" src="r.html" width="1000" height="800"></iframe>
<script>
document.getElementById('page').addEventListener('load', function () {
  var d = this.contentDocument;
  var images = Array.from(d.images);
  var decoded = images.filter(function (i) { return i.complete && i.naturalWidth > 0; });
  var charts = Array.from(d.querySelectorAll('svg')).filter(function (c) {
    var r = c.getBoundingClientRect(); return r.width > 0 && r.height > 0;
  });
  document.getElementById('result').textContent =
    'images ' + images.length + ' decoded ' + decoded.length + ' charts ' + charts.length;
});
</script></body></html>"#;

/// Chromium, if one runs here: Debian's `chromium` or `chromium-browser`.
fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser"].into_iter().find(|b| {
        Command::new(b)
            .arg("--version")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|st| st.success())
    })
}

/// The page of `replay --html` in headless Chromium: it loads without a
/// console message or an uncaught exception, every thumbnail decodes, and
/// both charts are drawn. Chromium is a test-only tool: where CI runs
/// (`CI` or `TETCAST_DATA` set, as `.ci/run` does) a missing one fails,
/// elsewhere the test says it skipped.
#[test]
fn the_page_renders_in_a_browser() {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("CI").is_none() && std::env::var_os("TETCAST_DATA").is_none(),
            "browser check: no chromium on PATH (.ci/run installs it)"
        );
        println!("browser check: skipped (no chromium on PATH)");
        return;
    };
    let dir = tmp("browser");
    let (frames, html) = (dir.join("d"), dir.join("r.html"));
    let (ok, out, err) = run(
        &dir,
        &[
            "replay",
            "demo",
            "--size",
            "64x48",
            "--seconds",
            "1",
            "--no-levels",
            "--frames-out",
            s(&frames),
            "--html",
            s(&html),
        ],
    );
    assert!(ok, "replay failed: {out}{err}");
    let page = std::fs::read_to_string(&html).unwrap();
    let thumbs = elements(&page, "img", "").len();
    let charts = page.matches("<svg").count();
    assert!(
        thumbs > 0 && charts >= 2,
        "{thumbs} thumbnails, {charts} charts"
    );
    let probe = dir.join("probe.html");
    std::fs::write(&probe, PROBE).unwrap();
    let (dom, log) = (dir.join("dom.txt"), dir.join("log.txt"));
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            // The probe reads the framed page's document.
            "--allow-file-access-from-files",
            // Console messages and uncaught exceptions go to stderr.
            "--enable-logging=stderr",
            "--v=0",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", s(&dir.join("profile"))))
        .arg(format!("file://{}", s(&probe)))
        .stdout(std::fs::File::create(&dom).unwrap())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .expect("starting chromium");
    // A guard against a hung browser, not a measurement.
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if start.elapsed() > std::time::Duration::from_secs(300) {
            let _ = child.kill();
            panic!("chromium did not finish in 300 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    let log = std::fs::read_to_string(&log).unwrap();
    assert!(status.success(), "chromium: {status:?}\n{log}");
    let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(console.is_empty(), "console messages: {console:#?}");
    let dom = std::fs::read_to_string(&dom).unwrap();
    let want = format!("images {thumbs} decoded {thumbs} charts {charts}");
    assert!(
        dom.contains(&want),
        "want {want:?} in the probe's result:\n{dom}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
