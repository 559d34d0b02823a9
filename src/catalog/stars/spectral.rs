//! Spectral types as Celestia keeps them (`src/celengine/stellarclass.cpp`, `star.cpp`):
//! star type, spectral class, subclass and luminosity class; the forgiving parser of
//! `SpectralType` strings, the 16-bit packing of `stars.dat` version 0x0100, and the
//! temperature estimate of Celestia's `StarDetails` tables (Lang, *Astrophysical Data:
//! Planets and Stars*), which is the colour key for drawing.

use std::fmt;

/// Neutron star, black hole, white dwarf or an ordinary star.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum StarType {
    Normal,
    WhiteDwarf,
    NeutronStar,
    BlackHole,
}

/// Celestia's `SpectralClass`, in its (0x0200) order.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SpectralClass {
    O,
    B,
    A,
    F,
    G,
    K,
    M,
    R,
    S,
    N,
    WC,
    WN,
    WO,
    Unknown,
    L,
    T,
    Y,
    C,
    DA,
    DB,
    DC,
    DO,
    DQ,
    DZ,
    D,
    DX,
}

/// The white dwarf classes, in Celestia's order (`FirstWDClass` onwards).
const WD_CLASSES: [SpectralClass; 8] = [
    SpectralClass::DA,
    SpectralClass::DB,
    SpectralClass::DC,
    SpectralClass::DO,
    SpectralClass::DQ,
    SpectralClass::DZ,
    SpectralClass::D,
    SpectralClass::DX,
];

/// The classes of version 0x0100's 4-bit field, by value (no WO, no Y: both became later).
const V1_CLASSES: [SpectralClass; 16] = [
    SpectralClass::O,
    SpectralClass::B,
    SpectralClass::A,
    SpectralClass::F,
    SpectralClass::G,
    SpectralClass::K,
    SpectralClass::M,
    SpectralClass::R,
    SpectralClass::S,
    SpectralClass::N,
    SpectralClass::WC,
    SpectralClass::WN,
    SpectralClass::Unknown,
    SpectralClass::L,
    SpectralClass::T,
    SpectralClass::C,
];

/// Celestia's `LuminosityClass`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum LuminosityClass {
    Ia0,
    Ia,
    Ib,
    II,
    III,
    IV,
    V,
    VI,
    Unknown,
}

const LUM_CLASSES: [LuminosityClass; 9] = [
    LuminosityClass::Ia0,
    LuminosityClass::Ia,
    LuminosityClass::Ib,
    LuminosityClass::II,
    LuminosityClass::III,
    LuminosityClass::IV,
    LuminosityClass::V,
    LuminosityClass::VI,
    LuminosityClass::Unknown,
];

/// A star's spectral type. `subclass` is 0–9, or [`SpectralType::SUBCLASS_UNKNOWN`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct SpectralType {
    pub star_type: StarType,
    pub class: SpectralClass,
    pub subclass: u8,
    pub luminosity: LuminosityClass,
}

impl Default for SpectralType {
    fn default() -> Self {
        Self::UNKNOWN
    }
}

impl SpectralType {
    pub const SUBCLASS_UNKNOWN: u8 = 10;

    /// Celestia's default `StellarClass()`: a normal star of unknown class.
    pub const UNKNOWN: Self = Self {
        star_type: StarType::Normal,
        class: SpectralClass::Unknown,
        subclass: Self::SUBCLASS_UNKNOWN,
        luminosity: LuminosityClass::Unknown,
    };

