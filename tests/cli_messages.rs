//! Issue 11: messages a user can trust, through the built `nebulon` on small catalogs
//! written here. A closed pipe ends a tool quietly; a Mesh that is not a volume, or is
//! missing, is a located warning; objects written without a type keyword are each reported
//! with the Celestia form; a mistake repeated on every object prints a few lines and a count.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Output, Stdio};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nebulon-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// `nebulon` run in the test's folder `cwd`, with its cache there too.
fn nebulon(cwd: &Path) -> Command {
    let mut c = common::nebulon_with_cache(&cwd.join("cache"));
    c.env("RUST_LOG", "warn");
    c
}

fn run(args: &[&str], cwd: &Path) -> Output {
    nebulon(cwd)
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("run nebulon")
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

/// 150 objects, each with a catalog number before its type keyword (a machine-written
/// catalog does this): 150 errors of one kind, every object still loaded.
fn numbered_catalog(dir: &Path) -> PathBuf {
    let text: String = (0..150)
        .map(|i| {
            format!(
                "{} Galaxy \"G{i}\" {{ Type \"Sb\" Distance 1000 }}\n",
                100 + i
            )
        })
        .collect();
    let path = dir.join("numbered.dsc");
    std::fs::write(&path, text).expect("write");
    path
}

/// Exit 0, or ended by SIGPIPE (141 in a shell): what a command-line tool does when the
/// reader of its output goes away. Never a panic (101).
fn ended_quietly(status: ExitStatus) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt as _;
        if status.signal() == Some(13) {
            return true;
        }
    }
    status.code() == Some(0)
}

/// Runs `nebulon ARGS` with `which` (stdout or stderr) a pipe whose reading end is closed
/// before it starts, so every write to it meets a closed pipe; returns the other stream.
fn with_closed(which: &str, args: &[&str], cwd: &Path) -> (ExitStatus, String) {
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    let mut cmd = nebulon(cwd);
    cmd.args(args).current_dir(cwd);
    if which == "stdout" {
        cmd.stdout(writer).stderr(Stdio::piped());
    } else {
        cmd.stderr(writer).stdout(Stdio::piped());
    }
    let out = cmd.output().expect("run nebulon");
    let kept = if which == "stdout" {
        out.stderr
    } else {
        out.stdout
    };
    (out.status, String::from_utf8_lossy(&kept).into_owned())
}

