//! `report.html` looked at the way a user looks at it: opened from disk in headless
//! Chromium (the system's package; `.ci/run` installs it), which runs the page's script.
//! For every shipped scene: no script error (neither the page's own error trap nor
//! Chromium's console saw one), as many animation frames as the page says (and as the
//! run's rows give, at most 2000), the animation plays, and the slider moves the drawn
//! chain (two screenshots at two frames differ; both kept under
//! `target/report-screenshots/` for review). A failed run's report shows the failure; a
//! batch's index links every case's report. A run in space gets the 3D viewer (a planar
//! run the planar view): its standard views draw nodes.csv's nodes as their projections,
//! its camera turns, zooms and moves with the mouse, its screenshots differ between frames
//! and between views; its extremes table has the x, y and z ranges. The page's structure
//! is an insta snapshot (`tests/snapshots/`), numbers masked, so that template changes
//! show as diffs: a planar page and a page in space.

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

/// The run's summary.json in `out`.
fn summary_json(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// The animation's SVG (#scene) in a DOM: from its tag to its end.
fn scene_svg(dom: &str) -> &str {
    let start = dom.find("<svg id=\"scene\"").expect("the #scene SVG");
    let end = start + dom[start..].find("</svg>").expect("its end");
    &dom[start..end]
}

/// The value of `attr` in the tag `tag` (its text from `<` to `>`).
fn tag_attr(tag: &str, attr: &str) -> Option<String> {
    let key = format!(" {attr}=\"");
    let at = tag.find(&key)? + key.len();
    Some(tag[at..at + tag[at..].find('"')?].to_string())
}

/// The tags `<name ...>` in `html` whose class is `class`: each tag's text (from `<` to
/// `>`) and what follows it.
fn tags<'a>(html: &'a str, name: &str, class: &str) -> Vec<(&'a str, &'a str)> {
    let open = format!("<{name} ");
    html.match_indices(&open)
        .map(|(i, _)| {
            let end = i + html[i..].find('>').unwrap();
            (&html[i..end], &html[end + 1..])
        })
        .filter(|(t, _)| tag_attr(t, "class").as_deref() == Some(class))
        .collect()
}

/// The drawn nodes of the animation (its circles of class `node`): (cx, cy) in the
/// picture.
fn drawn_nodes(dom: &str) -> Vec<[f64; 2]> {
    tags(scene_svg(dom), "circle", "node")
        .iter()
        .map(|(t, _)| ["cx", "cy"].map(|a| tag_attr(t, a).unwrap().parse::<f64>().unwrap()))
        .collect()
}

/// The texts of the `<text>` elements of class `class` in `html`.
fn texts(html: &str, class: &str) -> Vec<String> {
    tags(html, "text", class)
        .iter()
        .map(|(_, rest)| rest[..rest.find('<').unwrap()].to_string())
        .collect()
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
        let viewer = ["plane", "space"][usize::from(summary_json(&out)["dimensions"] == 3)];
        assert_eq!(body_attr(&playing.dom, "data-viewer"), viewer, "{name}");
        let frame: usize = body_attr(&playing.dom, "data-frame").parse().unwrap();
        assert!(frame > 0, "{name}: the animation did not advance");

        let later = (2 * frames / 3).max(1);
        let pngs = [("start", 0), ("later", later)].map(|(tag, k)| {
            screenshot(
                &format!("{url}#frame={k}"),
                &format!("{name}-{tag}"),
                &profile,
                &[],
            )
        });
        assert_ne!(
            pngs[0], pngs[1],
            "{name}: the chain drawn at frames 0 and {later} looks the same"
        );
    }
}

/// The nodes (x, y, z) of row `row` of a run in space's nodes.csv in `out`.
fn space_nodes(out: &Path, row: usize) -> Vec<[f64; 3]> {
    let text = std::fs::read_to_string(out.join("nodes.csv")).unwrap();
    let line = text.lines().nth(row + 1).expect("the row");
    let v: Vec<f64> = line
        .split(',')
        .skip(1)
        .map(|w| w.parse().unwrap())
        .collect();
    v.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect()
}

