//! ParaView `.pvd` collection files: a time series of VTK XML files.

use std::io::Write;
use std::path::Path;

/// Write a `.pvd` listing `entries` as (time, file name relative to the .pvd).
/// `comment` (provenance) goes in an XML comment at the top.
pub fn write_pvd(path: &Path, entries: &[(f64, String)], comment: &str) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "<?xml version=\"1.0\"?>")?;
    // "--" may not appear inside an XML comment.
    writeln!(f, "<!-- {} -->", comment.replace("--", "- -"))?;
    writeln!(
        f,
        "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
    )?;
    writeln!(f, "  <Collection>")?;
    for (t, file) in entries {
        writeln!(
            f,
            "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{}\"/>",
            xml_escape(file)
        )?;
    }
    writeln!(f, "  </Collection>")?;
    writeln!(f, "</VTKFile>")?;
    f.flush()
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collection_lists_every_step() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.pvd");
        write_pvd(
            &p,
            &[(0.0, "a_0.vtu".into()), (0.5, "a_1.vtu".into())],
            "granflow -- test",
        )
        .unwrap();
        let t = std::fs::read_to_string(&p).unwrap();
        assert_eq!(t.matches("<DataSet").count(), 2);
        assert!(t.contains("timestep=\"5e-1\"") && t.contains("file=\"a_1.vtu\""));
        // XML forbids "--" inside a comment.
        let start = t.find("<!--").unwrap() + 4;
        let end = t.find("-->").unwrap();
        assert!(!t[start..end].contains("--"), "{}", &t[start..end]);
    }
}
