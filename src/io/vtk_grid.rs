//! VTK XML rectilinear-grid files (`.vtr`) of cell fields, and optionally point
//! fields, on a [`Mesh`], for ParaView (spec continuum.md "Output"). A 2D (x, z)
//! grid is written as a 3D rectilinear grid one cell thick in y (as wide as the
//! grid is in x), so every reader counts nx·nz cells; a zero-thickness extent
//! (0..=0 in y) is read as zero cells by vtkio and drops the cell data. Point
//! fields are given on the (nx + 1)·(nz + 1) nodes of the (x, z) grid and
//! repeated on both y planes; ParaView's Plot Over Line and contours then draw
//! them continuously instead of as the staircase of cell data.

use crate::fv::mesh::Mesh;
use std::io::Write;
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, Coordinates, DataArray, DataSet, ElementType, Extent,
    IOBuffer, RectilinearGridPiece, Version, Vtk,
};
use vtkio::xml::Compressor;

/// zlib level of the compressed data arrays. zlib (`vtkZLibDataCompressor`) is the
/// compressor every VTK reader since VTK 4 decodes, and ParaView's own default;
/// LZ4 and LZMA need VTK ≥ 8. The output of the GD99 chute at 2000 cells (23 snapshots)
/// takes 23.1 MB with plain binary arrays, 8.6 MB at level 1 and 7.1 MB at level 6, the
/// run's time the same within the noise of this machine (zlib-rs backend, see Cargo.toml).
const ZLIB_LEVEL: u32 = 6;

/// Write `vtk` to `path` as a VTK XML file whose data arrays are zlib-compressed
/// binary (base64, inline). XML VTK files have no title field, so `title`
/// (provenance) goes into an XML comment ahead of the `VTKFile` element.
pub(crate) fn export_xml(vtk: Vtk, path: &Path, title: &str) -> Result<(), vtkio::Error> {
    let file = vtk.try_into_xml_format(Compressor::ZLib, ZLIB_LEVEL)?;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    // "--" may not appear inside an XML comment.
    let comment = title.replace("--", "- -");
    writeln!(out, "<?xml version=\"1.0\"?>\n<!-- {comment} -->")?;
    file.write(&mut out)?;
    out.flush()?;
    Ok(())
}

/// One named cell field: 1 component (scalar) or 3 (vector), cell-major.
pub struct CellField<'a> {
    pub name: &'a str,
    pub components: u32,
    pub values: Vec<f64>,
}

/// Why a VTK file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum VtkError {
    #[error("{path}: field `{name}` has {got} values, the grid needs {want}")]
    Size {
        path: String,
        name: String,
        got: usize,
        want: usize,
    },
    #[error("{path}: {message}")]
    Write { path: String, message: String },
}

/// Check that `f` holds `count` tuples.
fn check_size(path: &str, f: &CellField<'_>, count: usize) -> Result<(), VtkError> {
    let want = count * f.components as usize;
    if f.values.len() == want {
        return Ok(());
    }
    Err(VtkError::Size {
        path: path.to_owned(),
        name: f.name.to_owned(),
        got: f.values.len(),
        want,
    })
}

fn array(name: &str, components: u32, values: Vec<f64>) -> Attribute {
    Attribute::DataArray(DataArray {
        name: name.to_owned(),
        elem: if components == 1 {
            ElementType::Scalars {
                num_comp: 1,
                lookup_table: None,
            }
        } else {
            ElementType::Vectors
        },
        data: IOBuffer::F64(values),
    })
}

