//! The house has no circles (issue 29): the top-level rooms of `src/` (the modules `lib.rs`
//! declares) import one another one way only. Read here from the source text, not from the
//! compiler: every `crate::ROOM` path outside comments, in `use` lines and inline, is an
//! edge from the room of the file to ROOM. The checks: no cycle between rooms; every edge
//! points up README's "How it is built" table ("each room imports only rooms above it");
//! nothing above `gpu/` names `wgpu`, and only `app/` names the window (`winit`, `egui`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// One import: the room that imports, the room imported, and where.
#[derive(Clone, Debug)]
struct Edge {
    from: String,
    to: String,
    at: String,
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("src/ is readable").flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The rooms: `mod NAME;` lines of `src/lib.rs`.
fn rooms() -> BTreeSet<String> {
    let lib = std::fs::read_to_string(Path::new(ROOT).join("src/lib.rs")).expect("lib.rs");
    lib.lines()
        .filter_map(|l| {
            let l = l.trim().strip_prefix("pub ").unwrap_or(l.trim());
            l.strip_prefix("mod ")?.strip_suffix(';').map(str::to_owned)
        })
        .collect()
}

/// The room a file of `src/` belongs to (`src/volume/cmod/splat.rs` → `volume`).
fn room_of(file: &Path) -> String {
    let rel = file
        .strip_prefix(Path::new(ROOT).join("src"))
        .expect("below src/");
    let first = rel
        .components()
        .next()
        .expect("a component")
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_owned()
}

/// The code of a line, without its `//` comment (a `//` inside a string is rare enough in
/// this source that it is not worth a lexer; string contents never name `crate::`).
fn code(line: &str) -> &str {
    line.find("//").map_or(line, |i| &line[..i])
}

/// Every room a piece of code names after `crate::`, in plain paths and in grouped
/// `use crate::{a::X, b::{Y, Z}}` lists (the first segment of each item).
fn named_rooms(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("crate::") {
        let preceded = rest[..i]
            .chars()
            .next_back()
            .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$');
        rest = &rest[i + "crate::".len()..];
        if preceded {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            let end = matching_brace(group);
            out.extend(
                top_level_items(&group[..end])
                    .into_iter()
                    .filter_map(|item| {
                        let head: String = item
                            .trim()
                            .chars()
                            .take_while(|c| c.is_alphanumeric() || *c == '_')
                            .collect();
                        (!head.is_empty() && head != "self").then_some(head)
                    }),
            );
        } else {
            let head: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !head.is_empty() {
                out.push(head);
            }
        }
    }
    out
}

fn matching_brace(s: &str) -> usize {
    let mut depth = 0;
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => return i,
            '}' => depth -= 1,
            _ => {}
        }
    }
    s.len()
}

fn top_level_items(s: &str) -> Vec<&str> {
    let (mut depth, mut start, mut out) = (0, 0, Vec::new());
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                out.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&s[start..]);
    out
}

/// Every edge between two different rooms, with the file and line it comes from. A `use`
/// statement over several lines is read as one.
fn edges() -> Vec<Edge> {
    let rooms = rooms();
    let mut files = Vec::new();
    rust_files(&Path::new(ROOT).join("src"), &mut files);
    files.sort();
    let mut out = Vec::new();
    for file in files {
        let from = room_of(&file);
        if !rooms.contains(&from) {
            continue; // main.rs and cli/: the binary, above every room
        }
        let text = std::fs::read_to_string(&file).expect("readable");
        let lines: Vec<&str> = text.lines().collect();
        let mut i = 0;
        while i < lines.len() {
            let first = i;
            let mut stmt = code(lines[i]).to_owned();
            if stmt.trim_start().starts_with("use ") || stmt.trim_start().starts_with("pub use ") {
                while !stmt.contains(';') && i + 1 < lines.len() {
                    i += 1;
                    stmt.push_str(code(lines[i]));
                }
            }
            for to in named_rooms(&stmt) {
                if to != from && rooms.contains(&to) {
                    let rel = file.strip_prefix(ROOT).expect("inside").display();
                    out.push(Edge {
                        from: from.clone(),
                        to,
                        at: format!("{rel}:{}", first + 1),
                    });
                }
            }
            i += 1;
        }
    }
    out
}

