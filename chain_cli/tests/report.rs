//! `report.html` looked at the way a user looks at it: opened from disk in headless
//! Chromium (the system's package; `.ci/run` installs it), which runs the page's script.
//! For every shipped scene: no script error (neither the page's own error trap nor
//! Chromium's console saw one), as many animation frames as the page says (and as the
//! run's rows give, at most 2000), the animation plays, and the slider moves the drawn
//! chain (two screenshots at two frames differ; both kept under
//! `target/report-screenshots/` for review). A failed run's report shows the failure; a
//! batch's index links every case's report. The page's structure is an insta snapshot
//! (`tests/snapshots/`), numbers masked, so that template changes show as diffs.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{chain, repo, scratch};

/// The Chromium binary: `$CHROMIUM`, or the first of the Debian and upstream names on the
/// PATH. A missing browser fails the test with what to install: the page must be seen.
fn chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return PathBuf::from(p);
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for name in ["chromium", "chromium-browser", "google-chrome", "chrome"] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return p;
            }
        }
    }
    panic!(
        "no Chromium found: install it (Debian: apt-get install chromium) or set CHROMIUM to its path"
    );
}

/// What headless Chromium made of a page: the DOM after its scripts ran (for `--dump-dom`)
/// and the console lines Chromium logged.
struct Seen {
    dom: String,
    console: Vec<String>,
}

/// Opens `url` in headless Chromium with `extra` arguments (a screenshot or a DOM dump),
/// two seconds of virtual time for the script, and a profile of its own in `profile`.
fn open(url: &str, extra: &[String], profile: &Path) -> Seen {
    let out = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--no-first-run",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=2000",
            "--window-size=1000,1600",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("Chromium starts");
    assert!(
        out.status.success(),
        "Chromium failed on {url}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    Seen {
        dom: String::from_utf8_lossy(&out.stdout).into_owned(),
        console: stderr
            .lines()
            .filter(|l| l.contains("CONSOLE"))
            .map(String::from)
            .collect(),
    }
}

/// The value of `attr` in the DOM's `<body ...>` tag.
fn body_attr(dom: &str, attr: &str) -> String {
    let start = dom.find("<body").expect("a body");
    let tag = &dom[start..start + dom[start..].find('>').expect("the tag's end")];
    let key = format!("{attr}=\"");
    let at = tag
        .find(&key)
        .unwrap_or_else(|| panic!("no {attr} on {tag}"));
    let rest = &tag[at + key.len()..];
    rest[..rest.find('"').expect("closing quote")].to_string()
}

/// The text of the element with `id` (its first text, up to the next tag).
fn text_of(html: &str, id: &str) -> String {
    let key = format!("id=\"{id}\"");
    let at = html.find(&key).unwrap_or_else(|| panic!("no #{id}"));
    let rest = &html[at..];
    let open_end = rest.find('>').expect("tag end") + 1;
    let rest = &rest[open_end..];
    rest[..rest.find('<').unwrap_or(rest.len())].to_string()
}

fn file_url(path: &Path) -> String {
    format!("file://{}", path.canonicalize().unwrap().display())
}

fn run_scene(scene: &Path, out: &Path, duration: Option<f64>) -> std::process::Output {
    let mut cmd = chain();
    cmd.arg("run").arg(scene).arg("--out").arg(out);
    if let Some(d) = duration {
        cmd.args(["--duration", &d.to_string()]);
    }
    cmd.output().unwrap()
}