    /// Celestia's `StellarClass::parse`: a state machine that never fails, returning unknown
    /// for whatever fields it cannot find and ignoring anything after them (Hipparcos
    /// spectral types are irregular).
    pub fn parse(text: &str) -> Self {
        let b = text.as_bytes();
        let at = |i: usize| b.get(i).copied().unwrap_or(0);
        let mut st = Self::UNKNOWN;
        let mut i = 0;
        match at(0) {
            b'Q' => {
                st.star_type = StarType::NeutronStar;
                return st;
            }
            b'X' => {
                st.star_type = StarType::BlackHole;
                return st;
            }
            b'D' => return Self::parse_white_dwarf(b),
            b's' => {
                if at(1) != b'd' {
                    return st;
                }
                st.luminosity = LuminosityClass::VI;
                i = 2;
            }
            b'?' => return st,
            _ => {}
        }
        // NormalStarClass
        use SpectralClass as C;
        let class = match at(i) {
            b'W' => {
                i += 1;
                match at(i) {
                    b'C' => {
                        i += 1;
                        C::WC
                    }
                    b'N' => {
                        i += 1;
                        C::WN
                    }
                    b'O' => {
                        i += 1;
                        C::WO
                    }
                    _ => C::WC,
                }
            }
            c => {
                i += 1;
                match c {
                    b'O' => C::O,
                    b'B' => C::B,
                    b'A' => C::A,
                    b'F' => C::F,
                    b'G' => C::G,
                    b'K' => C::K,
                    b'M' => C::M,
                    b'R' => C::R,
                    b'S' => C::S,
                    b'N' => C::N,
                    b'L' => C::L,
                    b'T' => C::T,
                    b'Y' => C::Y,
                    b'C' => C::C,
                    _ => return st,
                }
            }
        };
        st.class = class;
        // Subclass, with an optional decimal that is skipped ("M5.5").
        if at(i).is_ascii_digit() {
            st.subclass = at(i) - b'0';
            i += 1;
            if at(i) == b'.' {
                i += 1;
                if !at(i).is_ascii_digit() {
                    return st;
                }
                i += 1;
            }
        }
        // LumClassBegin: spaces are skipped.
        while at(i) == b' ' {
            i += 1;
        }
        let lum = match (at(i), at(i + 1), at(i + 2)) {
            (b'I', b'I', b'I') => Some(LuminosityClass::III),
            (b'I', b'I', _) => Some(LuminosityClass::II),
            (b'I', b'V', _) => Some(LuminosityClass::IV),
            (b'I', b'a', b'0') => Some(LuminosityClass::Ia0),
            (b'I', b'a', b'-') => Some(if at(i + 3) == b'0' {
                LuminosityClass::Ia0
            } else {
                LuminosityClass::Ia
            }),
            (b'I', b'a', _) => Some(LuminosityClass::Ia),
            (b'I', b'-', b'a') => Some(if at(i + 3) == b'0' {
                LuminosityClass::Ia0
            } else {
                LuminosityClass::Ia
            }),
            (b'I', _, _) => Some(LuminosityClass::Ib),
            (b'V', b'I', _) => Some(LuminosityClass::VI),
            (b'V', _, _) => Some(LuminosityClass::V),
            _ => None,
        };
        if let Some(l) = lum {
            st.luminosity = l;
        }
        st
    }

    fn parse_white_dwarf(b: &[u8]) -> Self {
        let at = |i: usize| b.get(i).copied().unwrap_or(0);
        use SpectralClass as C;
        let mut i = 1;
        let class = match at(i) {
            b'A' => C::DA,
            b'B' => C::DB,
            b'C' => C::DC,
            b'O' => C::DO,
            b'Q' => C::DQ,
            b'X' => C::DX,
            b'Z' => C::DZ,
            _ => C::D,
        };
        if class != C::D {
            i += 1;
        }
        while matches!(
            at(i),
            b'A' | b'B' | b'C' | b'O' | b'Q' | b'Z' | b'X' | b'V' | b'P' | b'H' | b'E'
        ) {
            i += 1;
        }
        let subclass = if at(i).is_ascii_digit() {
            at(i) - b'0'
        } else {
            Self::SUBCLASS_UNKNOWN
        };
        Self {
            star_type: StarType::WhiteDwarf,
            class,
            subclass,
            luminosity: LuminosityClass::Unknown,
        }
    }