/// A cycle in the room graph, as the edges that make it, if there is one.
fn find_cycle(edges: &[Edge]) -> Option<Vec<Edge>> {
    let mut next: BTreeMap<&str, Vec<&Edge>> = BTreeMap::new();
    for e in edges {
        next.entry(e.from.as_str()).or_default().push(e);
    }
    // Depth-first, with the path of edges from the start; 1 = on the path, 2 = done.
    fn visit<'a>(
        room: &'a str,
        next: &BTreeMap<&'a str, Vec<&'a Edge>>,
        state: &mut BTreeMap<&'a str, u8>,
        path: &mut Vec<&'a Edge>,
    ) -> Option<Vec<Edge>> {
        state.insert(room, 1);
        for e in next.get(room).into_iter().flatten() {
            match state.get(e.to.as_str()) {
                Some(1) => {
                    let start = path.iter().position(|p| p.from == e.to).unwrap_or(0);
                    let mut cycle: Vec<Edge> = path[start..].iter().map(|&p| p.clone()).collect();
                    cycle.push((*e).clone());
                    return Some(cycle);
                }
                Some(_) => {}
                None => {
                    path.push(e);
                    if let Some(c) = visit(&e.to, next, state, path) {
                        return Some(c);
                    }
                    path.pop();
                }
            }
        }
        state.insert(room, 2);
        None
    }
    let mut state = BTreeMap::new();
    let starts: Vec<&str> = next.keys().copied().collect();
    for room in starts {
        if !state.contains_key(room)
            && let Some(c) = visit(room, &next, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

fn describe(edges: &[Edge]) -> String {
    edges
        .iter()
        .map(|e| format!("  {} → {} ({})", e.from, e.to, e.at))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The rooms in the order of README's "How it is built" table: a room's rank is the row
/// it is named in (`src/NAME/` or `src/NAME.rs` in the folder column); rooms named in one
/// row share it.
fn readme_ranks() -> BTreeMap<String, usize> {
    let readme = std::fs::read_to_string(Path::new(ROOT).join("README.md")).expect("README");
    let section = readme
        .split("## How it is built")
        .nth(1)
        .expect("README has a \"How it is built\" section");
    let mut ranks = BTreeMap::new();
    let rows = section
        .lines()
        .skip_while(|l| !l.starts_with("| layer |"))
        .skip(2)
        .take_while(|l| l.starts_with('|'));
    for (rank, row) in rows.enumerate() {
        let folder = row.split('|').nth(2).unwrap_or("");
        for part in folder.split('`').skip(1).step_by(2) {
            if let Some(rest) = part.strip_prefix("src/") {
                let name = rest.split('/').next().unwrap_or("").trim_end_matches(".rs");
                ranks.entry(name.to_owned()).or_insert(rank);
            }
        }
    }
    ranks
}

#[test]
fn issue_29_the_reader_sees_plain_grouped_and_inline_paths() {
    assert_eq!(
        named_rooms("use crate::view::{Camera, Intensity};"),
        ["view"]
    );
    assert_eq!(
        named_rooms("use crate::{catalog::Catalog, view::{self, Camera}, self as me};"),
        ["catalog", "view"]
    );
    assert_eq!(
        named_rooms("let d = crate::cache::cache_dir().join(x); $crate::no; my_crate::no"),
        ["cache"]
    );
    assert_eq!(code("use crate::a; // crate::b"), "use crate::a; ");
    let e = |from: &str, to: &str| Edge {
        from: from.into(),
        to: to.into(),
        at: String::new(),
    };
    let cycle = find_cycle(&[e("a", "b"), e("b", "c"), e("c", "a"), e("c", "d")]);
    assert_eq!(cycle.map(|c| c.len()), Some(3));
    assert!(find_cycle(&[e("a", "b"), e("b", "c"), e("a", "c")]).is_none());
}

#[test]
fn issue_29_no_two_rooms_import_each_other_even_through_others() {
    let edges = edges();
    assert!(edges.len() > 20, "the reader found {} edges", edges.len());
    if let Some(cycle) = find_cycle(&edges) {
        panic!(
            "the rooms of src/ import in a circle; move what closes it to the lower room:\n{}",
            describe(&cycle)
        );
    }
}

#[test]
fn issue_29_every_room_imports_only_rooms_above_it_in_the_readme_table() {
    let ranks = readme_ranks();
    let missing: Vec<String> = rooms()
        .into_iter()
        .filter(|r| !ranks.contains_key(r))
        .collect();
    assert!(
        missing.is_empty(),
        "rooms missing from README's \"How it is built\" table: {missing:?}"
    );
    let upward: Vec<Edge> = edges()
        .into_iter()
        .filter(|e| ranks[&e.to] > ranks[&e.from])
        .collect();
    assert!(
        upward.is_empty(),
        "imports of rooms below the importer in README's table:\n{}",
        describe(&upward)
    );
}

#[test]
fn issue_29_only_the_device_rooms_name_wgpu_and_only_app_the_window() {
    let ranks = readme_ranks();
    let gpu = ranks["gpu"];
    let mut files = Vec::new();
    rust_files(&Path::new(ROOT).join("src"), &mut files);
    let mut wrong = Vec::new();
    for file in files {
        let room = room_of(&file);
        let Some(&rank) = ranks.get(&room) else {
            continue;
        };
        let text = std::fs::read_to_string(&file).expect("readable");
        for (n, line) in text.lines().enumerate() {
            let c = code(line);
            let at = format!(
                "{}:{}",
                file.strip_prefix(ROOT).expect("inside").display(),
                n + 1
            );
            if rank < gpu && c.contains("wgpu") {
                wrong.push(format!("{at}: wgpu above gpu/"));
            }
            if room != "app" && (c.contains("winit") || c.contains("egui")) {
                wrong.push(format!("{at}: the window outside app/"));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}
