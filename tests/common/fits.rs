//! FITS files written by hand for the tests, card by card from the standard (Pence et al.
//! 2010): 80-character cards, 2880-byte blocks padded with spaces (headers) or zeros
//! (data), big-endian data. Independent of `nebulon::imagery::fits`.

/// One 80-character header card.
pub fn card(key: &str, value: &str) -> String {
    let c = if value.is_empty() {
        format!("{key:<8}")
    } else {
        format!("{key:<8}= {value:>20}")
    };
    format!("{c:<80}")
}

/// A header of `cards` (END added), padded with spaces to whole 2880-byte blocks.
pub fn header(cards: &[(&str, String)]) -> Vec<u8> {
    let mut s: String = cards.iter().map(|(k, v)| card(k, v)).collect();
    s.push_str(&card("END", ""));
    while !s.len().is_multiple_of(2880) {
        s.push(' ');
    }
    s.into_bytes()
}

/// Data padded with zeros to whole blocks.
pub fn padded(mut data: Vec<u8>) -> Vec<u8> {
    while !data.len().is_multiple_of(2880) {
        data.push(0);
    }
    data
}

pub fn primary(
    bitpix: i32,
    axes: &[usize],
    extra: &[(&'static str, String)],
) -> Vec<(&'static str, String)> {
    let mut cards = vec![
        ("SIMPLE", "T".to_owned()),
        ("BITPIX", bitpix.to_string()),
        ("NAXIS", axes.len().to_string()),
    ];
    let names = ["NAXIS1", "NAXIS2", "NAXIS3"];
    for (i, n) in axes.iter().enumerate() {
        cards.push((names[i], n.to_string()));
    }
    cards.extend(extra.iter().cloned());
    cards
}

/// A FITS file of `planes` float planes (`BITPIX -32`), `data[c][row][col]` with row 0 the
/// picture's *top* (written bottom row first, as FITS wants), plus `extra` cards.
pub fn float_image(
    width: usize,
    height: usize,
    planes: &[Vec<f32>],
    extra: &[(&'static str, String)],
) -> Vec<u8> {
    let mut axes = vec![width, height];
    if planes.len() > 1 {
        axes.push(planes.len());
    }
    let mut data = Vec::with_capacity(4 * width * height * planes.len());
    for p in planes {
        for j in 0..height {
            let row = height - 1 - j;
            for i in 0..width {
                data.extend(p[row * width + i].to_be_bytes());
            }
        }
    }
    [header(&primary(-32, &axes, extra)), padded(data)].concat()
}