    /// The 16 bits of `stars.dat` version 0x0100: star type in bits 12–15, class in 8–11,
    /// subclass in 4–7, luminosity class in 0–3. Version 0x0100 has no WO and no Y class:
    /// they are written as unknown and as T (the nearest class it has).
    pub fn pack_v1(self) -> u16 {
        let (kind, class, lum) = match self.star_type {
            StarType::Normal => {
                let class = match self.class {
                    SpectralClass::WO => SpectralClass::Unknown,
                    SpectralClass::Y => SpectralClass::T,
                    c if WD_CLASSES.contains(&c) => SpectralClass::Unknown,
                    c => c,
                };
                let v = V1_CLASSES.iter().position(|&c| c == class).unwrap_or(12);
                (0u16, v as u16, self.luminosity as u16)
            }
            StarType::WhiteDwarf => {
                let v = WD_CLASSES
                    .iter()
                    .position(|&c| c == self.class)
                    .unwrap_or(6);
                (1, v as u16, LuminosityClass::Unknown as u16)
            }
            StarType::NeutronStar => (2, 0, 0),
            StarType::BlackHole => (3, 0, 0),
        };
        let sub = u16::from(self.subclass.min(Self::SUBCLASS_UNKNOWN));
        (kind << 12) | (class << 8) | (sub << 4) | lum
    }

    /// Celestia's `unpackV1`; None for a star type above 3 or a white dwarf class above 7.
    pub fn unpack_v1(bits: u16) -> Option<Self> {
        let field = usize::from((bits >> 8) & 0xf);
        let subclass = ((bits >> 4) & 0xf) as u8;
        match bits >> 12 {
            0 => Some(Self {
                star_type: StarType::Normal,
                class: V1_CLASSES[field],
                subclass,
                luminosity: *LUM_CLASSES
                    .get(usize::from(bits & 0xf))
                    .unwrap_or(&LuminosityClass::Unknown),
            }),
            1 => Some(Self {
                star_type: StarType::WhiteDwarf,
                class: *WD_CLASSES.get(field)?,
                subclass,
                luminosity: LuminosityClass::Unknown,
            }),
            2 => Some(Self {
                star_type: StarType::NeutronStar,
                ..Self::UNKNOWN
            }),
            3 => Some(Self {
                star_type: StarType::BlackHole,
                ..Self::UNKNOWN
            }),
            _ => None,
        }
    }

    /// Surface temperature in kelvin, from Celestia's tables (`GetNormalStarDetails`,
    /// `GetWhiteDwarfDetails`): an unknown subclass counts as 5 (9 for O and Wolf-Rayet, 0
    /// for Y), an unknown class as A, R as K, S, N and C as M; luminosity classes group into
    /// dwarfs (V, VI, unknown), giants (III, IV) and supergiants (Ia0–II).
    pub fn temperature_k(self) -> f32 {
        use SpectralClass as C;
        match self.star_type {
            StarType::NeutronStar => return 5.0e6,
            StarType::BlackHole => return 6.15e-8,
            StarType::WhiteDwarf => {
                let s = if self.subclass <= 9 { self.subclass } else { 5 };
                return TEMP_WD[usize::from(s)];
            }
            StarType::Normal => {}
        }
        let sub = if self.subclass <= 9 {
            self.subclass
        } else {
            match self.class {
                C::O | C::WN | C::WC | C::WO => 9,
                C::Y => 0,
                _ => 5,
            }
        };
        let sub = usize::from(sub);
        let lum = match self.luminosity {
            LuminosityClass::Ia0
            | LuminosityClass::Ia
            | LuminosityClass::Ib
            | LuminosityClass::II => 2,
            LuminosityClass::III | LuminosityClass::IV => 1,
            LuminosityClass::V | LuminosityClass::VI | LuminosityClass::Unknown => 0,
        };
        match self.class {
            C::O => TEMP_O[lum][sub],
            C::B => TEMP_B[lum][sub],
            C::A | C::Unknown => TEMP_A[lum][sub],
            C::F => TEMP_F[lum][sub],
            C::G => TEMP_G[lum][sub],
            C::K | C::R => TEMP_K[lum][sub],
            C::M | C::S | C::N | C::C => TEMP_M[lum][sub],
            C::WN => TEMP_WN[sub],
            C::WC | C::WO => TEMP_WC[sub],
            C::L => TEMP_L[sub],
            C::T => TEMP_T[sub],
            C::Y => TEMP_Y[sub],
            // A white dwarf class on a normal star cannot come from the parser or unpacking.
            _ => TEMP_WD[sub],
        }
    }
}

