//! Object names: splitting `"A:B:C"`, Celestia's Greek-letter rewrite, and the
//! case-insensitive key used by the name index in [`super::Catalog`].
//!
//! Celestia stores every part of a name through `NameDatabase::add`, which applies
//! `ReplaceGreekLetterAbbr` (`src/celutil/greek.cpp`): `OME Cen` becomes `ω Cen` and
//! `XI12 Foo` becomes `ξ¹² Foo`. We do the same at load time so that display names match.

/// The lower-case Greek letters, in alphabet order (α…ω, 24 letters).
const GREEK: [char; 24] = [
    'α', 'β', 'γ', 'δ', 'ε', 'ζ', 'η', 'θ', 'ι', 'κ', 'λ', 'μ', 'ν', 'ξ', 'ο', 'π', 'ρ', 'σ', 'τ',
    'υ', 'φ', 'χ', 'ψ', 'ω',
];

/// Index into [`GREEK`] of a lower-cased canonical abbreviation (`ome`) or Latin name
/// (`omega`), Celestia's `canonicalAbbrevs` and `greekAlphabet` tables. A `match` on the bytes
/// compiles to a few comparisons, which matters because every name of a file goes through it.
fn greek_index(lower: &[u8]) -> Option<usize> {
    Some(match lower {
        b"alf" | b"alpha" => 0,
        b"bet" | b"beta" => 1,
        b"gam" | b"gamma" => 2,
        b"del" | b"delta" => 3,
        b"eps" | b"epsilon" => 4,
        b"zet" | b"zeta" => 5,
        b"eta" => 6,
        b"tet" | b"theta" => 7,
        b"iot" | b"iota" => 8,
        b"kap" | b"kappa" => 9,
        b"lam" | b"lambda" => 10,
        b"mu" => 11,
        b"nu" => 12,
        b"xi" => 13,
        b"omi" | b"omicron" => 14,
        b"pi" => 15,
        b"rho" => 16,
        b"sig" | b"sigma" => 17,
        b"tau" => 18,
        b"ups" | b"upsilon" => 19,
        b"phi" => 20,
        b"chi" => 21,
        b"psi" => 22,
        b"ome" | b"omega" => 23,
        _ => return None,
    })
}
const SUPERSCRIPT_DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];

/// Splits a header string on `:`, skipping empty parts and keeping spaces exactly
/// (`"And  IV"` keeps both spaces, as Celestia's `addName` does), then rewrites Greek letters.
pub fn split_names(raw: &str) -> Vec<String> {
    raw.split(':')
        .filter(|part| !part.is_empty())
        .map(|part| replace_greek_abbr(part).into_owned())
        .collect()
}

/// Celestia's `ReplaceGreekLetterAbbr`: if the first word (up to the first space, without its
/// trailing digits) is a Greek abbreviation (`OME`) or Latin name (`Omega`), compared
/// case-insensitively, and the string starts with `A`–`Z`, it becomes the Greek letter and the
/// digits after it become superscripts. `Del L` → `δ L` (a real false positive), while
/// `delta Lyr` is left alone because it starts in lower case.
pub fn replace_greek_abbr(s: &str) -> std::borrow::Cow<'_, str> {
    match s.as_bytes().first() {
        Some(b'A'..=b'Z') => rewrite_first_word(s),
        _ => std::borrow::Cow::Borrowed(s),
    }
}

/// The same rewrite without the upper-case rule, for text a user types (`ome cen`).
pub fn replace_greek_abbr_any_case(s: &str) -> std::borrow::Cow<'_, str> {
    match s.as_bytes().first() {
        Some(b) if b.is_ascii_alphabetic() => rewrite_first_word(s),
        _ => std::borrow::Cow::Borrowed(s),
    }
}