#[test]
fn issue_11_a_closed_pipe_ends_the_tools_quietly() {
    let dir = temp_dir("pipe");
    let catalog = numbered_catalog(&dir);
    let c = catalog.to_str().expect("utf-8 path");
    // `nebulon catalog check FILE 2>&1 | head -1`: errors on stderr, the reader gone.
    let (status, _) = with_closed("stderr", &["catalog", "check", c], &dir);
    assert!(ended_quietly(status), "check, stderr closed: {status}");
    // The JSON document to a closed stdout.
    let (status, stderr) = with_closed("stdout", &["catalog", "check", "--json", c], &dir);
    assert!(
        ended_quietly(status),
        "check --json, stdout closed: {status}: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Log output (the catalog's warnings) and the answer, to a closed stderr.
    let (status, _) = with_closed("stderr", &["catalog", "find", "G7", "--catalog", c], &dir);
    assert!(ended_quietly(status), "find, stderr closed: {status}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_11_a_mesh_that_is_not_a_volume_or_is_missing_is_a_located_warning() {
    let dir = temp_dir("mesh");
    std::fs::create_dir_all(dir.join("models")).expect("mkdir");
    // A 3D Studio model: Celestia draws it, Nebulon has no volume for it. (A `.cmod` sprite
    // model would become a volume: issue 15.)
    std::fs::write(dir.join("models/disk.3ds"), b"MM").expect("write");
    let catalog = dir.join("addon.dsc");
    std::fs::write(
        &catalog,
        "Nebula \"Model Nebula\"\n{\n  Mesh \"disk.3ds\"\n  Distance 100\n}\n\
         Nebula \"Lost Nebula\" { Mesh   \"gone.vol\" Distance 120 }\n",
    )
    .expect("write");
    let c = catalog.to_str().expect("utf-8 path");
    let out = run(&["catalog", "check", "--json", c], &dir);
    assert_eq!(out.status.code(), Some(0), "warnings only");
    let doc = json(&out);
    let warnings = doc["files"][0]["warnings"].as_array().expect("warnings");
    let found: Vec<(u64, u64, String)> = warnings
        .iter()
        .map(|w| {
            (
                w["line"].as_u64().expect("line"),
                w["col"].as_u64().expect("col"),
                w["message"].as_str().expect("message").to_owned(),
            )
        })
        .collect();
    assert_eq!(found.len(), 2, "{found:?}");
    // Line 3, column 8: two spaces, `Mesh`, a space, then the quote.
    assert_eq!((found[0].0, found[0].1), (3, 8), "{found:?}");
    assert!(
        found[0]
            .2
            .contains("\"disk.3ds\" is not a volume (.3ds): drawn as a point"),
        "{found:?}"
    );
    // Line 6 after `Nebula "Lost Nebula" { Mesh   `: column 31.
    assert_eq!((found[1].0, found[1].1), (6, 31), "{found:?}");
    assert!(
        found[1].2.ends_with(&format!(
            "volume file not found: {}",
            dir.join("gone.vol").display()
        )),
        "{found:?}"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "{c}:3:8: warning: Mesh \"disk.3ds\" is not a volume"
        )),
        "{stderr}"
    );
    assert!(stderr.contains("0 errors, 2 warnings"), "{stderr}");

    // `find` loads the universe and logs each warning once.
    let out = run(&["catalog", "find", "Model Nebula", "--catalog", c], &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert_eq!(
        stderr.matches("is not a volume (.3ds)").count(),
        1,
        "{stderr}"
    );
    assert_eq!(
        stderr.matches("volume file not found").count(),
        1,
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_11_objects_without_a_type_keyword_are_each_reported_and_recovered_by_their_type() {
    let dir = temp_dir("untyped");
    let catalog = dir.join("untyped.dsc");
    std::fs::write(
        &catalog,
        "# written without type keywords\n\
         \"Andromeda Galaxy\"\n{\n  Type \"Galaxy\"\n  RA 0.712\n  Dec 41.27\n  Distance 2.5e6\n}\n\
         \"Orion Nebula\" { Type \"Nebula\" Distance 1344 Radius 12 }\n\
         \"M 33\" { Type \"SBc\" Distance 3e6 }\n\
         \"Unknown\" { Radius 2 }\n\
         Galaxy \"Typed\" { Type \"Sb\" }\n",
    )
    .expect("write");
    let c = catalog.to_str().expect("utf-8 path");
    let out = run(&["catalog", "check", "--json", c], &dir);
    assert_eq!(out.status.code(), Some(1), "they stay errors");
    let doc = json(&out);
    let file = &doc["files"][0];
    let errors: Vec<(u64, String)> = file["errors"]
        .as_array()
        .expect("errors")
        .iter()
        .map(|e| {
            (
                e["line"].as_u64().expect("line"),
                e["message"].as_str().expect("message").to_owned(),
            )
        })
        .collect();
    let lines: Vec<u64> = errors.iter().map(|e| e.0).collect();
    assert_eq!(lines, [2, 9, 10, 11], "one error per object: {errors:?}");
    assert!(
        errors[0]
            .1
            .contains("Celestia writes `Galaxy \"Andromeda Galaxy\" {`: loaded as a Galaxy"),
        "{errors:?}"
    );
    assert!(
        errors[1]
            .1
            .contains("`Nebula \"Orion Nebula\" {`: loaded as a Nebula"),
        "{errors:?}"
    );
    assert!(
        errors[2].1.contains("`Galaxy \"M 33\" {`") && errors[2].1.contains("dropped"),
        "{errors:?}"
    );
    assert!(errors[3].1.contains("dropped"), "{errors:?}");
    // Recovered: Andromeda and Orion; the typed one after them loads as always.
    assert_eq!(file["objects"]["Galaxy"], 2, "{file}");
    assert_eq!(file["objects"]["Nebula"], 1, "{file}");
    assert_eq!(doc["total"], 3);
    let out = run(
        &[
            "catalog",
            "find",
            "andromeda galaxy",
            "--catalog",
            c,
            "--json",
        ],
        &dir,
    );
    let found = json(&out);
    assert_eq!(found["type"], "Galaxy", "{found}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_11_a_mistake_on_every_object_prints_a_few_lines_and_a_count() {
    let dir = temp_dir("repeats");
    let catalog = numbered_catalog(&dir);
    let c = catalog.to_str().expect("utf-8 path");
    let out = run(&["catalog", "check", "--json", c], &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.lines().count() <= 20,
        "{} lines:\n{stderr}",
        stderr.lines().count()
    );
    assert!(
        stderr.contains(
            "… and 145 more errors: expected an object type (Galaxy, Globular, Nebula or OpenCluster), found the number"
        ),
        "{stderr}"
    );
    assert!(stderr.contains(&format!("{c}:1:1: error: expected an object type")));
    // The JSON keeps every one, and every object still loads.
    let doc = json(&out);
    assert_eq!(
        doc["files"][0]["errors"].as_array().expect("errors").len(),
        150
    );
    assert_eq!(doc["total"], 150);
    // The same for the commands that load a universe.
    let out = run(&["catalog", "find", "G149", "--catalog", c], &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.lines().count() <= 20, "{stderr}");
    assert!(stderr.contains("… and 145 more errors"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