/// Asserts that the drawn nodes `drawn` are the nodes `nodes` projected orthographically
/// with the coordinate `right` to the picture's right and `up` up, at one scale (the
/// picture's y grows downwards).
fn assert_projection(what: &str, drawn: &[[f64; 2]], nodes: &[[f64; 3]], right: usize, up: usize) {
    assert_eq!(drawn.len(), nodes.len(), "{what}: the nodes drawn");
    let far = (1..nodes.len())
        .max_by(|&a, &b| {
            let d = |k: usize| (nodes[k][right] - nodes[0][right]).abs();
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    let scale = (drawn[far][0] - drawn[0][0]) / (nodes[far][right] - nodes[0][right]);
    assert!(scale > 1.0, "{what}: {scale} px per m");
    for (k, (q, p)) in drawn.iter().zip(nodes).enumerate() {
        let dx = q[0] - drawn[0][0] - scale * (p[right] - nodes[0][right]);
        let dy = q[1] - drawn[0][1] + scale * (p[up] - nodes[0][up]);
        assert!(
            dx.abs() < 1e-6 && dy.abs() < 1e-6,
            "{what}: node {} drawn at {q:?}, {dx}, {dy} px off",
            k + 1
        );
    }
}

/// The screenshot of `url` into `target/report-screenshots/NAME.png` (Chromium given the
/// arguments `extra` too), its bytes.
fn screenshot(url: &str, name: &str, profile: &Path, extra: &[String]) -> Vec<u8> {
    let shots = repo().join("target/report-screenshots");
    std::fs::create_dir_all(&shots).unwrap();
    let png = shots.join(format!("{name}.png"));
    let _ = std::fs::remove_file(&png);
    let mut args = extra.to_vec();
    args.push(format!("--screenshot={}", png.display()));
    let seen = open(url, &args, profile);
    assert!(
        seen.console.is_empty(),
        "{name}: console: {:?}",
        seen.console
    );
    let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(bytes.starts_with(b"\x89PNG"), "{name}: not a PNG");
    bytes
}

/// A run in space gets the 3D viewer: the body's data-viewer, the view buttons, the grid,
/// axes and triad, both ends' paths and the links. The plan and the elevation along -y
/// draw frame K's nodes of nodes.csv as the projections onto (x, y) and (x, z), the
/// elevation in the ends' plane (example 1 in space starts in the x-z plane) as the latter;
/// the oblique view differs from both; the fragment's view is the one shown. Screenshots at
/// two frames differ, and of two views at one frame. The extremes table holds the x, y and
/// z ranges of both ends, the force plot's caption the magnitude of the three components.
#[test]
fn space_report_draws_the_chain_in_3d() {
    let out = scratch("report_space_views");
    let run = run_scene(&repo().join("scenes/example1_space.toml"), &out, None);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let url = file_url(&out.join("report.html"));
    let profile = scratch("chromium_space_views");
    let k = 120;
    let dom = |fragment: &str| {
        let seen = open(
            &format!("{url}#{fragment}"),
            &["--dump-dom".into()],
            &profile,
        );
        assert!(
            seen.console.is_empty(),
            "{fragment}: console: {:?}",
            seen.console
        );
        assert_eq!(body_attr(&seen.dom, "data-errors"), "0", "{fragment}");
        assert_eq!(
            body_attr(&seen.dom, "data-frame"),
            k.to_string(),
            "{fragment}"
        );
        seen.dom
    };
    let oblique = dom(&format!("frame={k}"));
    assert_eq!(body_attr(&oblique, "data-viewer"), "space");
    assert_eq!(body_attr(&oblique, "data-camera"), "oblique");
    assert!(oblique.contains("id=\"view-controls\""));
    let svg = scene_svg(&oblique);
    assert!(tags(svg, "line", "grid").len() >= 4, "the grid");
    assert_eq!(texts(svg, "axis-label"), ["x (m)", "y (m)", "z (m)"]);
    assert_eq!(texts(svg, "triad-label"), ["x", "y", "z"]);
    let paths = tags(svg, "polyline", "end-path").len();
    assert_eq!(paths, 2, "both ends' paths");
    assert_eq!(tags(svg, "line", "link").len(), 10);
    let nodes = space_nodes(&out, k);
    for (view, up) in [("plan", 1), ("front", 2), ("ends", 2)] {
        let seen = dom(&format!("frame={k}&view={view}"));
        assert_eq!(body_attr(&seen, "data-camera"), view);
        assert_projection(view, &drawn_nodes(&seen), &nodes, 0, up);
        assert_ne!(
            drawn_nodes(&oblique),
            drawn_nodes(&seen),
            "oblique and {view}"
        );
    }
    assert_eq!(
        text_of(&dom(&format!("view=plan&frame={k}")), "elevation"),
        "90"
    );
    screenshots_in_space(&url, k, &profile);
    extremes_in_space(&out, &oblique);
}

/// Screenshots of the page of a run in space at `url`: at frames 0 and `k` in the oblique
/// view, and at frame `k` in the plan, the elevations and a view of the fragment's angles
/// and zoom; the two frames differ, and the plan differs from the elevation along -y and
/// from the oblique view.
fn screenshots_in_space(url: &str, k: usize, profile: &Path) {
    let shot =
        |fragment: &str, name: &str| screenshot(&format!("{url}#{fragment}"), name, profile, &[]);
    let start = shot("frame=0", "space-oblique-start");
    let later = shot(&format!("frame={k}"), "space-oblique-later");
    assert_ne!(
        start, later,
        "the 3D view at frames 0 and {k} looks the same"
    );
    let plan = shot(&format!("frame={k}&view=plan"), "space-plan");
    let front = shot(&format!("frame={k}&view=front"), "space-front");
    shot(&format!("frame={k}&view=ends"), "space-ends");
    shot(&format!("frame={k}&az=-130&el=35&zoom=1.2"), "space-custom");
    assert_ne!(plan, front, "the plan and the elevation look the same");
    assert_ne!(plan, later, "the plan and the oblique view look the same");
}

/// A planar run's page keeps the planar view: the body's data-viewer says so, and there is
/// no camera, no view buttons, no grid, axes, shadow or triad; its links are drawn, and the
/// force plot's caption is |(H, V)|.
#[test]
fn planar_report_keeps_the_planar_view() {
    let out = scratch("report_planar_view");
    let run = run_scene(&repo().join("scenes/example1.toml"), &out, Some(2.0));
    assert!(run.status.success());
    let seen = open(
        &file_url(&out.join("report.html")),
        &["--dump-dom".into()],
        &scratch("chromium_planar_view"),
    );
    assert!(seen.console.is_empty(), "console: {:?}", seen.console);
    assert_eq!(body_attr(&seen.dom, "data-viewer"), "plane");
    assert!(!seen.dom.contains("data-camera"));
    assert!(!seen.dom.contains("id=\"view-controls\""));
    let svg = scene_svg(&seen.dom);
    for class in ["grid", "axis", "shadow", "triad-axis"] {
        assert!(
            !svg.contains(&format!("class=\"{class}\"")),
            "planar: {class}"
        );
    }
    assert_eq!(tags(svg, "line", "link").len(), 10);
    assert!(seen.dom.contains("|(H<sub>1</sub>, V<sub>1</sub>)|"));
}

/// The page of a run in space (its DOM `dom`, the run in `out`): the extremes table's rows
/// are the ends' x, y and z ranges of summary.json (to its six digits) and the force plot's
/// caption gives |F| of the three components.
fn extremes_in_space(out: &Path, dom: &str) {
    let f = &summary_json(out)["end_forces_n"];
    let at = dom.find("id=\"extremes\"").unwrap();
    let table = &dom[at..at + dom[at..].find("</table>").unwrap()];
    let rows: Vec<Vec<String>> = table
        .split("<tr>")
        .skip(2)
        .map(|r| {
            r.split("<td>")
                .skip(1)
                .map(|c| c[..c.find('<').unwrap()].to_string())
                .collect()
        })
        .collect();
    let expected = [
        ("Fx1 (left)", "left_h"),
        ("Fy1 (left)", "left_y"),
        ("Fz1 (left)", "left_v"),
        ("Fx_N+1 (right)", "right_h"),
        ("Fy_N+1 (right)", "right_y"),
        ("Fz_N+1 (right)", "right_v"),
    ];
    assert_eq!(rows.len(), expected.len(), "{rows:?}");
    for (row, (name, key)) in rows.iter().zip(expected) {
        assert_eq!(row[0], name);
        for (cell, end) in row[1..].iter().zip(["min", "max"]) {
            let want = f[key][end].as_f64().unwrap();
            let got: f64 = cell.parse().unwrap();
            assert!(
                (got - want).abs() <= 1e-5 * want.abs(),
                "{name} {end}: {got} vs {want}"
            );
        }
    }
    assert!(dom.contains("Fy<sub>1</sub>²"), "the force plot's caption");
}

/// The page that drives a report's 3D viewer with the mouse (in an iframe of it): a drag,
/// a wheel turn, the plan button, then a shift-drag; after each step the camera as the
/// report shows it and its first node's place go into this page's body attributes.
const DRIVER: &str = r##"<!DOCTYPE html>
<html><body data-done="0">
<iframe id="report" src="report.html#frame=40" width="1000" height="900"></iframe>
<script>
const frame = document.getElementById("report");
frame.addEventListener("load", function () {
  const d = frame.contentDocument, w = frame.contentWindow, b = document.body.dataset;
  const svg = d.getElementById("scene"), r = svg.getBoundingClientRect();
  const read = function (step) {
    b[step + "Az"] = d.getElementById("azimuth").textContent;
    b[step + "El"] = d.getElementById("elevation").textContent;
    b[step + "Zoom"] = d.getElementById("zoom").textContent;
    b[step + "Camera"] = d.body.dataset.camera;
    const node = d.querySelector("#scene circle.node");
    b[step + "Node"] = node.getAttribute("cx") + " " + node.getAttribute("cy");
  };
  const at = (dx, dy, shift) => ({ clientX: r.left + 300 + dx, clientY: r.top + 200 + dy, button: 0, shiftKey: shift, bubbles: true, pointerId: 1 });
  const drag = function (dx, dy, shift) {
    svg.dispatchEvent(new w.PointerEvent("pointerdown", at(0, 0, shift)));
    svg.dispatchEvent(new w.PointerEvent("pointermove", at(dx / 2, dy / 2, shift)));
    svg.dispatchEvent(new w.PointerEvent("pointermove", at(dx, dy, shift)));
    svg.dispatchEvent(new w.PointerEvent("pointerup", at(dx, dy, shift)));
  };
  read("before");
  drag(100, 40, false);
  read("dragged");
  svg.dispatchEvent(new w.WheelEvent("wheel", { deltaY: -200, bubbles: true, cancelable: true }));
  read("wheeled");
  d.querySelector('#view-controls [data-view="plan"]').click();
  read("plan");
  drag(30, -20, true);
  read("moved");
  b.done = "1";
});
</script>
</body></html>
"##;

/// The 3D viewer's camera follows the mouse: dragging right by 100 px and down by 40 px
/// turns the azimuth by -50 degrees and the elevation by +20 (a custom view), the wheel
/// zooms in, the plan button shows the plan unzoomed, and a shift-drag moves the picture
/// by the drag without turning it. Driven from a page that holds the report in an iframe
/// (files may read files: `--allow-file-access-from-files`); a screenshot of the end kept.
#[test]
fn space_report_camera_follows_the_mouse() {
    let out = scratch("report_space_mouse");
    let run = run_scene(&repo().join("scenes/example1_space.toml"), &out, Some(6.0));
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    std::fs::write(out.join("driver.html"), DRIVER).unwrap();
    let url = file_url(&out.join("driver.html"));
    let profile = scratch("chromium_space_mouse");
    let files = "--allow-file-access-from-files".to_string();
    let seen = open(&url, &[files.clone(), "--dump-dom".into()], &profile);
    assert!(seen.console.is_empty(), "console: {:?}", seen.console);
    let b = |key: &str| body_attr(&seen.dom, key);
    assert_eq!(b("data-done"), "1", "{}", seen.dom);
    let number = |key: &str| b(key).parse::<f64>().unwrap();
    assert_eq!(b("data-before-camera"), "oblique");
    assert_eq!(b("data-dragged-camera"), "custom");
    assert_eq!(number("data-dragged-az"), number("data-before-az") - 50.0);
    assert_eq!(number("data-dragged-el"), number("data-before-el") + 20.0);
    assert_ne!(b("data-dragged-node"), b("data-before-node"));
    assert!(number("data-wheeled-zoom") > 1.2, "the wheel zooms in");
    assert_eq!(b("data-wheeled-az"), b("data-dragged-az"));
    assert_eq!(b("data-plan-camera"), "plan");
    assert_eq!(
        (b("data-plan-az"), b("data-plan-el")),
        ("-90".into(), "90".into())
    );
    assert_eq!(b("data-plan-zoom"), "1");
    assert_eq!(b("data-moved-camera"), "plan");
    let place = |key: &str| -> Vec<f64> { b(key).split(' ').map(|v| v.parse().unwrap()).collect() };
    let (from, to) = (place("data-plan-node"), place("data-moved-node"));
    assert!((to[0] - from[0] - 30.0).abs() < 1e-9 && (to[1] - from[1] + 20.0).abs() < 1e-9);
    screenshot(&url, "space-mouse", &profile, &[files]);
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

/// The page of a run in space: the 3D viewer's controls, the force plot's caption of the
/// three components, the extremes' x, y and z rows and the plan view among the figures.
#[test]
fn report_structure_snapshot_space() {
    let out = scratch("report_snapshot_space");
    let run = run_scene(&repo().join("scenes/example1_space.toml"), &out, Some(1.0));
    assert!(run.status.success());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let html = html
        .replace(&out.display().to_string(), "OUT")
        .replace(&repo().display().to_string(), "REPO");
    insta::assert_snapshot!("report_example1_space", structure(&html));
}