fn rewrite_first_word(s: &str) -> std::borrow::Cow<'_, str> {
    let word_end = s.find(' ').unwrap_or(s.len());
    let word = &s[..word_end];
    // Celestia's getFirstWordLength: trailing digits of the first word are not part of it.
    let letters_len = word.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    if letters_len == 0 {
        return std::borrow::Cow::Borrowed(s);
    }
    // The longest table entry has 7 letters; anything longer (or non-ASCII) cannot match.
    if letters_len > 7 {
        return std::borrow::Cow::Borrowed(s);
    }
    let mut lower = [0u8; 7];
    for (l, b) in lower.iter_mut().zip(word.bytes()) {
        *l = b.to_ascii_lowercase();
    }
    let Some(i) = greek_index(&lower[..letters_len]) else {
        return std::borrow::Cow::Borrowed(s);
    };
    let mut out = String::with_capacity(s.len() + 8);
    out.push(GREEK[i]);
    let rest = &s[letters_len..];
    let digits = rest.len() - rest.trim_start_matches(|c: char| c.is_ascii_digit()).len();
    for d in rest[..digits].bytes() {
        out.push(SUPERSCRIPT_DIGITS[usize::from(d - b'0')]);
    }
    out.push_str(&rest[digits..]);
    std::borrow::Cow::Owned(out)
}

/// The case-insensitive key of a name: every char lower-cased on its own. Char-wise rather than
/// `str::to_lowercase` so that the key does not depend on context (final sigma).
pub fn fold(name: &str) -> String {
    if name.is_ascii() {
        return name.to_ascii_lowercase();
    }
    name.chars().flat_map(char::to_lowercase).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greek_rewrites_from_the_reference() {
        assert_eq!(replace_greek_abbr("OME Cen"), "ω Cen");
        assert_eq!(replace_greek_abbr("XI Tuc"), "ξ Tuc");
        assert_eq!(replace_greek_abbr("Alpha Persei"), "α Persei");
        assert_eq!(replace_greek_abbr("Sigma Orionis"), "σ Orionis");
        assert_eq!(replace_greek_abbr("Del L"), "δ L");
        assert_eq!(replace_greek_abbr("delta Lyr"), "delta Lyr");
    }

    #[test]
    fn greek_rewrites_from_celestias_unit_test() {
        assert_eq!(replace_greek_abbr("XI"), "ξ");
        assert_eq!(replace_greek_abbr("XI12"), "ξ¹²");
        assert_eq!(replace_greek_abbr("XI Foo"), "ξ Foo");
        assert_eq!(replace_greek_abbr("XI12 Bar"), "ξ¹² Bar");
        assert_eq!(replace_greek_abbr("xi12 Bar"), "xi12 Bar");
        assert_eq!(replace_greek_abbr("xI Foo"), "xI Foo");
        assert_eq!(replace_greek_abbr("Xi Foo"), "ξ Foo");
    }

    #[test]
    fn not_greek() {
        for s in [
            "NGC 104",
            "47 Tuc",
            "",
            "M 31",
            "Omegax Cen",
            "ALF-Cen",
            "12",
            "A",
        ] {
            assert_eq!(replace_greek_abbr(s), s, "{s:?}");
        }
        assert_eq!(replace_greek_abbr("PI1"), "π¹");
    }

    #[test]
    fn any_case_variant_is_for_typed_text() {
        assert_eq!(replace_greek_abbr_any_case("ome cen"), "ω cen");
        assert_eq!(replace_greek_abbr_any_case("47 tuc"), "47 tuc");
    }

    #[test]
    fn split_keeps_spaces_and_skips_empty_parts() {
        assert_eq!(split_names("And  IV"), vec!["And  IV"]);
        assert_eq!(split_names("::A: B ::C:"), vec!["A", " B ", "C"]);
        assert!(split_names(":::").is_empty());
        assert_eq!(
            split_names("47 Tuc:NGC 104:XI Tuc"),
            vec!["47 Tuc", "NGC 104", "ξ Tuc"]
        );
    }

    #[test]
    fn folding_is_case_insensitive_and_unicode_aware() {
        assert_eq!(fold("NGC 224"), "ngc 224");
        assert_eq!(fold("Ω Cen"), fold("ω cen"));
        assert_eq!(fold("ΣΑΣ"), "σασ");
    }
}