/// Every shipped scene (its first 20 s at most: the page is the same kind of page, and
/// the suite stays quick): its report opens without script errors, shows as many frames
/// as it says, plays, and the slider moves the chain.
#[test]
fn every_shipped_scene_report_opens_and_plays() {
    let shots = repo().join("target/report-screenshots");
    std::fs::create_dir_all(&shots).unwrap();
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(repo().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 8, "the shipped scenes: {scenes:?}");
    for scene in &scenes {
        let name = scene.file_stem().unwrap().to_string_lossy().into_owned();
        let out = scratch(&format!("report_{name}"));
        let text = std::fs::read_to_string(scene).unwrap();
        let duration = text
            .lines()
            .find_map(|l| l.trim().strip_prefix("duration = "))
            .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
            .unwrap_or(10.0);
        let run = run_scene(scene, &out, Some(duration.min(20.0)));
        assert!(
            run.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let report = out.join("report.html");
        let html = std::fs::read_to_string(&report).unwrap();
        // Self-contained: nothing fetched from anywhere.
        for needle in ["http://", "https://", "<link", "src="] {
            let allowed = needle == "http://"
                && html.matches(needle).count() == html.matches("http://www.w3.org/").count();
            assert!(
                !html.contains(needle) || allowed,
                "{name}: the page refers to something outside it ({needle})"
            );
        }
        let rows = std::fs::read_to_string(out.join("nodes.csv"))
            .unwrap()
            .lines()
            .count()
            - 1;
        let stated: usize = text_of(&html, "frame-count").parse().unwrap();
        assert_eq!(stated, rows.min(2000), "{name}: the frames the page states");

        let profile = scratch(&format!("chromium_{name}"));
        let url = file_url(&report);
        let playing = open(&format!("{url}#play"), &["--dump-dom".into()], &profile);
        assert!(
            playing.console.is_empty(),
            "{name}: console: {:?}",
            playing.console
        );
        assert_eq!(body_attr(&playing.dom, "data-errors"), "0", "{name}");
        assert_eq!(
            text_of(&playing.dom, "script-errors"),
            "",
            "{name}: the page's error trap"
        );
        let frames: usize = body_attr(&playing.dom, "data-frames").parse().unwrap();
        assert_eq!(frames, stated, "{name}: frames the script loaded");
        let frame: usize = body_attr(&playing.dom, "data-frame").parse().unwrap();
        assert!(frame > 0, "{name}: the animation did not advance");

        let later = (2 * frames / 3).max(1);
        let mut pngs = Vec::new();
        for (tag, k) in [("start", 0), ("later", later)] {
            let png = shots.join(format!("{name}-{tag}.png"));
            let _ = std::fs::remove_file(&png);
            let seen = open(
                &format!("{url}#frame={k}"),
                &[format!("--screenshot={}", png.display())],
                &profile,
            );
            assert!(
                seen.console.is_empty(),
                "{name}: console: {:?}",
                seen.console
            );
            let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(bytes.starts_with(b"\x89PNG"), "{name}: not a PNG");
            pngs.push(bytes);
        }
        assert_ne!(
            pngs[0], pngs[1],
            "{name}: the chain drawn at frames 0 and {later} looks the same"
        );
    }
}

/// A run that fails part-way keeps a report that says so: the status, the error and the
/// time of failure, with the frames computed up to it.
#[test]
fn failed_run_report_shows_the_failure() {
    let dir = scratch("report_failed");
    let scene = dir.join("taut.toml");
    // The right end runs away: the chain is pulled taut at about t = 1.6 s.
    std::fs::write(
        &scene,
        std::fs::read_to_string(repo().join("scenes/example1.toml"))
            .unwrap()
            .replace("x = \"30 + 5*cos(0.5*t)\"", "x = \"35 + 8*t\""),
    )
    .unwrap();
    let out = dir.join("out");
    let run = run_scene(&scene, &out, None);
    assert_eq!(
        run.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report = out.join("report.html");
    let html = std::fs::read_to_string(&report).unwrap();
    assert!(html.contains("class=\"status failed\""));
    let error = text_of(&html, "error");
    assert!(
        error.contains("taut") || error.contains("farther apart"),
        "{error}"
    );
    assert!(html.contains("(at t = "), "the time of failure");
    let seen = open(
        &file_url(&report),
        &["--dump-dom".into()],
        &scratch("chromium_failed"),
    );
    assert!(seen.console.is_empty(), "console: {:?}", seen.console);
    assert_eq!(body_attr(&seen.dom, "data-errors"), "0");
    assert!(
        body_attr(&seen.dom, "data-frames")
            .parse::<usize>()
            .unwrap()
            > 0
    );
}

/// `chain report DIR` writes the same page from an existing output folder; a folder
/// without a run's summary is an error that names the file.
#[test]
fn chain_report_rewrites_the_page() {
    let out = scratch("report_again");
    let run = run_scene(&repo().join("scenes/example2.toml"), &out, Some(1.0));
    assert!(run.status.success());
    let first = std::fs::read_to_string(out.join("report.html")).unwrap();
    std::fs::remove_file(out.join("report.html")).unwrap();
    let again = chain().arg("report").arg(&out).output().unwrap();
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(out.join("report.html")).unwrap(),
        first
    );
    let empty = scratch("report_empty");
    let bad = chain().arg("report").arg(&empty).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("summary.json"), "{err}");
    // --no-report skips it.
    let skip = scratch("report_skipped");
    let run = chain()
        .arg("run")
        .arg(repo().join("scenes/example2.toml"))
        .args(["--duration", "0.5", "--no-report", "--out"])
        .arg(&skip)
        .output()
        .unwrap();
    assert!(run.status.success());
    assert!(!skip.join("report.html").exists());
    assert!(skip.join("summary.json").exists());
}

