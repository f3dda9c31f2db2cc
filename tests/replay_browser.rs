//! `replay.html` of a walking run, opened in a real headless Chromium: scrubbed to two moments
//! by its URL fragment (`#t=SECONDS`), the page must have run without an error, and its
//! screenshot must show the robot where the run's `trajectory.csv` says the CoM was: the red CoM
//! marker in both views, the blue torso above it in the side view, nothing of the robot 0.4 m
//! ahead of it, and the robot further on at the later moment.
//!
//! `.ci/run` installs Chromium (Debian's `chromium` package) and sets `SKYRS_BROWSER_TEST=1`;
//! without that variable the test says it is skipped and passes. `SKYRS_CHROMIUM` names another
//! browser binary than `/usr/bin/chromium`.

use std::path::{Path, PathBuf};
use std::process::Command;

const TORSO: [u8; 3] = [0x2f, 0x6f, 0xd0];
const COM: [u8; 3] = [0xe0, 0x20, 0x1b];
const WIDTH: u32 = 900;
const HEIGHT: u32 = 820;

fn browser() -> PathBuf {
    std::env::var_os("SKYRS_CHROMIUM").map_or_else(|| "/usr/bin/chromium".into(), PathBuf::from)
}

/// One headless browser run with a fresh profile; returns stdout.
fn chromium(dir: &Path, name: &str, args: &[String]) -> String {
    let profile = dir.join(format!("profile-{name}"));
    let _ = std::fs::remove_dir_all(&profile);
    std::fs::create_dir_all(&profile).unwrap();
    let out = Command::new(browser())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--force-device-scale-factor=1",
            "--hide-scrollbars",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .output()
        .expect("start chromium");
    assert!(
        out.status.success(),
        "chromium {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

struct Shot {
    width: usize,
    rgb: Vec<u8>,
}

impl Shot {
    fn read(path: &Path) -> Shot {
        let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let channels = match info.color_type {
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            other => panic!("unexpected PNG colour type {other:?}"),
        };
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        let rgb = buf[..info.buffer_size()]
            .chunks(channels)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        Shot {
            width: info.width as usize,
            rgb,
        }
    }

    fn at(&self, x: f64, y: f64) -> [u8; 3] {
        let (x, y) = (x.round() as usize, y.round() as usize);
        let i = 3 * (y * self.width + x);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Whether a pixel within `r` of (x, y) has colour `c` (anti-aliased edges aside).
    fn near(&self, x: f64, y: f64, r: i32, c: [u8; 3]) -> bool {
        (-r..=r).any(|dx| (-r..=r).any(|dy| close(self.at(x + dx as f64, y + dy as f64), c)))
    }
}

fn close(a: [u8; 3], b: [u8; 3]) -> bool {
    a.iter().zip(&b).all(|(x, y)| x.abs_diff(*y) <= 12)
}

/// The page's own report, from its dumped DOM: state, time shown, view transform, errors.
struct Dom {
    text: String,
}

impl Dom {
    fn attr(&self, name: &str) -> String {
        let key = format!("{name}=\"");
        let start = self
            .text
            .find(&key)
            .unwrap_or_else(|| panic!("no {name} in the page:\n{}", self.text))
            + key.len();
        let end = self.text[start..].find('"').unwrap() + start;
        self.text[start..end].replace("&quot;", "\"")
    }

    fn view(&self) -> serde_json::Value {
        serde_json::from_str(&self.attr("data-view")).unwrap()
    }
}

/// `trajectory.csv`'s CoM at time `t`.
fn com_at(dir: &Path, t: f64) -> [f64; 3] {
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    for l in lines {
        let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
        if (f[col("time")] - t).abs() < 1e-6 {
            return [f[col("com_x")], f[col("com_y")], f[col("com_z")]];
        }
    }
    panic!("no sample at t = {t} in trajectory.csv");
}

#[test]
fn the_replay_page_draws_the_robot_where_the_trajectory_says() {
    if std::env::var_os("SKYRS_BROWSER_TEST").is_none() {
        eprintln!(
            "skipped: set SKYRS_BROWSER_TEST=1 with Chromium installed (.ci/run does) to open replay.html in a headless browser"
        );
        return;
    }
    let dir = std::env::temp_dir().join(format!("skyrs-replay-browser-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let run = dir.join("run");
    let out = Command::new(env!("CARGO_BIN_EXE_skyrs"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "agents/manual.agent", "--quiet", "--episodes", "1"])
        .args(["--set", "task.max_time=20", "--out"])
        .arg(&run)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let page = run.join("replay.html");
    let size = std::fs::metadata(&page).unwrap().len();
    // 20 s at 25 frames a second: about 200 kB (a 75 s episode stays under 1 MB).
    assert!(size < 400_000, "replay.html is {size} bytes");

    let mut xs = Vec::new();
    for t in [2.0, 19.0] {
        let url = format!("file://{}#t={t}", page.display());
        let dom = Dom {
            text: chromium(&dir, "dom", &["--dump-dom".into(), url.clone()]),
        };
        assert_eq!(dom.attr("data-state"), "ready", "{}", dom.text);
        assert!(
            dom.text.contains("<pre id=\"errors\"></pre>"),
            "{}",
            dom.text
        );
        assert_eq!(dom.attr("data-time"), format!("{t:.3}"));
        assert!(
            dom.text.contains("<title>skyrs replay: run</title>"),
            "{}",
            dom.text
        );
        assert!(dom.text.contains("id=\"slider\""), "no time slider");
        assert!(dom.text.contains(">play</button>"), "no play button");
        assert!(dom.text.contains("primitive: "), "{}", dom.text);

        let png = dir.join(format!("shot-{t}.png"));
        chromium(
            &dir,
            "shot",
            &[
                format!("--window-size={WIDTH},{HEIGHT}"),
                format!("--screenshot={}", png.display()),
                url,
            ],
        );
        let shot = Shot::read(&png);
        let v = dom.view();
        let (x0, scale) = (v["x0"].as_f64().unwrap(), v["scale"].as_f64().unwrap());
        let ground = v["groundY"].as_f64().unwrap();
        let top_mid = v["topOffsetY"].as_f64().unwrap() + v["topMidY"].as_f64().unwrap();
        let [x, y, z] = com_at(&run, t);
        let px = (x - x0) * scale;
        // The CoM marker in the side view and in the top view.
        assert!(
            shot.near(px, ground - z * scale, 2, COM),
            "t = {t}: no CoM marker at ({px:.0}, {:.0}) in the side view: {:?}",
            ground - z * scale,
            shot.at(px, ground - z * scale)
        );
        assert!(
            shot.near(px, top_mid - y * scale, 2, COM),
            "t = {t}: no CoM marker in the top view"
        );
        // The torso above the CoM (the pelvis and the trunk span 0.1 to 0.5 m above it).
        let torso = (8..40)
            .filter(|k| close(shot.at(px, ground - (z + *k as f64 * 0.01) * scale), TORSO))
            .count();
        assert!(
            torso >= 20,
            "t = {t}: only {torso} of 32 torso pixels above the CoM"
        );
        // Nothing of the robot 0.4 m ahead: white above the ground line there.
        let ahead = px + 0.4 * scale;
        let robot = (5..150)
            .filter(|k| {
                let p = shot.at(ahead, ground - *k as f64 * 0.01 * scale);
                !close(p, [255, 255, 255]) && !close(p, COM)
            })
            .count();
        assert!(
            robot <= 3,
            "t = {t}: {robot} non-white pixels 0.4 m ahead of the robot"
        );
        xs.push(x);
    }
    // The manual gait walks: the second moment shows the robot further on.
    assert!(
        xs[1] - xs[0] > 0.3,
        "the robot moved only {:.3} m between the two moments",
        xs[1] - xs[0]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Without a browser: a learning run's page holds its best episode and its last one, as
/// episodes.csv names them, each with frames at 25 a second.
#[test]
fn a_learning_runs_page_holds_its_best_and_its_last_episode() {
    let dir = std::env::temp_dir().join(format!("skyrs-replay-data-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_skyrs"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "agents/s-disc-ql.agent", "--quiet", "--seed", "1"])
        .args(["--episodes", "5", "--set", "task.max_time=2", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    let returns: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(returns.len(), 5);
    let best = (0..5).fold(0, |b, i| if returns[i] > returns[b] { i } else { b });
    assert_ne!(
        best, 4,
        "this seed's best episode is not its last; pick another seed"
    );
    let html = std::fs::read_to_string(dir.join("replay.html")).unwrap();
    let start = html.find("{\"format\":\"skyrs-replay\"").unwrap();
    let end = html[start..].find("</script>").unwrap() + start;
    let data: serde_json::Value = serde_json::from_str(&html[start..end]).unwrap();
    let episodes = data["episodes"].as_array().unwrap();
    let shown: Vec<(&str, i64)> = episodes
        .iter()
        .map(|e| (e["name"].as_str().unwrap(), e["episode"].as_i64().unwrap()))
        .collect();
    assert_eq!(shown, [("best", best as i64), ("last", 4)]);
    let stride = (data["header"].as_u64().unwrap()
        + data["per_link"].as_u64().unwrap() * data["links"].as_u64().unwrap())
        as usize;
    for e in episodes {
        let frames = e["frames"].as_array().unwrap();
        assert_eq!(frames.len() % stride, 0);
        // 0 to 2 s at 25 frames a second: 0, 40, ..., 2000 ms.
        assert_eq!(frames.len() / stride, 51);
        assert_eq!(frames[50 * stride].as_i64(), Some(2000));
        let ret = (e["return"].as_f64().unwrap() * 100.0).round() as i64;
        // The return so far in the last frame is the episode's return.
        assert_eq!(frames[50 * stride + 3].as_i64(), Some(ret));
    }
    let _ = std::fs::remove_dir_all(&dir);
}
