//! `granflow campaign` as a user runs it: the shipped quick campaign, killed with SIGKILL at
//! several moments and resumed, sharded and merged — every way ends in the same table.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Instant;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_granflow"))
}

fn granflow(args: &[&str]) -> Output {
    bin().args(args).output().expect("run granflow")
}

fn quick() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/campaigns/quick.toml")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// A small campaign of the quick one's cell: shorter shearing, four points.
fn small(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(quick())
        .expect("quick.toml")
        .replace("min_shear_time = 1.0", "min_shear_time = 0.3")
        .replace("min_average_time = 0.5", "min_average_time = 0.15")
        .replace("max_shear_time = 2.0", "max_shear_time = 0.4");
    let p = dir.join("small.toml");
    std::fs::write(&p, text).expect("write");
    p
}

/// points.csv without the wall-time columns (which differ between runs by nature).
fn table_without_wall_time(dir: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(dir.join("points.csv")).expect("points.csv");
    let head: Vec<String> = r.headers().expect("header").iter().map(str::to_string).collect();
    let keep: Vec<usize> = (0..head.len()).filter(|&i| !head[i].starts_with("wall_seconds")).collect();
    let mut rows = vec![keep.iter().map(|&i| head[i].clone()).collect::<Vec<_>>()];
    for rec in r.records() {
        let rec = rec.expect("row");
        rows.push(keep.iter().map(|&i| rec[i].to_string()).collect());
    }
    rows
}

