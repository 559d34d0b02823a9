//! Which nebula `Mesh` files Nebulon draws as a volume, and the located warning for those it
//! cannot: real add-ons name Celestia's 3D models (`Mesh "x.cmod"`) for nebulae, and a
//! `.vol` may be missing. Either way the nebula is drawn as a point, and a user should be
//! told once, where the catalog says it, rather than see a generic glow without a word.
//!
//! This is the one place that decides it: the warning in the catalog's report and the
//! universe's choice of which nebulae get a volume both ask [`classify`]. A `.cmod` is
//! Celestia's model format: its sprites become a volume (`crate::volume::cmod`), so a model
//! that exists counts as a volume here; a problem inside it is reported when it converts.

use std::path::Path;

use crate::volume::VolumeLocation;

/// What a resolved `Mesh` path is to the renderer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MeshKind {
    /// A `.vol` or `.cmod` that exists, a photograph that exists (reconstructed on first
    /// use), or a bundled demo volume generated on first use.
    Volume,
    /// Neither a `.vol` nor a `.cmod` nor an image (the extension as written, lower-case;
    /// empty when there is none).
    NotAVolume { extension: String },
    /// A `.vol` or `.cmod` that is not there and cannot be generated.
    Missing,
}

pub fn classify(mesh: &Path) -> MeshKind {
    let extension = mesh
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let image = crate::imagery::has_image_extension(mesh);
    if extension != "vol" && extension != "cmod" && !image {
        return MeshKind::NotAVolume { extension };
    }
    // A demo volume made on first use (a generated preset, a reconstruction from a
    // photograph) counts as there.
    if mesh.exists() || !matches!(VolumeLocation::resolve(mesh, 1), VolumeLocation::File(_)) {
        MeshKind::Volume
    } else {
        MeshKind::Missing
    }
}

/// The warning for nebula Mesh `written` (as in the file) resolved to `mesh`, if any.
pub(crate) fn warning(written: &str, mesh: &Path) -> Option<String> {
    match classify(mesh) {
        MeshKind::Volume => None,
        MeshKind::NotAVolume { extension } => {
            let ext = if extension.is_empty() {
                "no extension".to_owned()
            } else {
                format!(".{extension}")
            };
            Some(format!(
                "Mesh \"{written}\" is not a volume ({ext}): drawn as a point (Nebulon draws .vol emission volumes, .cmod sprite models and photographs)"
            ))
        }
        MeshKind::Missing => Some(format!(
            "Mesh \"{written}\" is drawn as a point: {} file not found: {}",
            if crate::volume::is_cmod(mesh) {
                "model"
            } else if crate::imagery::has_image_extension(mesh) {
                "photograph"
            } else {
                "volume"
            },
            mesh.display()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issue_11_kinds_of_mesh() {
        let dir = std::env::temp_dir().join(format!("nebulon-mesh-check-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let here = dir.join("here.VOL");
        std::fs::write(&here, b"").expect("write");
        assert_eq!(classify(&here), MeshKind::Volume);
        assert_eq!(classify(&dir.join("gone.vol")), MeshKind::Missing);
        assert_eq!(
            classify(&dir.join("m.3DS")),
            MeshKind::NotAVolume {
                extension: "3ds".into()
            }
        );
        // Celestia's sprite models become volumes (issue 15); a missing one is missing.
        let model = dir.join("here.cmod");
        std::fs::write(&model, b"#celmodel__ascii\n").expect("write");
        assert_eq!(classify(&model), MeshKind::Volume);
        assert_eq!(classify(&dir.join("gone.cmod")), MeshKind::Missing);
        let w = warning("gone.cmod", &dir.join("gone.cmod")).expect("warned");
        assert!(w.contains("model file not found"), "{w}");
        assert_eq!(
            classify(&dir.join("bare")),
            MeshKind::NotAVolume {
                extension: String::new()
            }
        );
        // The bundled demo's missing volumes are generated from presets: no warning. (A
        // copy of the bundled files in the test's own folder: the process's cache folder
        // is the user's.)
        let bundled = dir.join("bundled");
        crate::bundled::write_out(&bundled).expect("bundled files written");
        let demo = bundled.join("catalogs").join("m2-9.vol");
        assert_eq!(classify(&demo), MeshKind::Volume);
        assert!(warning("m2-9.vol", &demo).is_none());
        let w = warning("gone.vol", &dir.join("gone.vol")).expect("warned");
        assert!(
            w.ends_with(&format!(
                "volume file not found: {}",
                dir.join("gone.vol").display()
            )),
            "{w}"
        );
        // A photograph is reconstructed on first use (issue 24); a missing one is missing.
        let photo = dir.join("here.JPG");
        std::fs::write(&photo, b"not really a JPEG").expect("write");
        assert_eq!(classify(&photo), MeshKind::Volume);
        assert_eq!(classify(&dir.join("gone.fits")), MeshKind::Missing);
        let w = warning("gone.fits", &dir.join("gone.fits")).expect("warned");
        assert!(w.contains("photograph file not found"), "{w}");
        let w = warning("m.3ds", &dir.join("m.3ds")).expect("warned");
        assert!(w.contains("not a volume (.3ds): drawn as a point"), "{w}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