/// Write `fields` on the cells of `mesh` and `point_fields` on its (x, z) nodes
/// (x fastest) to `path` (must end in `.vtr`). `title` (provenance) goes into
/// an XML comment at the top of the file.
pub fn write_vtr(
    path: &Path,
    mesh: &Mesh,
    fields: &[CellField<'_>],
    point_fields: &[CellField<'_>],
    title: &str,
) -> Result<(), VtkError> {
    let (nx, nz) = (mesh.nx(), mesh.nz());
    let name = path.display().to_string();
    let mut cell = Vec::with_capacity(fields.len() + 1);
    for f in fields {
        check_size(&name, f, nx * nz)?;
        cell.push(array(f.name, f.components, f.values.clone()));
    }
    let mut point = Vec::with_capacity(point_fields.len());
    for f in point_fields {
        // Node values of one y plane, repeated on the second (x fastest, then y, then z).
        check_size(&name, f, (nx + 1) * (nz + 1))?;
        let mut values = Vec::with_capacity(2 * f.values.len());
        for row in f.values.chunks((nx + 1) * f.components as usize) {
            values.extend_from_slice(row);
            values.extend_from_slice(row);
        }
        point.push(array(f.name, f.components, values));
    }
    // ParaView hides masked cells with a "Threshold" on this field.
    cell.push(Attribute::DataArray(DataArray {
        name: "open".to_owned(),
        elem: ElementType::Scalars {
            num_comp: 1,
            lookup_table: None,
        },
        data: IOBuffer::U8(mesh.mask().iter().map(|&m| u8::from(m)).collect()),
    }));
    let piece = RectilinearGridPiece {
        extent: Extent::Ranges([0..=nx as i32, 0..=1, 0..=nz as i32]),
        coords: Coordinates {
            x: IOBuffer::F64(mesh.x.faces().to_vec()),
            y: IOBuffer::F64(vec![0.0, mesh.x.length()]),
            z: IOBuffer::F64(mesh.z.faces().to_vec()),
        },
        data: Attributes { point, cell },
    };
    let vtk = Vtk {
        version: Version::new_xml(1, 0),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        data: DataSet::inline(piece),
        file_path: None,
    };
    export_xml(vtk, path, title).map_err(|e| VtkError::Write {
        path: name,
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fv::mesh::{Axis, Geometry};

    #[test]
    fn written_file_reads_back_as_a_rectilinear_grid() {
        let mesh = Mesh::new(
            Axis::uniform(0.0, 1.0, 3).unwrap(),
            Axis::stretched(0.0, 2.0, 4, 1.2).unwrap(),
            Geometry::Planar,
        )
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.vtr");
        let phi: Vec<f64> = (0..12).map(|c| c as f64 * 0.01).collect();
        let vel: Vec<f64> = (0..36).map(|c| c as f64).collect();
        write_vtr(
            &path,
            &mesh,
            &[
                CellField {
                    name: "phi",
                    components: 1,
                    values: phi.clone(),
                },
                CellField {
                    name: "velocity",
                    components: 3,
                    values: vel,
                },
            ],
            &[CellField {
                name: "phi_nodes",
                components: 1,
                values: (0..20).map(|c| c as f64).collect(),
            }],
            "test",
        )
        .unwrap();
        let back = Vtk::import(&path).unwrap();
        let DataSet::RectilinearGrid { pieces, .. } = back.data else {
            panic!("not a rectilinear grid")
        };
        let piece = pieces[0].load_piece_data(None).unwrap();
        assert_eq!(piece.extent, Extent::Ranges([0..=3, 0..=1, 0..=4]));
        let Attribute::DataArray(a) = &piece.data.cell[0] else {
            panic!()
        };
        assert_eq!(a.name, "phi");
        assert_eq!(piece.data.cell.len(), 3); // phi, velocity, open
        assert_eq!(a.data.clone().into_vec::<f64>().unwrap(), phi);
        assert_eq!(
            piece.coords.z.clone().into_vec::<f64>().unwrap(),
            mesh.z.faces()
        );
        // Node values: 4 × 5 nodes per y plane, each z row written on both planes.
        let Attribute::DataArray(p) = &piece.data.point[0] else {
            panic!()
        };
        let nodes = p.data.clone().into_vec::<f64>().unwrap();
        assert_eq!(nodes.len(), 40);
        assert_eq!(&nodes[..8], &[0.0, 1.0, 2.0, 3.0, 0.0, 1.0, 2.0, 3.0]);
        assert_eq!(
            &nodes[32..],
            &[16.0, 17.0, 18.0, 19.0, 16.0, 17.0, 18.0, 19.0]
        );
    }

    #[test]
    fn written_file_is_zlib_compressed_and_names_its_case_in_a_comment() {
        // 1000 cells of one constant field: 8000 bytes of doubles, over 10 000 characters of
        // plain base64; zlib shrinks the run of equal values to a few dozen bytes.
        let mesh = Mesh::column(Axis::uniform(0.0, 1.0, 1000).unwrap(), 1.0);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.vtr");
        let field = CellField {
            name: "phi",
            components: 1,
            values: vec![0.5; 1000],
        };
        write_vtr(&path, &mesh, &[field], &[], "case x -- closure y").unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains(r#"compressor="vtkZLibDataCompressor""#));
        assert!(text.contains("<!-- case x - - closure y -->"));
        let phi = text.split(r#"Name="phi""#).nth(1).unwrap();
        let payload = &phi[phi.find('>').unwrap() + 1..phi.find("</DataArray>").unwrap()];
        assert!(payload.len() < 200, "{} characters", payload.len());
    }

    #[test]
    fn wrong_field_size_is_an_error() {
        let mesh = Mesh::column(Axis::uniform(0.0, 1.0, 4).unwrap(), 1.0);
        let err = write_vtr(
            Path::new("x.vtr"),
            &mesh,
            &[CellField {
                name: "phi",
                components: 1,
                values: vec![0.0; 3],
            }],
            &[],
            "t",
        );
        assert!(matches!(err, Err(VtkError::Size { .. })));
    }
}