impl fmt::Display for SpectralType {
    /// Celestia's spectral type names: `A1V`, `M5III`, `DA2`, `sdB5`, `Q`, `X`, `?`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sub = if self.subclass <= 9 {
            char::from(b'0' + self.subclass).to_string()
        } else {
            String::new()
        };
        match self.star_type {
            StarType::NeutronStar => return f.write_str("Q"),
            StarType::BlackHole => return f.write_str("X"),
            StarType::WhiteDwarf => return write!(f, "{:?}{sub}", self.class),
            StarType::Normal => {}
        }
        let class = match self.class {
            SpectralClass::Unknown => "?".to_owned(),
            c => format!("{c:?}"),
        };
        let hot = matches!(
            self.class,
            SpectralClass::O | SpectralClass::B | SpectralClass::A
        );
        if self.luminosity == LuminosityClass::VI && hot {
            return write!(f, "sd{class}{sub}");
        }
        let lum = match self.luminosity {
            LuminosityClass::Ia0 => "Ia0",
            LuminosityClass::Ia => "Ia",
            LuminosityClass::Ib => "Ib",
            LuminosityClass::II => "II",
            LuminosityClass::III => "III",
            LuminosityClass::IV => "IV",
            LuminosityClass::V => "V",
            LuminosityClass::VI => "VI",
            LuminosityClass::Unknown => "",
        };
        write!(f, "{class}{sub}{lum}")
    }
}

