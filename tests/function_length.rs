//! No function of `src/`, `tests/` or `benches/` is longer than 150 lines, counting its
//! comments and blank lines, from the line of its `fn` to its closing brace (issue 29).
//! clippy's `too_many_lines` counts without comments; this counts what a reader scrolls.
//! The scanner here skips braces inside comments, strings, raw strings and characters.

use std::path::{Path, PathBuf};

const MAX_LINES: usize = 150;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// One significant character of code and the line (0-based) it is on.
#[derive(Clone, Copy)]
struct Tok {
    c: char,
    line: usize,
}

/// The code of `text` as characters with their lines, without comments and the contents of
/// string, raw string and character literals (a literal leaves one `"` behind).
fn code_chars(text: &str) -> Vec<Tok> {
    let s: Vec<char> = text.chars().collect();
    let (mut out, mut line, mut i) = (Vec::new(), 0, 0);
    let at = |i: usize| s.get(i).copied().unwrap_or('\0');
    while i < s.len() {
        let c = s[i];
        if c == '\n' {
            out.push(Tok { c, line });
            line += 1;
            i += 1;
        } else if c == '/' && at(i + 1) == '/' {
            while i < s.len() && s[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && at(i + 1) == '*' {
            let mut depth = 0;
            loop {
                if i >= s.len() {
                    break;
                }
                if s[i] == '/' && at(i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if s[i] == '*' && at(i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    line += usize::from(s[i] == '\n');
                    i += 1;
                }
            }
        } else if c == 'r'
            && (at(i + 1) == '"' || at(i + 1) == '#')
            && (!at(i.wrapping_sub(1)).is_alphanumeric()
                || (at(i.wrapping_sub(1)) == 'b' && !at(i.wrapping_sub(2)).is_alphanumeric()))
            && {
                let mut j = i + 1;
                while at(j) == '#' {
                    j += 1;
                }
                at(j) == '"'
            }
        {
            // r"…", r#"…"#: ends at a quote followed by as many hashes.
            let mut j = i + 1;
            let mut hashes = 0;
            while at(j) == '#' {
                hashes += 1;
                j += 1;
            }
            j += 1;
            while j < s.len() {
                if s[j] == '"' && (1..=hashes).all(|h| at(j + h) == '#') {
                    j += 1 + hashes;
                    break;
                }
                line += usize::from(s[j] == '\n');
                j += 1;
            }
            out.push(Tok { c: '"', line });
            i = j;
        } else if c == '"' {
            let mut j = i + 1;
            while j < s.len() && s[j] != '"' {
                if s[j] == '\\' {
                    j += 1;
                }
                line += usize::from(at(j) == '\n');
                j += 1;
            }
            out.push(Tok { c: '"', line });
            i = j + 1;
        } else if c == '\'' && (at(i + 2) == '\'' || (at(i + 1) == '\\' && at(i + 3) == '\'')) {
            // '{', '\n'; a lifetime ('a) has no closing quote there.
            i += if at(i + 1) == '\\' { 4 } else { 3 };
        } else if c == '\'' && at(i + 1) == '\\' {
            // '\u{…}', '\x7f'
            let mut j = i + 2;
            while j < s.len() && s[j] != '\'' {
                j += 1;
            }
            i = j + 1;
        } else {
            out.push(Tok { c, line });
            i += 1;
        }
    }
    out
}

/// Every function with a body: (name, first line, last line), 1-based.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let toks = code_chars(text);
    let mut out = Vec::new();
    for k in 0..toks.len() {
        let word_start = k == 0 || !(toks[k - 1].c.is_alphanumeric() || toks[k - 1].c == '_');
        let is_fn = word_start
            && toks[k].c == 'f'
            && toks.get(k + 1).is_some_and(|t| t.c == 'n')
            && toks.get(k + 2).is_some_and(|t| t.c.is_whitespace());
        if !is_fn {
            continue;
        }
        let name: String = toks[k + 2..]
            .iter()
            .map(|t| t.c)
            .skip_while(|c| c.is_whitespace())
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue; // `fn(…)` pointer types
        }
        // The body opens at the first `{` outside parentheses and brackets (`[u8; N]`),
        // unless a `;` comes first (a declaration).
        let mut depth = 0i32;
        let mut open = None;
        for (j, t) in toks.iter().enumerate().skip(k + 2) {
            match t.c {
                '(' | '[' => depth += 1,
                ')' | ']' => depth -= 1,
                ';' if depth == 0 => break,
                '{' if depth == 0 => {
                    open = Some(j);
                    break;
                }
                _ => {}
            }
        }
        let Some(open) = open else { continue };
        let mut braces = 0;
        for t in &toks[open..] {
            match t.c {
                '{' => braces += 1,
                '}' => {
                    braces -= 1;
                    if braces == 0 {
                        out.push((name.clone(), toks[k].line + 1, t.line + 1));
                        break;
                    }
                }
                _ => {}
            }
        }
    }
    out
}

#[test]
fn issue_29_the_scanner_counts_what_it_should() {
    let text = "fn a() {\n    // {\n    let s = \"}\";\n    let r = r#\"}\"#;\n    let c = '}';\n    let x: Vec<fn(u8)> = vec![];\n}\n\nfn b<'a>(x: &'a str) -> &'a str {\n    /* } */ let _ = br#\"}\"#; x\n}\ntrait T { fn c(&self); }\nfn d() -> [u8; 2] {\n    [0; 2]\n}\n";
    assert_eq!(
        functions(text),
        [
            ("a".to_owned(), 1, 7),
            ("b".to_owned(), 9, 11),
            ("d".to_owned(), 13, 15)
        ]
    );
}

#[test]
fn issue_29_no_function_is_longer_than_150_lines() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["src", "tests", "benches"] {
        rust_files(&root.join(dir), &mut files);
    }
    files.sort();
    assert!(files.len() > 50, "found {} files", files.len());
    let mut long = Vec::new();
    let mut counted = 0;
    for file in files {
        let text = std::fs::read_to_string(&file).expect("readable");
        for (name, first, last) in functions(&text) {
            counted += 1;
            let lines = last - first + 1;
            if lines > MAX_LINES {
                let rel = file.strip_prefix(root).expect("inside").display();
                long.push(format!("{rel}:{first}: fn {name} is {lines} lines"));
            }
        }
    }
    assert!(counted > 1000, "counted {counted} functions");
    assert!(
        long.is_empty(),
        "functions over {MAX_LINES} lines (split them):\n{}",
        long.join("\n")
    );
}