#[test]
fn quick_campaign_runs_and_writes_its_table() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("q");
    let o = granflow(&["campaign", s(&quick()), "--out", s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = table_without_wall_time(&out);
    assert_eq!(t.len(), 5, "four points and a header");
    let col = |name: &str| t[0].iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    let (st, sz, v, mu, e) =
        (col("status"), col("control.sigma_z"), col("shear.bottom_velocity"), col("mu"), col("void_ratio"));
    for row in &t[1..] {
        assert_eq!(row[st], "done");
        let mu: f64 = row[mu].parse().expect("mu");
        let e: f64 = row[e].parse().expect("e");
        // A sheared packing of frictional spheres: 0.2 < μ < 1, 0.4 < e < 1.5.
        assert!((0.2..1.0).contains(&mu) && (0.4..1.5).contains(&e), "μ {mu}, e {e}");
    }
    assert_eq!((t[1][sz].as_str(), t[1][v].as_str()), ("984", "3"));
    assert_eq!((t[4][sz].as_str(), t[4][v].as_str()), ("2000", "6"));
    assert!(out.join("points.parquet").is_file());
    for p in ["p0000.toml", "p0003/summary.json", "p0003/checkpoint.bin", "p0003/point.json"] {
        assert!(out.join("points").join(p).is_file(), "{p}");
    }
    // A point's config reruns alone with the cell's own command.
    let cfg = std::fs::read_to_string(out.join("points/p0001.toml")).expect("point config");
    assert!(cfg.contains("bottom_velocity = 6.0"), "{cfg}");
    // A second run into the same folder is refused; --resume has nothing left to do.
    let o = granflow(&["campaign", s(&quick()), "--out", s(&out), "--quiet"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    let before = std::fs::read(out.join("points.csv")).expect("csv");
    let o = granflow(&["campaign", s(&quick()), "--out", s(&out), "--quiet", "--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        before,
        std::fs::read(out.join("points.csv")).expect("csv"),
        "a finished campaign reruns nothing"
    );
}

#[test]
fn killed_at_any_moment_and_resumed_gives_the_same_table() {
    let d = tempfile::tempdir().expect("tempdir");
    let campaign = small(d.path());
    let whole = d.path().join("whole");
    let t0 = Instant::now();
    let o = granflow(&["campaign", s(&campaign), "--out", s(&whole), "--quiet", "--jobs", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let full = t0.elapsed();
    let expected = table_without_wall_time(&whole);
    // Kill -9 (SIGKILL) at 15 %, 40 % and 70 % of an uninterrupted run's time, resuming each time,
    // with checkpoints every 1,500 steps so that kills land between checkpoints and mid-point.
    let cut = d.path().join("cut");
    for (k, frac) in [0.15, 0.4, 0.7].into_iter().enumerate() {
        let mut cmd = bin();
        cmd.args([
            "campaign",
            s(&campaign),
            "--out",
            s(&cut),
            "--quiet",
            "--jobs",
            "2",
            "--checkpoint-every",
            "1500",
        ]);
        if k > 0 {
            cmd.arg("--resume");
        }
        let mut child = cmd.spawn().expect("spawn");
        std::thread::sleep(full.mul_f64(frac));
        // SIGKILL: no chance to clean up (the child may have finished already).
        let _ = child.kill();
        let _ = child.wait();
        if k == 0 {
            // The first kill lands before the campaign is over.
            let done = (0..4)
                .filter(|i| {
                    std::fs::read_to_string(cut.join(format!("points/p000{i}/point.json")))
                        .is_ok_and(|t| t.contains("\"done\""))
                })
                .count();
            assert!(done < 4, "the first kill came after the end");
        }
    }
    let o = granflow(&[
        "campaign",
        s(&campaign),
        "--out",
        s(&cut),
        "--quiet",
        "--jobs",
        "2",
        "--checkpoint-every",
        "1500",
        "--resume",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(table_without_wall_time(&cut), expected, "killed and resumed ≠ uninterrupted");

    // Two shards in their own folders, merged: the same table.
    for i in ["1/2", "2/2"] {
        let dir = d.path().join(format!("shard-{}", &i[..1]));
        let o =
            granflow(&["campaign", s(&campaign), "--out", s(&dir), "--quiet", "--shard", i, "--jobs", "1"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(table_without_wall_time(&dir).len(), 3, "shard {i} holds two points");
    }
    let merged = d.path().join("merged");
    let o = granflow(&[
        "campaign",
        "merge",
        s(&d.path().join("shard-1")),
        s(&d.path().join("shard-2")),
        "--out",
        s(&merged),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(table_without_wall_time(&merged), expected, "merged shards ≠ one campaign");
    // A shard given twice, or a folder of another campaign, is refused.
    let o = granflow(&[
        "campaign",
        "merge",
        s(&d.path().join("shard-1")),
        s(&d.path().join("shard-1")),
        "--out",
        s(&d.path().join("m2")),
    ]);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("given twice"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let other = std::fs::read_to_string(&campaign).expect("read").replace("2000.0", "2500.0");
    std::fs::write(&campaign, other).expect("write");
    let o = granflow(&["campaign", s(&campaign), "--out", s(&cut), "--quiet", "--resume"]);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("another campaign"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn bad_campaigns_name_the_point_and_key() {
    let d = tempfile::tempdir().expect("tempdir");
    let write = |text: &str| {
        let p = d.path().join("c.toml");
        std::fs::write(&p, text).expect("write");
        p
    };
    let run = |p: &Path| {
        let o = granflow(&["campaign", s(p), "--out", s(&d.path().join("o")), "--quiet"]);
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let base = std::fs::read_to_string(quick()).expect("quick");
    let e = run(&write(&base.replace("values = [3.0, 6.0]", "values = [3.0, 0.0]")));
    assert!(e.contains("point p0001") && e.contains("shear.bottom_velocity"), "{e}");
    let e = run(&write(&base.replace("key = \"control.sigma_z\"", "key = \"control.sigma_zz\"")));
    assert!(e.contains("sigma_zz"), "{e}");
    let e = run(&write(
        &base.replace("combine = \"cross\"", "combine = \"cross\"\nstepped = \"control.sigma_z\""),
    ));
    assert!(e.contains("only the plane-shear"), "{e}");
    let e = run(&write(&base.replace("combine = \"cross\"", "combine = \"crossed\"")));
    assert!(e.contains("crossed"), "{e}");
    // Nothing ran: no output folder was made.
    assert!(!d.path().join("o").exists());
}

/// A stepped series: the second point starts from the first's final state (its engine time
/// goes on), and the series ends in a table like any other.
#[test]
fn stepped_points_continue_from_the_previous_state() {
    let d = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(small(d.path()))
        .expect("small")
        .replace("combine = \"cross\"", "combine = \"cross\"\nstepped = \"shear.bottom_velocity\"")
        .replace("values = [984.0, 2000.0]", "values = [984.0]");
    let p = d.path().join("stepped.toml");
    std::fs::write(&p, text).expect("write");
    let out = d.path().join("s");
    let o = granflow(&["campaign", s(&p), "--out", s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |n: &str| -> serde_json::Value {
        serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("points/{n}/summary.json"))).expect("summary"),
        )
        .expect("json")
    };
    let (a, b) = (read("p0000"), read("p0001"));
    let ta = a["simulated_time"].as_f64().expect("time");
    let tb = b["simulated_time"].as_f64().expect("time");
    let sb = b["shearing_time"].as_f64().expect("time");
    // The second point's engine clock goes on from the first's end; its own shearing is shorter
    // than its whole clock by at least the first point's time.
    assert!(tb > ta && tb - sb >= ta - 1e-9, "{ta} {tb} {sb}");
    assert_eq!(b["bottom_velocity"].as_f64(), Some(6.0));
}

/// The stepped case-C series against fresh starts of the same points (docs/campaigns.md,
/// "Stepped velocities"): the void ratio of each stepped point within 3 standard errors of the
/// difference of the fresh start's, with fewer engine steps. About 5 minutes on 2 cores:
/// `cargo test --release -p granflow-cli --test campaign -- --ignored stepped_series_matches_fresh_starts`.
#[test]
#[ignore = "long validation: two campaigns of the 912-sphere case-C cell"]
fn stepped_series_matches_fresh_starts() {
    let d = tempfile::tempdir().expect("tempdir");
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/campaigns");
    let run = |name: &str| -> Vec<serde_json::Value> {
        let out = d.path().join(name);
        let o = granflow(&["campaign", s(&dir.join(format!("{name}.toml"))), "--out", s(&out), "--quiet"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (0..3)
            .map(|i| {
                let t = std::fs::read_to_string(out.join(format!("points/p000{i}/summary.json")))
                    .expect("summary");
                serde_json::from_str(&t).expect("json")
            })
            .collect()
    };
    let stepped = run("stepped-case-C");
    let fresh = run("fresh-case-C");
    let num = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}"));
    for i in 1..3 {
        let (a, b) = (&stepped[i], &fresh[i]);
        let diff = num(a, "void_ratio") - num(b, "void_ratio");
        let err = num(a, "void_ratio_err").hypot(num(b, "void_ratio_err"));
        assert!(
            diff.abs() < 3.0 * err,
            "point {i}: e {} vs {} (±{err})",
            num(a, "void_ratio"),
            num(b, "void_ratio")
        );
        let own = num(a, "steps") - num(&stepped[i - 1], "steps");
        assert!(own < num(b, "steps"), "point {i}: {own} stepped steps against {} fresh", num(b, "steps"));
    }
}