// Celestia's temperature tables (star.cpp, from Lang): [dwarf, giant, supergiant][subclass].
const TEMP_O: [[f32; 10]; 3] = [
    [
        52500., 52500., 52500., 52500., 48000., 44500., 41000., 38000., 35800., 33000.,
    ],
    [
        50000., 50000., 50000., 50000., 45500., 42500., 39500., 37000., 34700., 32000.,
    ],
    [
        47300., 47300., 47300., 47300., 44100., 42500., 39500., 37000., 34700., 32000.,
    ],
];
const TEMP_B: [[f32; 10]; 3] = [
    [
        30000., 25400., 22000., 18700., 17000., 15400., 14000., 13000., 11900., 10500.,
    ],
    [
        29000., 24000., 20300., 17100., 16000., 15000., 14100., 13200., 12400., 11000.,
    ],
    [
        26000., 20800., 18500., 16200., 15100., 13600., 13000., 12200., 11200., 10300.,
    ],
];
const TEMP_A: [[f32; 10]; 3] = [
    [
        9520., 9230., 8970., 8720., 8460., 8200., 8020., 7850., 7580., 7390.,
    ],
    [
        10100., 9480., 9000., 8600., 8300., 8100., 7850., 7650., 7450., 7250.,
    ],
    [
        9730., 9230., 9080., 8770., 8610., 8510., 8310., 8150., 7950., 7800.,
    ],
];
const TEMP_F: [[f32; 10]; 3] = [
    [
        7200., 7050., 6890., 6740., 6590., 6440., 6360., 6280., 6200., 6110.,
    ],
    [
        7150., 7000., 6870., 6720., 6570., 6470., 6350., 6250., 6150., 6080.,
    ],
    [
        7700., 7500., 7350., 7150., 7000., 6900., 6500., 6300., 6100., 5800.,
    ],
];
const TEMP_G: [[f32; 10]; 3] = [
    [
        6030., 5940., 5860., 5830., 5800., 5770., 5700., 5630., 5570., 5410.,
    ],
    [
        5850., 5650., 5450., 5350., 5250., 5150., 5050., 5070., 4900., 4820.,
    ],
    [
        5550., 5350., 5200., 5050., 4950., 4850., 4750., 4660., 4600., 4500.,
    ],
];
const TEMP_K: [[f32; 10]; 3] = [
    [
        5250., 5080., 4900., 4730., 4590., 4350., 4200., 4060., 3990., 3920.,
    ],
    [
        4750., 4600., 4420., 4200., 4000., 3950., 3900., 3850., 3830., 3810.,
    ],
    [
        4420., 4330., 4250., 4080., 3950., 3850., 3760., 3700., 3680., 3660.,
    ],
];
const TEMP_M: [[f32; 10]; 3] = [
    [
        3850., 3720., 3580., 3470., 3370., 3240., 3050., 2940., 2640., 2000.,
    ],
    [
        3800., 3720., 3620., 3530., 3430., 3330., 3240., 3240., 3240., 3240.,
    ],
    [
        3650., 3550., 3450., 3200., 2980., 2800., 2600., 2600., 2600., 2600.,
    ],
];
const TEMP_WN: [f32; 10] = [
    50000., 50000., 50000., 50000., 47000., 43000., 39000., 32000., 29000., 29000.,
];
const TEMP_WC: [f32; 10] = [
    60000., 60000., 60000., 60000., 60000., 60000., 60000., 54000., 46000., 38000.,
];
const TEMP_L: [f32; 10] = [
    1960., 1930., 1900., 1850., 1800., 1740., 1680., 1620., 1560., 1500.,
];
const TEMP_T: [f32; 10] = [
    1425., 1350., 1275., 1200., 1140., 1080., 1020., 900., 750., 500.,
];
const TEMP_Y: [f32; 10] = [400., 350., 300., 250., 200., 150., 100., 50., 3., 3.];
const TEMP_WD: [f32; 10] = [
    100000., 50400., 25200., 16800., 12600., 10080., 8400., 7200., 6300., 5600.,
];

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> String {
        SpectralType::parse(s).to_string()
    }

    #[test]
    fn parses_as_celestia_does() {
        assert_eq!(p("A1V"), "A1V");
        assert_eq!(p("M5.5Ve"), "M5V");
        assert_eq!(p("M2Iab"), "M2Ia");
        assert_eq!(p("B8Ia"), "B8Ia");
        assert_eq!(p("K1.5III"), "K1III");
        assert_eq!(p("G8 IV"), "G8IV");
        assert_eq!(p("F5Ia0"), "F5Ia0");
        assert_eq!(p("DA2"), "DA2");
        assert_eq!(p("DQZ8"), "DQ8");
        assert_eq!(p("sdB5"), "sdB5");
        assert_eq!(p("sdM4"), "M4VI");
        assert_eq!(p("WN7"), "WN7");
        assert_eq!(p("B"), "B");
        assert_eq!(p("Q"), "Q");
        assert_eq!(p(""), "?");
        assert_eq!(p("?"), "?");
        assert_eq!(p("kA2hA5mA7V"), "?");
        assert_eq!(SpectralType::parse("T8").class, SpectralClass::T);
    }

    #[test]
    fn v1_packing_round_trips_and_matches_the_bit_layout() {
        // A1V: class A (2) in bits 8-11, subclass 1, luminosity V (6).
        assert_eq!(SpectralType::parse("A1V").pack_v1(), 0x0216);
        // DA2: type 1 (white dwarf), first WD class, subclass 2, luminosity unknown (8).
        assert_eq!(SpectralType::parse("DA2").pack_v1(), 0x1028);
        // L in version 0x0100 is 13; unknown class is 12.
        assert_eq!(SpectralType::parse("L5").pack_v1() >> 8, 13);
        assert_eq!(SpectralType::UNKNOWN.pack_v1(), 0x0ca8);
        for s in [
            "O9Ia", "B2III", "K5V", "M0II", "C5", "DZ7", "D", "Q", "X", "WC8", "T2",
        ] {
            let t = SpectralType::parse(s);
            assert_eq!(SpectralType::unpack_v1(t.pack_v1()), Some(t), "{s}");
        }
        assert_eq!(SpectralType::unpack_v1(0x4000), None);
        assert_eq!(SpectralType::unpack_v1(0x1800), None);
    }

    #[test]
    fn temperatures_from_the_tables() {
        assert_eq!(SpectralType::parse("G2V").temperature_k(), 5860.0);
        assert_eq!(SpectralType::parse("M2Iab").temperature_k(), 3450.0);
        assert_eq!(SpectralType::parse("A1V").temperature_k(), 9230.0);
        assert_eq!(SpectralType::parse("B8Ia").temperature_k(), 11200.0);
        // Unknown subclass: 5 for K, 9 for O.
        assert_eq!(SpectralType::parse("K").temperature_k(), 4350.0);
        assert_eq!(SpectralType::parse("O").temperature_k(), 33000.0);
        assert_eq!(SpectralType::parse("DA2").temperature_k(), 25200.0);
        assert_eq!(SpectralType::UNKNOWN.temperature_k(), 8200.0);
    }
}
