//! The scattering properties of interstellar dust, each once, with its source.
//!
//! Gordon 2004 ("Interstellar Dust Scattering Properties", ASP Conf. Ser. 309, 77;
//! astro-ph/0309709) reviews the determinations from reflection nebulae, dark clouds and
//! the diffuse galactic light that pass his quality criteria: in the optical they cluster
//! about an albedo a ≈ 0.6 and an asymmetry g = ⟨cos θ⟩ ≈ 0.6 (his figures of a and g
//! against wavelength). Draine 2003 ("Scattering by Interstellar Dust Grains. I. Optical and
//! Ultraviolet", ApJ 598, 1017; astro-ph/0304060) computes the same quantities for the
//! Milky Way R_V = 3.1 grain model and finds the Henyey–Greenstein function a good
//! approximation between about 0.4 and 1 µm, which covers V (0.55 µm).

/// Single-scattering albedo of interstellar dust in V (Gordon 2004, ASP Conf. Ser. 309, 77).
pub const DUST_ALBEDO_V: f32 = 0.6;

/// Scattering asymmetry g = ⟨cos θ⟩ of interstellar dust in V (Gordon 2004, ASP Conf. Ser.
/// 309, 77); Henyey–Greenstein is adequate there (Draine 2003, ApJ 598, 1017).
pub const DUST_ANISOTROPY_V: f32 = 0.6;
