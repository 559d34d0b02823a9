//! `starnames.dat`: one star a line, `HIP:Name:Alias…` (HIP 0 is Sol), as Celestia's
//! `StarNameDatabase::readNames` reads it. Names go through the same Greek rewrite as every
//! other name (`ALF CMa` → `α CMa`, [`crate::catalog::names`]). A line without a number
//! before its first `:` is an error at its position; the other lines still load.

use crate::catalog::Diags;
use crate::catalog::lexer::Pos;
use crate::catalog::names::split_names;

/// The lines of a names file that parsed: catalog number and names, in file order.
pub(crate) fn read(bytes: &[u8], diags: &mut Diags<'_>) -> Vec<(u32, Vec<String>)> {
    let mut out = Vec::new();
    let mut line_start = 0usize;
    let mut line_no = 1u32;
    while line_start < bytes.len() {
        let end = bytes[line_start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| line_start + i);
        let mut line = &bytes[line_start..end];
        if line.last() == Some(&b'\r') {
            line = &line[..line.len() - 1];
        }
        let pos = |col: usize| Pos {
            offset: line_start + col,
            line: line_no,
            line_start,
        };
        if !line.iter().all(u8::is_ascii_whitespace) {
            match parse_line(line) {
                Ok(entry) => out.push(entry),
                Err((col, message)) => diags.error(pos(col), message),
            }
        }
        line_start = end + 1;
        line_no += 1;
    }
    out
}

fn parse_line(line: &[u8]) -> Result<(u32, Vec<String>), (usize, String)> {
    let text = std::str::from_utf8(line).map_err(|e| {
        (
            e.valid_up_to(),
            "invalid UTF-8 in a star name line; line skipped".to_owned(),
        )
    })?;
    let Some((number, names)) = text.split_once(':') else {
        return Err((
            0,
            "expected `HIP:Name…` (a catalog number, then names separated by `:`); line skipped"
                .to_owned(),
        ));
    };
    let lead = number.len() - number.trim_start().len();
    let n: u32 = number.trim().parse().map_err(|_| {
        (
            lead,
            format!(
                "`{}` is not a catalog number (0 to 4294967295); line skipped",
                number.trim()
            ),
        )
    })?;
    let names = split_names(names);
    if names.is_empty() {
        return Err((
            number.len() + 1,
            format!("no name after the catalog number {n}; line skipped"),
        ));
    }
    Ok((n, names))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn lines_names_and_errors() {
        let text = "0:Sol\r\n32349:Sirius:ALF CMa:9 CMa\n\nx1:Bad\n  12 :Twelve\n5:\nnocolon\n";
        let mut d = Diags::new(text.as_bytes(), Path::new("starnames.dat"));
        let got = read(text.as_bytes(), &mut d);
        assert_eq!(
            got,
            vec![
                (0, vec!["Sol".to_owned()]),
                (
                    32349,
                    vec!["Sirius".to_owned(), "α CMa".to_owned(), "9 CMa".to_owned()]
                ),
                (12, vec!["Twelve".to_owned()]),
            ]
        );
        let msgs: Vec<String> = d.list.iter().map(|x| x.to_string()).collect();
        assert_eq!(msgs.len(), 3, "{msgs:?}");
        assert!(msgs[0].starts_with("starnames.dat:4:1: error: `x1` is not a catalog number"));
        assert!(msgs[1].starts_with("starnames.dat:6:3: error: no name after"));
        assert!(msgs[2].starts_with("starnames.dat:7:1: error: expected `HIP:Name…`"));
    }
}
