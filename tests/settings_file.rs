//! Issue 29: a hand-edited `settings.toml` with one bad value loses that key alone, and a
//! file that is not TOML at all survives, byte for byte, the session that could not read
//! it (load, then the save at exit). These go through `Settings::load` as the window does;
//! the warnings' wording is checked beside the reader (`src/app/settings.rs`).

use std::path::PathBuf;

use nebulon::app::settings::Settings;
use nebulon::view::Method;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "nebulon-settings-file-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

#[test]
fn issue_29_one_bad_key_keeps_the_others_and_the_file() {
    let p = dir("one-bad").join("settings.toml");
    let text = "method = \"exact\"\nstep = \"fast\"\nbudget_ms = 20.0\nfaintest_mag = 9.25\n\n\
                [intensity]\n\"NGC 7009\" = 2.5\n";
    std::fs::write(&p, text).expect("write");
    let s = Settings::load(&p);
    // The keys around the bad one, as written.
    assert_eq!(s.method, Method::Exact);
    assert_eq!(s.budget_ms, 20.0);
    assert_eq!(s.faintest_mag, 9.25);
    assert_eq!(s.intensity.get("NGC 7009"), Some(&2.5));
    // The bad one: its default.
    assert_eq!(s.step, None);
    // Reading did not touch the file.
    assert_eq!(std::fs::read_to_string(&p).expect("read"), text);
    // The session's save keeps what the user wrote (the bad key now holds its default).
    s.save(&p).expect("save");
    assert_eq!(Settings::load(&p), s);
}

#[test]
fn issue_29_a_corrupt_file_is_kept_and_the_app_runs_on_defaults() {
    let d = dir("corrupt");
    let p = d.join("settings.toml");
    let text = "method = \"exact\"\n[intensity\n\"M2-9\" = 3\n";
    std::fs::write(&p, text).expect("write");
    let s = Settings::load(&p);
    assert_eq!(s, Settings::default());
    let aside = d.join("settings.toml.corrupt-1");
    // The session goes on and saves at exit; the user's text is still there, as it was.
    s.save(&p).expect("save");
    assert_eq!(std::fs::read_to_string(&aside).expect("kept"), text);
    assert_eq!(Settings::load(&p), s);
    // A second corrupt file does not replace the first one set aside.
    std::fs::write(&p, b"\xff\xfe not text").expect("write");
    assert_eq!(Settings::load(&p), Settings::default());
    assert_eq!(std::fs::read_to_string(&aside).expect("kept"), text);
    assert_eq!(
        std::fs::read(d.join("settings.toml.corrupt-2")).expect("kept"),
        b"\xff\xfe not text"
    );
    // Only the files named above: no temporary file left by the saves.
    let mut names: Vec<String> = std::fs::read_dir(&d)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["settings.toml.corrupt-1", "settings.toml.corrupt-2"]
    );
}
