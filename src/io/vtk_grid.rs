//! VTK XML rectilinear-grid files (`.vtr`) of cell fields on a [`Mesh`], for
//! ParaView (spec continuum.md "Output"). A 2D (x, z) grid is written as a 3D
//! rectilinear grid one cell thick in y (as wide as the grid is in x), so every
//! reader counts nx·nz cells; a zero-thickness extent (0..=0 in y) is read as
//! zero cells by vtkio and drops the cell data.

use crate::fv::mesh::Mesh;
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, Coordinates, DataArray, DataSet, ElementType, Extent,
    IOBuffer, RectilinearGridPiece, Version, Vtk,
};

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

/// Write `fields` on the cells of `mesh` to `path` (must end in `.vtr`).
/// `title` (provenance) goes into the file header.
pub fn write_vtr(
    path: &Path,
    mesh: &Mesh,
    fields: &[CellField<'_>],
    title: &str,
) -> Result<(), VtkError> {
    let (nx, nz) = (mesh.nx(), mesh.nz());
    let name = path.display().to_string();
    let mut cell = Vec::with_capacity(fields.len() + 1);
    for f in fields {
        let want = nx * nz * f.components as usize;
        if f.values.len() != want {
            return Err(VtkError::Size {
                path: name,
                name: f.name.to_owned(),
                got: f.values.len(),
                want,
            });
        }
        cell.push(Attribute::DataArray(DataArray {
            name: f.name.to_owned(),
            elem: if f.components == 1 {
                ElementType::Scalars {
                    num_comp: 1,
                    lookup_table: None,
                }
            } else {
                ElementType::Vectors
            },
            data: IOBuffer::F64(f.values.clone()),
        }));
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
        data: Attributes {
            point: Vec::new(),
            cell,
        },
    };
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: title.to_owned(),
        byte_order: ByteOrder::LittleEndian,
        data: DataSet::inline(piece),
        file_path: None,
    };
    vtk.export(path).map_err(|e| VtkError::Write {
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
            "t",
        );
        assert!(matches!(err, Err(VtkError::Size { .. })));
    }
}