/// A batch writes index.html: one row per case with its status, linking each case's
/// report, which exists; the index opens without script errors.
#[test]
fn batch_index_links_every_case() {
    let dir = scratch("report_batch");
    std::fs::copy(repo().join("scenes/example2.toml"), dir.join("base.toml")).unwrap();
    std::fs::write(
        dir.join("cases.toml"),
        "base = \"base.toml\"\nduration = 0.5\n[product]\n\"chain.links\" = [6, 8]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let run = chain()
        .arg("batch")
        .arg(dir.join("cases.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    let links: Vec<&str> = index
        .split("href=\"")
        .skip(1)
        .map(|s| &s[..s.find('"').unwrap()])
        .collect();
    assert_eq!(links.len(), 2, "{index}");
    for l in &links {
        assert!(out.join(l).is_file(), "{l} does not exist");
    }
    assert_eq!(index.matches("<tr class=\"completed\">").count(), 2);
    let seen = open(
        &file_url(&out.join("index.html")),
        &["--dump-dom".into()],
        &scratch("chromium_batch"),
    );
    assert!(seen.console.is_empty(), "console: {:?}", seen.console);
}

/// The page's structure: tags, attributes and words, with every number masked (`#`) and
/// the style, the script, the data and the plots' SVG bodies left out (each its own
/// thing; the plots are plotters' output).
fn structure(html: &str) -> String {
    let mut s = html.to_string();
    for (open, close) in [
        ("<style>", "</style>"),
        ("<script", "</script>"),
        ("<svg", "</svg>"),
    ] {
        let mut out = String::with_capacity(s.len());
        let mut rest = s.as_str();
        while let Some(i) = rest.find(open) {
            out.push_str(&rest[..i]);
            let after = &rest[i..];
            let end = after.find(close).map_or(after.len(), |j| j + close.len());
            out.push_str(open);
            out.push_str("...");
            out.push_str(close);
            rest = &after[end..];
        }
        out.push_str(rest);
        s = out;
    }
    // Masks numbers: a digit run with its sign, point, exponent.
    let mut masked = String::with_capacity(s.len());
    let b: Vec<char> = s.chars().collect();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            while i < b.len()
                && (b[i].is_ascii_digit()
                    || b[i] == '.'
                    || ((b[i] == 'e' || b[i] == 'E')
                        && b.get(i + 1)
                            .is_some_and(|c| c.is_ascii_digit() || *c == '-')))
            {
                i += 1;
                if i < b.len() && b[i - 1].eq_ignore_ascii_case(&'e') && b[i] == '-' {
                    i += 1;
                }
            }
            if masked.ends_with('-') {
                masked.pop();
            }
            masked.push('#');
        } else {
            masked.push(b[i]);
            i += 1;
        }
    }
    masked
}

#[test]
fn report_structure_snapshot() {
    let out = scratch("report_snapshot");
    let run = run_scene(&repo().join("scenes/example2_slack.toml"), &out, Some(1.0));
    assert!(run.status.success());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let html = html
        .replace(&out.display().to_string(), "OUT")
        .replace(&repo().display().to_string(), "REPO");
    insta::assert_snapshot!("report_example2_slack", structure(&html));
}
