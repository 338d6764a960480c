//! `amc sweep` (issue 21), run in-process on `missions/peg_in_hole.mission` copied into a temporary
//! directory: the summary and the JSON report, shards merged into the report of a single run (byte
//! for byte without the wall time), the shard index from the schedulers' environment, the Slurm
//! array script's hand-off to `amc sweep --shard env` (with a stub, and on a real single-node Slurm),
//! `--trial K` and its bag, and the exit status of the mission's own sweep requirements.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use amc_cli::sweep::resolve_shard;
use amc_cli::{EXIT_FAILURE, EXIT_OK, EXIT_USAGE};
use amc_runtime::sweep::Shard;
use amc_tests::workspace_root;

use crate::cli::amc;

/// The bundled mission in `dir` with its `sweep { … }` section replaced by `section`.
fn mission_in(dir: &Path, name: &str, section: &str) -> PathBuf {
    let text = std::fs::read_to_string(workspace_root().join("missions/peg_in_hole.mission")).unwrap();
    let text = text.replace("sweep { scenario: moderate, trials: 1000 }", section);
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn shards_merge_into_the_report_of_a_single_run_and_requirements_gate_the_exit_status() {
    let dir = tempfile::tempdir().unwrap();
    let mission = mission_in(dir.path(), "peg.mission", "sweep { scenario: moderate, trials: 7, seed: 3 }");
    // One run: the JSON report on stdout, the summary on stderr.
    let (status, whole, err) = amc(&["sweep", s(&mission), "--report", "json", "--no-timing", "-q"]);
    assert_eq!(status, EXIT_OK, "{err}");
    let report: serde_json::Value = serde_json::from_str(&whole).unwrap();
    assert_eq!(report["trials"], 7);
    assert_eq!(report["seed"], 3);
    assert!(report.get("total_ms").is_none(), "--no-timing leaves the wall time out");
    for which in ["compensated", "uncompensated"] {
        let r = &report[which];
        let rate = r["success_rate"].as_f64().unwrap();
        let [low, high] = [r["success_ci95"][0].as_f64().unwrap(), r["success_ci95"][1].as_f64().unwrap()];
        assert!(low <= rate && rate <= high, "{which}: {r}");
        let e = &r["ee_error_m"];
        let p: Vec<f64> = ["p50", "p95", "p99", "max"].iter().map(|k| e[k].as_f64().unwrap()).collect();
        assert!(p.windows(2).all(|w| w[0] <= w[1]) && p[0] > 0.0, "{which}: {e}");
        assert!(r["failures"].is_array() && r["worst"].as_array().unwrap().len() == 5, "{which}: {r}");
        assert!(err.contains(which), "the summary names {which}: {err}");
    }
    assert!(err.contains("Wilson"), "{err}");
    // With timing: `total_ms` is there; `-o` writes the report and the figures.
    let single = dir.path().join("single");
    let (status, timed, _) = amc(&["sweep", s(&mission), "--report", "json", "-q", "-o", s(&single)]);
    assert_eq!(status, EXIT_OK);
    assert!(serde_json::from_str::<serde_json::Value>(&timed).unwrap()["total_ms"].as_f64().unwrap() > 0.0);
    assert_eq!(std::fs::read_to_string(single.join("report.json")).unwrap(), timed);
    for figure in ["sweep_success", "sweep_ee_error_cdf", "sweep_worst_trial_ee_x", "sweep_worst_trial_ee_z"]
    {
        let svg = std::fs::read_to_string(single.join(format!("{figure}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("compensated"), "{figure}");
    }
    let success = std::fs::read_to_string(single.join("sweep_success.svg")).unwrap();
    let rate = 100.0 * report["compensated"]["success_rate"].as_f64().unwrap();
    assert!(success.contains(&format!("compensated {rate:.1} %")), "the bar's label is the report's rate");

    // Three shards, merged: the same bytes; the merge also writes report.json into -o.
    let parts = dir.path().join("parts");
    for i in 0..3 {
        let shard = format!("{i}/3");
        let (status, _, err) = amc(&["sweep", s(&mission), "--shard", &shard, "-o", s(&parts), "-q"]);
        assert_eq!(status, EXIT_OK, "{err}");
    }
    let part = |i: u64| s(&parts.join(format!("part-{i}-of-3.json"))).to_string();
    let (p0, p1, p2) = (part(0), part(1), part(2));
    let merged_dir = dir.path().join("merged");
    let (status, merged, err) =
        amc(&["sweep", "merge", &p2, &p0, &p1, "--report", "json", "--no-timing", "-o", s(&merged_dir)]);
    assert_eq!(status, EXIT_OK, "{err}");
    assert_eq!(merged, whole, "the merged report is the single run's");
    assert_eq!(std::fs::read_to_string(merged_dir.join("report.json")).unwrap(), whole);
    assert!(merged_dir.join("sweep_ee_error_cdf.svg").is_file(), "a merge draws the figures of the records");
    assert!(!merged_dir.join("sweep_worst_trial_ee_x.svg").exists(), "but flies no trial again");
    // A part twice, a part of another sweep, or a missing file are errors.
    let (status, _, err) = amc(&["sweep", "merge", &p0, &p0]);
    assert_eq!(status, EXIT_USAGE, "{err}");
    assert!(err.contains("more than one"), "{err}");
    let other = mission_in(dir.path(), "other.mission", "sweep { scenario: moderate, trials: 7, seed: 4 }");
    let other_parts = dir.path().join("other");
    let (status, _, _) = amc(&["sweep", s(&other), "--shard", "1/3", "-o", s(&other_parts), "-q"]);
    assert_eq!(status, EXIT_OK);
    let (status, _, err) = amc(&["sweep", "merge", &p0, s(&other_parts.join("part-1-of-3.json")), &p2]);
    assert_eq!(status, EXIT_USAGE, "{err}");
    let (status, _, _) = amc(&["sweep", "merge", s(&dir.path().join("nope.json"))]);
    assert_eq!(status, EXIT_USAGE);
    // Bad shards.
    for bad in ["3/3", "1", "a/b"] {
        let (status, _, err) = amc(&["sweep", s(&mission), "--shard", bad, "-o", s(&parts)]);
        assert_eq!(status, EXIT_USAGE, "{bad}: {err}");
    }

    // `--trial K`: that trial alone, as in the sweep, and its bag.
    let worst = report["compensated"]["worst"][0]["trial"].as_u64().unwrap();
    let k = worst.to_string();
    let trial_dir = dir.path().join("trial");
    let (status, out, err) =
        amc(&["sweep", s(&mission), "--trial", &k, "--report", "json", "-o", s(&trial_dir), "-q"]);
    assert_eq!(status, EXIT_OK, "{err}");
    let record: serde_json::Value = serde_json::from_str(&out).unwrap();
    let expected = report["compensated"]["worst"][0]["ee_error_max_m"].as_f64().unwrap();
    assert_eq!(record["record"]["compensated"]["ee_error_max"].as_f64().unwrap(), expected);
    let bag = trial_dir.join(format!("trial-{k}_bag"));
    let metadata = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
    assert!(metadata.contains(&format!("trial-{k}_0.mcap")), "{metadata}");
    assert!(std::fs::metadata(bag.join(format!("trial-{k}_0.mcap"))).unwrap().len() > 10_000);

    // The mission's own requirements: exit 1 when they fail, 0 when they hold.
    let strict = mission_in(
        dir.path(),
        "strict.mission",
        "sweep { scenario: moderate, trials: 3, require { ee_error_p95: 0.1 mm } }",
    );
    let (status, out, err) = amc(&["sweep", s(&strict), "-q"]);
    assert_eq!(status, EXIT_FAILURE, "{out}{err}");
    assert!(err.contains("AMC0419") && err.contains("ee_error_p95"), "{err}");
    let lenient = mission_in(
        dir.path(),
        "lenient.mission",
        "sweep { scenario: moderate, trials: 3, require { ee_error_p95: 1 m } }",
    );
    let (status, out, err) = amc(&["sweep", s(&lenient), "-q"]);
    assert_eq!(status, EXIT_OK, "{out}{err}");
    assert!(out.contains("require ee_error_p95") && out.contains("held"), "{out}");
}

#[test]
fn the_shard_comes_from_the_flag_or_the_schedulers_environment() {
    let env = |vars: &[(&str, &str)]| {
        let map: HashMap<String, String> = vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        move |k: &str| map.get(k).cloned()
    };
    let none = env(&[]);
    assert_eq!(resolve_shard(None, None, &none), Ok(None));
    assert_eq!(resolve_shard(Some("2/5"), None, &none), Ok(Shard::new(2, 5)));
    assert!(resolve_shard(Some("5/5"), None, &none).is_err());
    assert!(resolve_shard(Some("env"), None, &none).is_err(), "env without a scheduler");
    // Slurm job arrays, from 0 or from SLURM_ARRAY_TASK_MIN.
    let slurm = env(&[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "4")]);
    assert_eq!(resolve_shard(Some("env"), None, &slurm), Ok(Shard::new(3, 4)));
    let from_one =
        env(&[("SLURM_ARRAY_TASK_ID", "4"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_ARRAY_TASK_MIN", "1")]);
    assert_eq!(resolve_shard(Some("env"), None, &from_one), Ok(Shard::new(3, 4)));
    // Kubernetes indexed Jobs: the index from JOB_COMPLETION_INDEX, the count from the flag or
    // AMC_SHARD_COUNT.
    let k8s = env(&[("JOB_COMPLETION_INDEX", "1")]);
    assert!(resolve_shard(Some("env"), None, &k8s).is_err(), "no count");
    assert_eq!(resolve_shard(Some("env"), Some(3), &k8s), Ok(Shard::new(1, 3)));
    let k8s = env(&[("JOB_COMPLETION_INDEX", "1"), ("AMC_SHARD_COUNT", "2")]);
    assert_eq!(resolve_shard(Some("env"), None, &k8s), Ok(Shard::new(1, 2)));
    let bad = env(&[("JOB_COMPLETION_INDEX", "x"), ("AMC_SHARD_COUNT", "2")]);
    assert!(resolve_shard(Some("env"), None, &bad).is_err());
}

#[test]
fn the_slurm_array_script_runs_one_shard_per_task_through_amc_sweep_shard_env() {
    // Without Slurm: the script runs under bash with the variables a Slurm array task has, and `AMC` a
    // stub that records the command line and environment it is given (the edge cases a real cluster
    // does not exercise: `--array=1-N`, CPUs per task, outside an array).
    let dir = tempfile::tempdir().unwrap();
    let stub = dir.path().join("amc-stub");
    std::fs::write(
        &stub,
        "#!/bin/sh\nprintf '%s\\n' \"$@\" > \"$STUB_OUT\"\necho \"RAYON=${RAYON_NUM_THREADS:-unset}\" >> \"$STUB_OUT\"\n",
    )
    .unwrap();
    let script = workspace_root().join("scripts/sweep.slurm");
    let run = |vars: &[(&str, &str)], out: &Path| {
        let mut cmd = std::process::Command::new("bash");
        cmd.arg(&script).args(["m.mission", "out", "--trials", "12"]).env("AMC", "sh").env("STUB_OUT", out);
        // `AMC=sh` with the stub as the first argument would shift the arguments: run the stub itself.
        cmd.env("AMC", &stub);
        for var in
            ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_MIN", "SLURM_CPUS_PER_TASK"]
        {
            cmd.env_remove(var);
        }
        for (k, v) in vars {
            cmd.env(k, v);
        }
        cmd.current_dir(dir.path());
        cmd.output().unwrap()
    };
    std::process::Command::new("chmod").arg("+x").arg(&stub).status().unwrap();
    let recorded = dir.path().join("args");
    let out = run(
        &[("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_CPUS_PER_TASK", "2")],
        &recorded,
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let args = std::fs::read_to_string(&recorded).unwrap();
    let lines: Vec<&str> = args.lines().collect();
    assert_eq!(
        lines,
        ["sweep", "m.mission", "--shard", "env", "-o", "out", "--quiet", "--trials", "12", "RAYON=2"]
    );
    assert!(dir.path().join("out").is_dir(), "the script makes the output directory");
    // Outside an array task it refuses to run.
    let refused = dir.path().join("refused");
    let out = run(&[], &refused);
    assert_eq!(out.status.code(), Some(2));
    assert!(!refused.exists());
}

#[test]
fn the_slurm_array_script_runs_a_sharded_sweep_on_a_real_single_node_slurm() {
    // A private Slurm (munge, slurmctld, slurmd from Debian's slurm-wlm, installed by scripts/test) in
    // a network namespace of its own holding only loopback (tests/slurm/with-cluster.sh); `sbatch
    // --array=0-2 --wait scripts/sweep.slurm` runs three array tasks, each an `amc sweep --shard env`
    // of the real `amc` binary, and their parts merge into the report of a single run, byte for byte.
    let dir = tempfile::tempdir().unwrap();
    let mission = mission_in(dir.path(), "peg.mission", "sweep { scenario: moderate, trials: 8, seed: 5 }");
    // Built once, so that the tasks read the compiled trajectory from the cache beside the mission.
    let (status, _, err) = amc(&["build", s(&mission), "--quiet"]);
    assert_eq!(status, EXIT_OK, "{err}");
    let root = workspace_root();
    let cluster = dir.path().join("cluster");
    let out = dir.path().join("parts");
    let run = std::process::Command::new("unshare")
        .arg("-n")
        .arg(root.join("tests/slurm/with-cluster.sh"))
        .arg(&cluster)
        .args(["sbatch", "--wait", "--array=0-2", "--quiet"])
        .arg(format!("--chdir={}", s(dir.path())))
        .arg(root.join("scripts/sweep.slurm"))
        .args([s(&mission), s(&out)])
        .env("AMC", crate::cli::amc_binary())
        .output()
        .expect("run unshare (util-linux)");
    let logs = || {
        let mut text = String::new();
        for entry in std::fs::read_dir(cluster.join("log")).into_iter().flatten().flatten() {
            let body = std::fs::read_to_string(entry.path()).unwrap_or_default();
            let tail: Vec<&str> = body.lines().rev().take(15).collect();
            text += &format!(
                "== {}\n{}\n",
                entry.path().display(),
                tail.into_iter().rev().collect::<Vec<_>>().join("\n")
            );
        }
        text
    };
    assert!(
        run.status.success(),
        "sbatch under a private Slurm failed ({}):\n{}\n{}\n{}",
        run.status,
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr),
        logs()
    );
    // Slurm ran the tasks (their job logs, one per task) and each wrote its part.
    let mut task_logs: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("amc-sweep-") && n.ends_with(".out"))
        .collect();
    task_logs.sort();
    assert_eq!(task_logs.len(), 3, "one job log per array task: {task_logs:?}");
    let parts: Vec<String> =
        (0..3).map(|i| s(&out.join(format!("part-{i}-of-3.json"))).to_string()).collect();
    for part in &parts {
        assert!(Path::new(part).is_file(), "{part} missing; {task_logs:?}\n{}", logs());
    }
    let mut merge = vec!["sweep", "merge"];
    merge.extend(parts.iter().map(String::as_str));
    merge.extend(["--report", "json", "--no-timing"]);
    let (status, merged, err) = amc(&merge);
    assert_eq!(status, EXIT_OK, "{err}");
    let (status, single, err) = amc(&["sweep", s(&mission), "--report", "json", "--no-timing", "-q"]);
    assert_eq!(status, EXIT_OK, "{err}");
    assert_eq!(merged, single, "the merged parts of the Slurm array give the single run's report");
    assert_eq!(serde_json::from_str::<serde_json::Value>(&merged).unwrap()["trials"], 8);
}

#[test]
fn sweep_output_replaces_only_files_amc_wrote_there() {
    // Issue 25.2 for `amc sweep -o`: a user's own report.json (or a figure's name) in DIR survives;
    // amc's own files from an earlier sweep are replaced; `--force` replaces anything.
    let dir = tempfile::tempdir().unwrap();
    let mission = mission_in(dir.path(), "peg.mission", "sweep { scenario: moderate, trials: 2 }");
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("report.json"), "my notes").unwrap();
    let (status, _, err) = amc(&["sweep", s(&mission), "-q", "-o", s(&out)]);
    assert_eq!(status, EXIT_USAGE, "{err}");
    assert!(err.contains("report.json") && err.contains("amc-figures.txt"), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("report.json")).unwrap(), "my notes");
    assert!(!out.join("sweep_success.svg").exists(), "nothing written when refused");
    let (status, _, err) = amc(&["sweep", s(&mission), "-q", "-o", s(&out), "--force"]);
    assert_eq!(status, EXIT_OK, "{err}");
    assert!(std::fs::read_to_string(out.join("report.json")).unwrap().contains("\"trials\": 2"));
    // Now amc's: a second sweep replaces them without --force.
    let (status, _, err) = amc(&["sweep", s(&mission), "-q", "-o", s(&out), "--trials", "3"]);
    assert_eq!(status, EXIT_OK, "{err}");
    assert!(std::fs::read_to_string(out.join("report.json")).unwrap().contains("\"trials\": 3"));
    let manifest = std::fs::read_to_string(out.join("amc-figures.txt")).unwrap();
    assert!(
        manifest.lines().any(|l| l == "report.json") && manifest.lines().any(|l| l == "sweep_success.svg")
    );
}
